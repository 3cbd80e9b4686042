"""The world as a dense RGBA voxel grid (the data of a ``foxglove.VoxelGrid``).

Layout as that message defines it: cells in depth-major, row-major order (z slices of y rows
of x cells), four bytes per cell (red, green, blue, alpha); vacuum is transparent (alpha 0).
"""

from __future__ import annotations

import numpy as np
from numba import prange

from ..core.jit import jit_parallel

CELL_STRIDE = 4
#: (name, byte offset) of each uint8 field of a cell.
FIELDS = (("red", 0), ("green", 1), ("blue", 2), ("alpha", 3))


@jit_parallel
def _fill(grid, rgba, out) -> None:
    nx, ny, nz = grid.shape
    for k in prange(nz):
        for j in range(ny):
            row = (k * ny + j) * nx * 4
            for i in range(nx):
                e = grid[i, j, k]
                p = row + i * 4
                out[p] = rgba[e, 0]
                out[p + 1] = rgba[e, 1]
                out[p + 2] = rgba[e, 2]
                out[p + 3] = rgba[e, 3]


def rgba_table(colors: np.ndarray) -> np.ndarray:
    """Per element id its RGBA bytes; id 0 (vacuum) is transparent."""
    table = np.full((colors.shape[0], 4), 255, dtype=np.uint8)
    table[:, :3] = colors
    table[0] = 0
    return table


def voxel_bytes(grid: np.ndarray, colors: np.ndarray) -> bytes:
    """Every cell of ``grid`` (indexed i, j, k) as RGBA, z-slice by y-row by x-cell."""
    out = np.empty(grid.size * CELL_STRIDE, dtype=np.uint8)
    _fill(np.ascontiguousarray(grid), rgba_table(colors), out)
    return out.tobytes()

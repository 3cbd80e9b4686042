"""The world as a packed point buffer, ready to be a PointCloud2's data.

Layout of one point (POINT_STEP bytes, little-endian): x, y, z (float32, metres, the voxel's
centre), rgb (float32 whose bits are 0x00RRGGBB, as RViz and PCL expect), element (uint8), then
padding to a 4-byte boundary.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import prange

from ..core.jit import jit_inline, jit_parallel, threads_for

POINT_STEP = 20
#: (name, byte offset, numpy dtype) of each field.
FIELDS = (("x", 0, np.float32), ("y", 4, np.float32), ("z", 8, np.float32),
          ("rgb", 12, np.float32), ("element", 16, np.uint8))
MODES = ("all", "surface", "auto")
#: ``auto`` sends every voxel up to this many (a 20 MB cloud), only the exposed ones above it.
AUTO_ALL_MAX_VOXELS = 1_000_000


@jit_inline
def _exposed(grid, i, j, k) -> bool:
    """Whether the voxel has a face on vacuum or on the box's boundary."""
    nx, ny, nz = grid.shape
    if i == 0 or j == 0 or k == 0 or i == nx - 1 or j == ny - 1 or k == nz - 1:
        return True
    return (grid[i - 1, j, k] == 0 or grid[i + 1, j, k] == 0 or grid[i, j - 1, k] == 0
            or grid[i, j + 1, k] == 0 or grid[i, j, k - 1] == 0 or grid[i, j, k + 1] == 0)


@jit_parallel
def _count_rows(grid, surface, counts) -> None:
    nx, ny, nz = grid.shape
    for i in prange(nx):
        for j in range(ny):
            n = 0
            for k in range(nz):
                if grid[i, j, k] != 0 and (not surface or _exposed(grid, i, j, k)):
                    n += 1
            counts[i * ny + j] = n


@jit_parallel
def _fill_rows(grid, surface, starts, origin, voxel, rgb_bits, out_f32, out_u32) -> None:
    nx, ny, nz = grid.shape
    words = POINT_STEP // 4
    for i in prange(nx):
        x = np.float32(origin[0] + (i + 0.5) * voxel)
        for j in range(ny):
            y = np.float32(origin[1] + (j + 0.5) * voxel)
            p = starts[i * ny + j]
            for k in range(nz):
                e = grid[i, j, k]
                if e != 0 and (not surface or _exposed(grid, i, j, k)):
                    w = p * words
                    out_f32[w] = x
                    out_f32[w + 1] = y
                    out_f32[w + 2] = np.float32(origin[2] + (k + 0.5) * voxel)
                    out_f32[w + 3] = rgb_bits[e]
                    # the element and its zeroed padding in one little-endian word (equal
                    # worlds give equal bytes; one store where four byte stores cost 28 %)
                    out_u32[w + 4] = np.uint32(e)
                    p += 1


def rgb_as_float(colors: np.ndarray) -> np.ndarray:
    """Per element id, the float32 whose bits are 0x00RRGGBB."""
    c = colors.astype(np.uint32)
    return ((c[:, 0] << 16) | (c[:, 1] << 8) | c[:, 2]).view(np.float32)


class PointLayout(NamedTuple):
    """Where each (x, y) column's points go in a packed buffer."""
    starts: np.ndarray  # first point of each column, indexed ``i * ny + j``
    count: int  # points in all
    surface: bool  # whether only exposed voxels are sent

    @property
    def nbytes(self) -> int:
        return self.count * POINT_STEP


def point_layout(grid: np.ndarray, mode: str = "all") -> PointLayout:
    """Count the points of ``mode`` (every non-vacuum voxel; ``surface``: every exposed one;
    ``auto``: all up to :data:`AUTO_ALL_MAX_VOXELS` voxels, else the exposed ones)."""
    if mode not in MODES:
        msg = f"unknown points mode {mode!r}; allowed: {', '.join(MODES)}"
        raise ValueError(msg)
    surface = mode == "surface"
    nx, ny, _ = grid.shape
    counts = np.empty(nx * ny, dtype=np.int64)
    with threads_for(grid.size):
        _count_rows(grid, surface, counts)
        if mode == "auto" and counts.sum() > AUTO_ALL_MAX_VOXELS:
            surface = True
            _count_rows(grid, surface, counts)
    starts = np.zeros_like(counts)
    np.cumsum(counts[:-1], out=starts[1:])
    return PointLayout(starts, int(counts.sum()), surface)


def write_points(grid: np.ndarray, layout: PointLayout, origin, voxel_size: float,
                 colors: np.ndarray, out: np.ndarray) -> None:
    """Pack the points of ``layout`` into ``out`` (uint8, ``layout.nbytes`` long, its start
    4-byte aligned): a caller can leave room around them for a message's other fields."""
    if out.dtype != np.uint8 or out.size != layout.nbytes or out.ctypes.data % 4:
        msg = f"out must be {layout.nbytes} 4-byte-aligned uint8s, got {out.size} {out.dtype}"
        raise ValueError(msg)
    if layout.count:
        with threads_for(grid.size):
            _fill_rows(grid, layout.surface, layout.starts, np.asarray(origin, np.float64),
                       float(voxel_size), rgb_as_float(colors), out.view(np.float32),
                       out.view(np.uint32))


def point_buffer(grid: np.ndarray, origin, voxel_size: float, colors: np.ndarray,
                 mode: str = "all") -> tuple[np.ndarray, int]:
    """The packed points of ``mode`` (see :func:`point_layout`) in a buffer of their own.

    Returns the buffer (uint8, ``count * POINT_STEP`` bytes) and the point count.
    """
    layout = point_layout(grid, mode)
    buffer = np.empty(layout.nbytes, dtype=np.uint8)
    write_points(grid, layout, origin, voxel_size, colors, buffer)
    return buffer, layout.count


def decode_points(buffer: bytes | np.ndarray) -> np.ndarray:
    """The inverse: a structured array with fields x, y, z, rgb (uint32), element."""
    dtype = np.dtype({"names": ["x", "y", "z", "rgb", "element"],
                      "formats": [np.float32, np.float32, np.float32, np.uint32, np.uint8],
                      "offsets": [0, 4, 8, 12, 16], "itemsize": POINT_STEP})
    return np.frombuffer(bytes(buffer) if not isinstance(buffer, np.ndarray) else buffer, dtype)

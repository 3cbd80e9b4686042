"""Small terrain builders for the learning tasks: numpy grids of element ids, in cells.

Every task world stands on a stone floor ``FLOOR`` cells thick, so its ground (the first free
level) is ``z = FLOOR``. Each builder writes into a grid in place and draws nothing itself: the
task passes the numbers it drew from its ``np_random``, so that the reset seed decides them.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..core.jit import jit

#: Stone layers under the ground: the ground level (the lowest free cell of a column) is FLOOR.
FLOOR = 2


def floor(shape: tuple[int, int, int], stone: int) -> np.ndarray:
    """An empty world of ``shape`` over a stone floor ``FLOOR`` cells thick."""
    return _floor(tuple(int(n) for n in shape), int(stone)).copy()


@functools.lru_cache(maxsize=16)
def _floor(shape: tuple[int, int, int], stone: int) -> np.ndarray:
    """:func:`floor`'s grid, made once per shape and element (a copy is one memcpy; writing
    the floor's layers is a strided write of every column, on every reset)."""
    grid = np.zeros(shape, dtype=np.uint8)
    grid[:, :, :FLOOR] = stone
    grid.flags.writeable = False  # shared by every call
    return grid


def fill(grid: np.ndarray, lo, hi, element: int) -> None:
    """Cells ``lo`` to ``hi`` (inclusive, clipped to the grid) := ``element``."""
    lo = np.maximum(np.asarray(lo, np.int64), 0)
    hi = np.minimum(np.asarray(hi, np.int64), np.array(grid.shape) - 1)
    if (hi >= lo).all():
        grid[lo[0]:hi[0] + 1, lo[1]:hi[1] + 1, lo[2]:hi[2] + 1] = element


def mound(grid: np.ndarray, centre: tuple[int, int], radius: float, height: int,
          element: int) -> None:
    """A cone of ``element`` on the ground: ``height`` cells at ``centre``, none beyond
    ``radius`` (cells), cut at the world's sides and top. Only vacuum is filled."""
    nx, ny, _ = grid.shape
    # only the columns within the radius can rise (an env reset draws a few mounds)
    reach = math.ceil(radius)
    cx, cy = centre
    x0, x1 = max(cx - reach, 0), min(cx + reach + 1, nx)
    y0, y1 = max(cy - reach, 0), min(cy + reach + 1, ny)
    if x0 >= x1 or y0 >= y1:
        return
    # the cone's heights over its whole square, cut where the world's edge clips it
    tops = _cone(radius, height, reach)[x0 - cx + reach:x1 - cx + reach,
                                        y0 - cy + reach:y1 - cy + reach]
    _raise(grid[x0:x1, y0:y1, FLOOR:FLOOR + height], tops, element)


@jit
def _raise(layers, tops, element: int) -> None:
    """The vacuum among the lowest ``tops[i, j]`` cells of each column (i, j) of ``layers``
    := ``element``: a reset raises a few mounds, and the masks NumPy needs for this cost it
    ten times the loop."""
    for i in range(layers.shape[0]):
        for j in range(layers.shape[1]):
            for k in range(min(tops[i, j], layers.shape[2])):
                if layers[i, j, k] == 0:
                    layers[i, j, k] = element


@functools.lru_cache(maxsize=64)
def _cone(radius: float, height: int, reach: int) -> np.ndarray:
    """A cone's column heights at the offsets -reach..reach from its centre (x down, y across):
    the heights depend on the offsets alone, so a reset's mounds share one computation."""
    offsets = np.arange(-reach, reach + 1)
    r = np.hypot(offsets[:, None], offsets[None, :])
    tops = np.ceil(height * np.clip(1.0 - r / radius, 0.0, None)).astype(np.int64)
    tops.flags.writeable = False  # shared by every call
    return tops


def pit(grid: np.ndarray, lo: tuple[int, int], hi: tuple[int, int], element: int,
        depth: int = 1) -> None:
    """Replace the top ``depth`` floor layers over columns ``lo`` to ``hi`` (x, y inclusive)
    with ``element`` (a pond or a pool sunk into the ground)."""
    fill(grid, (lo[0], lo[1], FLOOR - depth), (hi[0], hi[1], FLOOR - 1), element)


def ring(grid: np.ndarray, lo: tuple[int, int], hi: tuple[int, int], element: int,
         height: int = 1) -> None:
    """A wall of ``element`` ``height`` cells high on the ground, one cell outside the columns
    ``lo`` to ``hi`` all round (a rim)."""
    z0, z1 = FLOOR, FLOOR + height - 1
    (x0, y0), (x1, y1) = (lo[0] - 1, lo[1] - 1), (hi[0] + 1, hi[1] + 1)
    for a, b in (((x0, y0), (x1, y0)), ((x0, y1), (x1, y1)),
                 ((x0, y0), (x0, y1)), ((x1, y0), (x1, y1))):
        fill(grid, (*a, z0), (*b, z1), element)


def column_heights(grid: np.ndarray, lo: tuple[int, int], hi: tuple[int, int],
                   solid: np.ndarray, up_to: int) -> np.ndarray:
    """Per column of ``lo`` to ``hi`` (x, y inclusive): how many of the ``up_to`` cells above
    the ground hold an element with ``solid[id]`` true, counted from the ground up until the
    first one that does not."""
    block = grid[lo[0]:hi[0] + 1, lo[1]:hi[1] + 1, FLOOR:FLOOR + up_to]
    filled = solid[block]
    # the length of the run of solid cells from the ground: cumprod stops at the first gap
    return np.cumprod(filled, axis=2).sum(axis=2)


def batch_column_heights(grids: np.ndarray, lo: np.ndarray, hi: np.ndarray, solid: np.ndarray,
                         up_to: int) -> np.ndarray:
    """:func:`column_heights` of every world ``b`` of ``grids`` (B, nx, ny, nz) over its own
    columns ``lo[b]`` to ``hi[b]`` (B, 2), all boxes of one size inside the grid: (B, sx, sy)."""
    size = hi - lo + 1
    if (size != size[0]).any() or (lo < 0).any() or (hi >= np.array(grids.shape[1:3])).any():
        msg = f"batch_column_heights needs boxes of one size inside the grid, got {lo} to {hi}"
        raise ValueError(msg)
    xs = lo[:, 0, None] + np.arange(size[0, 0])
    ys = lo[:, 1, None] + np.arange(size[0, 1])
    zs = np.arange(FLOOR, min(FLOOR + up_to, grids.shape[3]))
    block = grids[np.arange(len(grids))[:, None, None, None], xs[:, :, None, None],
                  ys[:, None, :, None], zs]
    return np.cumprod(solid[block], axis=3).sum(axis=3)

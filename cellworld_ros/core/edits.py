"""Spawn and remove matter over a region (interfaces.md, "Region parameters").

A cell is in a box or sphere when its centre is (bounds inclusive); a point is in the cell that
contains it (a point on a face belongs to the cell on its upper side); duplicates count once.
Cells or points outside the world are *clipped*; the limit on cells applies after clipping.
Every function validates before it touches the grid: a rejected edit changes nothing.
Cells of a ``protected`` element (the agents' bodies) are never changed by an edit: they count
as skipped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import EditError
from .world import World

REGION_KINDS = ("box", "sphere", "cells", "points")
SPAWN_MODES = ("fill", "replace")
#: Centres this close to a bound (in cells) count as on it: bounds are inclusive.
BOUND_TOLERANCE = 1e-9
#: Largest sphere (columns of its bounding box) whose clipped cells are counted.
MAX_SPHERE_COLUMNS = 4_000_000


@dataclass(frozen=True)
class Region:
    """One region of an edit. Build it with :func:`box`, :func:`sphere`, :func:`cells` or
    :func:`points`, which validate their numbers."""

    kind: str
    values: np.ndarray


@dataclass(frozen=True)
class EditResult:
    changed: int
    skipped: int
    clipped: int
    #: Lowest and highest cell (inclusive) of a box holding every changed cell, or None when
    #: nothing changed: what caches must forget.
    changed_bounds: tuple[np.ndarray, np.ndarray] | None = field(repr=False, default=None)

    def summary(self) -> str:
        """The head of a service reply (interfaces.md)."""
        return f"changed={self.changed} skipped={self.skipped} clipped={self.clipped}"


def _finite_array(name: str, values, length: int | None = None, multiple: int | None = None,
                  integer: bool = False) -> np.ndarray:
    try:
        array = np.asarray(values, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        msg = f"{name} must be a list of numbers, got {values!r}"
        raise EditError(msg) from None
    if length is not None and array.size != length:
        msg = f"{name} needs exactly {length} numbers, got {array.size}"
        raise EditError(msg)
    if multiple is not None and (array.size == 0 or array.size % multiple):
        msg = f"{name} needs a non-empty flat list of x y z triples (a multiple of {multiple} " \
              f"numbers), got {array.size}"
        raise EditError(msg)
    if not np.all(np.isfinite(array)):
        msg = f"{name} holds a NaN or infinite number; all numbers must be finite"
        raise EditError(msg)
    if integer and not np.all(array == np.round(array)):
        msg = f"{name} must hold whole numbers (cell indices)"
        raise EditError(msg)
    return array


def box(minimum, maximum) -> Region:
    """Axis-aligned box in metres: min xyz, max xyz."""
    lo = _finite_array("box min", minimum, 3)
    hi = _finite_array("box max", maximum, 3)
    if np.any(lo > hi):
        msg = f"box min {lo.tolist()} must not exceed box max {hi.tolist()} on any axis"
        raise EditError(msg)
    return Region("box", np.concatenate([lo, hi]))


def sphere(centre, radius: float) -> Region:
    """Ball in metres: centre xyz and radius."""
    values = _finite_array("sphere", [*np.ravel(centre), radius], 4)
    if values[3] < 0:
        msg = f"sphere radius must be >= 0, got {values[3]}"
        raise EditError(msg)
    return Region("sphere", values)


def cells(ijk) -> Region:
    """Cells by index: a flat list of i j k triples."""
    values = _finite_array("cells", ijk, multiple=3, integer=True)
    if np.any(np.abs(values) > 2**40):
        msg = "cells holds an index beyond +-2**40; indices are cells of the world"
        raise EditError(msg)
    return Region("cells", values.astype(np.int64).reshape(-1, 3))


def points(xyz) -> Region:
    """Points in metres: a flat list of x y z triples; each selects the cell containing it."""
    return Region("points", _finite_array("points", xyz, multiple=3).reshape(-1, 3))


@dataclass(frozen=True)
class Selection:
    """The cells of a region inside the world: a box of cells (``lo`` to ``hi`` inclusive) or
    a list of distinct cells (N x 3), and how many were clipped."""

    clipped: int
    cells: np.ndarray | None = None
    lo: np.ndarray | None = None
    hi: np.ndarray | None = None

    @property
    def count(self) -> int:
        if self.cells is not None:
            return int(self.cells.shape[0])
        return int(np.prod(self.hi - self.lo + 1))


def resolve(world: World, region: Region, max_cells: int | None = None) -> Selection:
    """The region's cells inside the world; raises EditError if it selects none."""
    shape = np.array(world.shape, dtype=np.int64)
    origin = np.asarray(world.origin, dtype=np.float64)
    size = world.voxel_size
    if region.kind == "box":
        selection = _resolve_box(region.values, origin, size, shape, max_cells)
    elif region.kind == "sphere":
        inside, clipped = _resolve_sphere(region.values, origin, size, shape, max_cells)
        selection = Selection(clipped, cells=inside)
    elif region.kind in ("cells", "points"):
        if region.kind == "cells":
            indices = region.values
        else:
            with np.errstate(over="ignore", invalid="ignore"):
                # a point on a face (up to rounding) belongs to the cell on its upper side
                scaled = np.floor((region.values - origin) / size + BOUND_TOLERANCE)
            far = np.abs(scaled) > 2**40
            scaled[far] = np.sign(scaled[far]) * 2**40  # far away: clipped all the same
            indices = scaled.astype(np.int64)
        ok = np.all((indices >= 0) & (indices < shape), axis=1)
        inside = np.unique(indices[ok], axis=0)
        selection = Selection(int(np.unique(indices[~ok], axis=0).shape[0]), cells=inside)
        _check_limit(inside.shape[0], max_cells)
    else:
        msg = f"unknown region kind {region.kind!r}; allowed: {', '.join(REGION_KINDS)}"
        raise EditError(msg)
    if selection.count == 0:
        where = "lies wholly outside the world" if selection.clipped else "selects no cell"
        msg = (f"{region.kind} {where} (world: {shape.tolist()} cells of {size} m from origin "
               f"{origin.tolist()}, i.e. up to {(origin + shape * size).tolist()} m)")
        raise EditError(msg)
    return selection


def _check_limit(count: int, max_cells: int | None) -> None:
    if max_cells is not None and count > max_cells:
        msg = f"region holds {count} cells inside the world; at most max_edit_cells={max_cells}"
        raise EditError(msg)


def _lattice_range(lo: np.ndarray, hi: np.ndarray, origin, size) -> tuple[np.ndarray, np.ndarray]:
    """Per axis, the first and last index whose centre lies in [lo, hi]."""
    first = np.ceil((lo - origin) / size - 0.5 - BOUND_TOLERANCE)
    last = np.floor((hi - origin) / size - 0.5 + BOUND_TOLERANCE)
    return first, last


def _resolve_box(values, origin, size, shape, max_cells):
    first, last = _lattice_range(values[:3], values[3:], origin, size)
    total = float(np.prod(np.maximum(last - first + 1, 0)))
    lo = np.maximum(first, 0)
    hi = np.minimum(last, shape - 1)
    extent = np.maximum(hi - lo + 1, 0)
    count = int(np.prod(extent))
    _check_limit(count, max_cells)
    clipped = int(total - count) if math.isfinite(total) else 2**63 - 1
    if count == 0:
        return Selection(clipped, cells=np.zeros((0, 3), np.int64))
    return Selection(clipped, lo=lo.astype(np.int64), hi=hi.astype(np.int64))


def _resolve_sphere(values, origin, size, shape, max_cells):
    centre, radius = values[:3], values[3]
    first, last = _lattice_range(centre - radius, centre + radius, origin, size)
    columns = np.maximum(last[:2] - first[:2] + 1, 0)
    if columns[0] * columns[1] > MAX_SPHERE_COLUMNS:
        msg = (f"sphere radius {radius} m is too large to resolve (more than "
               f"{MAX_SPHERE_COLUMNS} cell columns); use a box for regions this large")
        raise EditError(msg)
    if columns[0] * columns[1] == 0:
        return np.zeros((0, 3), np.int64), 0
    i = np.arange(first[0], last[0] + 1)
    j = np.arange(first[1], last[1] + 1)
    ii, jj = np.meshgrid(i, j, indexing="ij")
    cx = origin[0] + (ii + 0.5) * size - centre[0]
    cy = origin[1] + (jj + 0.5) * size - centre[1]
    rest = radius * radius - cx * cx - cy * cy
    half = np.sqrt(np.maximum(rest, 0))
    kz_lo = np.where(rest >= 0, np.ceil((centre[2] - half - origin[2]) / size - 0.5 - BOUND_TOLERANCE), 0)
    kz_hi = np.where(rest >= 0, np.floor((centre[2] + half - origin[2]) / size - 0.5 + BOUND_TOLERANCE), -1)
    total = int(np.maximum(kz_hi - kz_lo + 1, 0).sum())
    column_inside = (ii >= 0) & (ii < shape[0]) & (jj >= 0) & (jj < shape[1])
    k_lo = np.maximum(kz_lo, 0)
    k_hi = np.minimum(kz_hi, shape[2] - 1)
    per_column = np.where(column_inside, np.maximum(k_hi - k_lo + 1, 0), 0)
    count = int(per_column.sum())
    _check_limit(count, max_cells)
    clipped = total - count
    if count == 0:
        return np.zeros((0, 3), np.int64), clipped
    sel = per_column > 0
    ci, cj = ii[sel].astype(np.int64), jj[sel].astype(np.int64)
    lo, n = k_lo[sel].astype(np.int64), per_column[sel].astype(np.int64)
    reps = np.repeat(np.arange(ci.size), n)
    offsets = np.arange(reps.size) - np.repeat(np.cumsum(n) - n, n)
    inside = np.stack([ci[reps], cj[reps], lo[reps] + offsets], axis=1)
    return inside, clipped


def _apply(world: World, selection: Selection, select, value_for,
           protected: int | None = None) -> EditResult:
    """Set the selected cells for which ``select(before)`` holds to ``value_for(before)``;
    cells holding ``protected`` are left alone."""
    if protected is not None:
        chooses = select
        select = lambda before: chooses(before) & (before != protected)  # noqa: E731
    if selection.cells is not None:
        i, j, k = selection.cells.T
        before = world.grid[i, j, k]
        chosen = select(before)
        after = value_for(before[chosen])
        world.grid[i[chosen], j[chosen], k[chosen]] = after
        changed = selection.cells[chosen]
        bounds = (changed.min(axis=0), changed.max(axis=0)) if changed.shape[0] else None
        before = before[chosen]
    else:  # a box: work on the grid's view, no index lists
        lo, hi = selection.lo, selection.hi
        view = world.grid[lo[0]:hi[0] + 1, lo[1]:hi[1] + 1, lo[2]:hi[2] + 1]
        chosen = select(view)
        before = view[chosen]
        after = value_for(before)
        view[chosen] = after
        bounds = (lo, hi) if before.size else None
    world.ledger.record_edit(before, after)
    changed_count = int(before.size)
    return EditResult(changed_count, selection.count - changed_count, selection.clipped, bounds)


def spawn(world: World, region: Region, element: int, mode: str = "fill",
          max_cells: int | None = None, known_ids: frozenset[int] | None = None,
          protected: int | None = None) -> EditResult:
    """Put ``element`` into the region. ``fill`` fills vacuum only; ``replace`` overwrites."""
    if element == 0:
        msg = "spawn element must not be vacuum (removing matter is what remove is for)"
        raise EditError(msg)
    if element == protected:
        msg = "spawn element must not be agent: bodies come only from spawn_agent (add_agent)"
        raise EditError(msg)
    if known_ids is not None and element not in known_ids:
        msg = f"unknown element id {element}; known ids: {sorted(known_ids)}"
        raise EditError(msg)
    if mode not in SPAWN_MODES:
        msg = f"unknown mode {mode!r}; allowed: {', '.join(SPAWN_MODES)}"
        raise EditError(msg)
    selection = resolve(world, region, max_cells)
    value = np.uint8(element)
    if mode == "fill":
        select = lambda before: before == 0  # noqa: E731
    else:
        select = lambda before: before != value  # noqa: E731
    return _apply(world, selection, select, lambda b: np.full(b.shape, value, np.uint8),
                  protected)


def remove(world: World, region: Region, element: int | None = None,
           max_cells: int | None = None, protected: int | None = None) -> EditResult:
    """Take matter out of the region (only ``element``, when given)."""
    if element == 0:
        msg = "remove element must not be vacuum: name the element to remove, or none for all"
        raise EditError(msg)
    if element is not None and element == protected:
        msg = "remove element must not be agent: bodies go only through remove_agent"
        raise EditError(msg)
    selection = resolve(world, region, max_cells)
    if element is None:
        select = lambda before: before != 0  # noqa: E731
    else:
        select = lambda before: before == np.uint8(element)  # noqa: E731
    return _apply(world, selection, select, np.zeros_like, protected)


def clear(world: World, protected: int | None = None) -> EditResult:
    """Remove all matter (but the ``protected`` element's cells)."""
    if protected is None or not len(world.agents):
        before = world.grid[world.grid != 0]
        world.grid[...] = 0
    else:
        chosen = (world.grid != 0) & (world.grid != protected)
        before = world.grid[chosen]
        world.grid[chosen] = 0
    world.ledger.record_edit(before, np.zeros_like(before))
    bounds = (np.zeros(3, np.int64), np.array(world.shape) - 1) if before.size else None
    return EditResult(int(before.size), int(world.grid.size - before.size), 0, bounds)

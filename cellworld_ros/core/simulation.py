"""A world, its element table and the kernel's caches: the object a user steps and edits."""

from __future__ import annotations

import numpy as np

from . import edits
from .elements import ElementTable
from .errors import EditError
from .jit import threads
from .kernels import margolus
from .ledger import count_elements, undefined_ids
from .partition import next_offsets
from .rng import DOMAIN_BLOCK, step_key
from .rules import TILE, partition_bit
from .world import World, state_hash


class Simulation:
    """Steps and edits one :class:`World` under one :class:`ElementTable`.

    ``skip_settled`` turns on the settled-tile cache; it never changes the result (the rules'
    determinism invariant), only the time a step takes. The cache is derived, not state: any
    change to ``world.grid`` made outside these methods must be followed by :meth:`invalidate`.
    """

    def __init__(self, world: World, table: ElementTable, skip_settled: bool = True) -> None:
        unknown = undefined_ids(world.grid, (e.id for e in table.elements))
        if unknown:
            msg = f"world holds element ids {unknown} that the table does not define"
            raise EditError(msg)
        self.world = world
        self.table = table
        self.skip_settled = skip_settled
        tiles = tuple(-(-n // TILE) for n in world.shape)
        self._stable = np.zeros(tiles, dtype=np.uint8)
        self._dirty = np.zeros(tiles, dtype=np.uint8)
        self._counts = np.zeros((margolus.GROUPS, max(len(table.reactions), 1)), dtype=np.int64)
        self._paths = np.zeros((margolus.GROUPS, margolus.PATH_SLOTS), dtype=np.int64)
        self._blocks_stepped = 0  # every block of every partition stepped since the last reset
        self._known = frozenset(e.id for e in table.elements)
        self._tables = margolus.kernel_tables(table)

    # -- stepping ----------------------------------------------------------------------------
    def step(self, steps: int = 1) -> None:
        """Advance ``steps`` steps.

        The Python around each kernel call is kept to a few statements (a small world's step
        is tens of microseconds): the reactions of all the steps are booked once, when the
        call ends, so that every reaction the kernel fired is in the ledger even when an
        exception ends the call early."""
        w, t = self.world, self.table
        nx, ny, nz = w.shape
        self._counts[...] = 0
        workers = threads()
        try:
            for _ in range(steps):
                ox, oy, oz = w.offsets
                self._blocks_stepped += ((nx + ox + 1) // 2) * ((ny + oy + 1) // 2) * (
                    (nz + oz + 1) // 2)
                margolus.step_world(
                    w.grid, w.offsets, np.uint64(step_key(w.seed, w.step, DOMAIN_BLOCK)),
                    self._tables, self._stable, self._dirty, self.skip_settled, self._counts,
                    self._paths, workers)
                if self.skip_settled:
                    margolus.settle_tiles(self._stable, self._dirty, partition_bit(w.offsets))
                w.step += 1
                w.offsets = next_offsets(w.seed, w.step, w.offsets)
        finally:
            if t.reactions:
                w.ledger.record_reactions(self._counts.sum(axis=0), t.reaction_consumes,
                                           t.reaction_produces)

    def invalidate(self) -> None:
        """Forget every settled tile (after the grid was changed from outside)."""
        self._stable[...] = 0

    def _forget(self, bounds) -> None:
        """Forget the settled tiles within one cell of the box ``bounds`` (lo, hi inclusive)."""
        if bounds is None:
            return
        lo = np.maximum(bounds[0] - 1, 0) // TILE
        hi = np.minimum(bounds[1] + 1, np.array(self.world.shape) - 1) // TILE
        self._stable[lo[0]:hi[0] + 1, lo[1]:hi[1] + 1, lo[2]:hi[2] + 1] = 0

    # -- edits -------------------------------------------------------------------------------
    def element_id(self, name: str) -> int:
        try:
            return self.table.id_of(name)
        except KeyError as exc:
            raise EditError(exc.args[0]) from None

    def spawn(self, region: edits.Region, element: str, mode: str = "fill",
              max_cells: int | None = None) -> edits.EditResult:
        result = edits.spawn(self.world, region, self.element_id(element), mode, max_cells,
                             self._known)
        self._forget(result.changed_bounds)
        return result

    def remove(self, region: edits.Region, element: str | None = None,
               max_cells: int | None = None) -> edits.EditResult:
        element_id = None if element is None else self.element_id(element)
        result = edits.remove(self.world, region, element_id, max_cells)
        self._forget(result.changed_bounds)
        return result

    def clear(self) -> edits.EditResult:
        result = edits.clear(self.world)
        self.invalidate()
        return result

    def replace_world(self, world: World) -> None:
        """Continue from another world of the same shape (a reset or a loaded snapshot)."""
        if world.shape != self.world.shape:
            msg = f"world of shape {world.shape} cannot replace one of shape {self.world.shape}"
            raise EditError(msg)
        self.world = world
        self.invalidate()

    # -- reading -----------------------------------------------------------------------------
    def block_paths(self, reset: bool = False) -> dict[str, int]:
        """Blocks that took each path of the kernel since the last reset (the benchmark's
        shares): ``settled`` (skipped with their tile), ``nothing``, ``fall``, ``general``."""
        totals = self._paths.sum(axis=0)
        paths = {"nothing": int(totals[margolus.PATH_NOTHING]),
                 "fall": int(totals[margolus.PATH_FALL]),
                 "general": int(totals[margolus.PATH_GENERAL])}
        paths = {"settled": self._blocks_stepped - sum(paths.values()), **paths}
        if reset:
            self._paths[...] = 0
            self._blocks_stepped = 0
        return paths

    def counts(self) -> np.ndarray:
        return count_elements(self.world.grid, self.table.size)

    def balanced(self) -> bool:
        return self.world.ledger.balanced(self.world.grid)

    def state_hash(self) -> str:
        return state_hash(self.world)

"""Many worlds of one shape and one element table stepped in one jitted call.

A :class:`Batch` holds B slots. :meth:`Batch.adopt` puts a :class:`~.simulation.Simulation` in
a slot: its grid, settled-tile cache, kernel scratch and agents' rows are copied into the
batch's stacked arrays, and the Simulation is given views of its own slices back, so that
everything else it does (observations, edits, dig and place, snapshots) still works on it in
place. :meth:`Batch.step` then does exactly what :meth:`Simulation.step` does for every world,
in one call (:func:`step_batch`): the agents' turn, the automaton's step under the world's
partition offsets and key, the settled tiles, the step counter and the next offsets; the
reactions are booked on each world's ledger after the call.

A Simulation that replaces its world or adds or removes an agent afterwards is no longer bound
to its slot: adopt it again.
"""

from __future__ import annotations

import numpy as np

from . import agents as bodies
from .elements import ElementTable
from .errors import EditError
from .jit import jit, threads
from .kernels import agents as agent_kernel
from .kernels import margolus
from .partition import _keeps
from .rng import DOMAIN_BLOCK, step_key
from .rules import TILE
from .simulation import Simulation


@jit
def step_batch(active, grids, offsets, seeds, steps, blocks, tables, stable, dirty,
               use_stable, counts, paths, workers, ints, carried, tool, free, solid, wall,
               agent_id, cos, sin) -> None:
    """One step of every world ``b`` of the batch with ``active[b]``, as Simulation.step
    takes it: arrays are stacked on a first axis of B (``offsets[b]`` the world's partition
    offsets, ``seeds[b]`` and ``steps[b]`` its seed and step counter, ``blocks[b]`` the blocks
    stepped, all updated in place)."""
    for b in range(grids.shape[0]):
        if not active[b]:
            continue
        grid = grids[b]
        agent_kernel.step_agents(grid, ints[b], carried[b], tool[b], free, solid, wall, agent_id,
                                 stable[b], TILE, cos, sin)
        ox, oy, oz = offsets[b, 0], offsets[b, 1], offsets[b, 2]
        nx, ny, nz = grid.shape
        blocks[b] += ((nx + ox + 1) // 2) * ((ny + oy + 1) // 2) * ((nz + oz + 1) // 2)
        margolus.step_world(grid, (ox, oy, oz), step_key(seeds[b], steps[b], DOMAIN_BLOCK),
                            tables, stable[b], dirty[b], use_stable, counts[b], paths[b],
                            workers)
        if use_stable:
            margolus.settle_tiles(stable[b], dirty[b], 1 << (ox + 2 * oy + 4 * oz))
        step = steps[b] + 1
        steps[b] = step
        # partition.next_offsets
        offsets[b, 0] = ox if _keeps(seeds[b], step, 0) else 1 - ox
        offsets[b, 1] = oy if _keeps(seeds[b], step, 1) else 1 - oy
        offsets[b, 2] = step % 2


class Batch:
    """``size`` worlds of ``shape`` under ``table``, each with ``agents`` bodies."""

    def __init__(self, size: int, shape: tuple[int, int, int], table: ElementTable,
                 agents: int = 1, skip_settled: bool = True) -> None:
        if isinstance(size, bool) or not isinstance(size, int) or size < 1:
            msg = f"a batch needs a whole number of worlds >= 1, got {size!r}"
            raise ValueError(msg)
        self.size, self.shape, self.table, self.agents = size, tuple(shape), table, agents
        self.skip_settled = skip_settled
        tiles = tuple(-(-n // TILE) for n in self.shape)
        reactions = max(len(table.reactions), 1)
        self.grids = np.zeros((size, *self.shape), np.uint8)
        self.stable = np.zeros((size, *tiles), np.uint8)
        self.dirty = np.zeros((size, *tiles), np.uint8)
        self.counts = np.zeros((size, margolus.GROUPS, reactions), np.int64)
        self.paths = np.zeros((size, margolus.GROUPS, margolus.PATH_SLOTS), np.int64)
        self.ints = np.zeros((size, agents, agent_kernel.COLUMNS), np.int64)
        self.carried = np.zeros((size, agents, table.size), np.int64)
        self.tool = np.zeros((size, agents, table.size), np.int64)
        self.offsets = np.zeros((size, 3), np.int64)
        self.seeds = np.zeros(size, np.uint64)
        self.steps = np.zeros(size, np.int64)
        self.blocks = np.zeros(size, np.int64)
        self.sims: list[Simulation | None] = [None] * size
        self._tables = margolus.kernel_tables(table)
        self._agent_tables = bodies.agent_tables(table)

    def adopt(self, index: int, sim: Simulation) -> None:
        """Bind ``sim`` to slot ``index`` (its state moves into the batch's arrays)."""
        w = sim.world
        if w.shape != self.shape or len(w.agents) != self.agents or sim.table is not self.table \
                or sim.skip_settled != self.skip_settled:
            msg = (f"slot {index} takes a world of shape {self.shape} with {self.agents} agents "
                   f"under the batch's table, got shape {w.shape} with {len(w.agents)} agents")
            raise EditError(msg)
        pairs = ((self.grids, w, "grid"), (self.stable, sim, "_stable"),
                 (self.dirty, sim, "_dirty"), (self.counts, sim, "_counts"),
                 (self.paths, sim, "_paths"), (self.ints, w.agents, "ints"),
                 (self.carried, w.agents, "carried"), (self.tool, w.agents, "tool"))
        for stacked, owner, name in pairs:
            stacked[index] = getattr(owner, name)
            setattr(owner, name, stacked[index])  # a view: the Simulation works on the slot
        self.offsets[index] = w.offsets
        self.seeds[index] = w.seed
        self.steps[index] = w.step
        self.blocks[index] = 0
        self.sims[index] = sim

    def step(self, active: np.ndarray | None = None) -> None:
        """One step of every world, or of those with ``active[b]`` (a bool per slot); each
        stepped slot must hold a Simulation."""
        active = np.ones(self.size, np.bool_) if active is None else \
            np.asarray(active, np.bool_)
        if active.shape != (self.size,):
            msg = f"active needs one bool per slot ({self.size}), got shape {active.shape}"
            raise ValueError(msg)
        empty = [b for b in range(self.size) if active[b] and self.sims[b] is None]
        if empty:
            msg = f"batch slots {empty} hold no simulation: adopt one first"
            raise EditError(msg)
        self.counts[...] = 0
        a = self._agent_tables
        step_batch(active, self.grids, self.offsets, self.seeds, self.steps, self.blocks, self._tables,
                   self.stable, self.dirty, self.skip_settled, self.counts, self.paths,
                   threads(), self.ints, self.carried, self.tool, a.free, a.solid, a.wall,
                   a.agent_id, a.cos, a.sin)
        t = self.table
        for b, sim in enumerate(self.sims):
            if not active[b]:
                continue
            w = sim.world
            w.step = int(self.steps[b])
            w.offsets = tuple(int(v) for v in self.offsets[b])
            sim._blocks_stepped += int(self.blocks[b])
            if t.reactions:
                w.ledger.record_reactions(self.counts[b].sum(axis=0), t.reaction_consumes,
                                          t.reaction_produces)
        self.blocks[...] = 0

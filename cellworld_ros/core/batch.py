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
from numba import prange

from . import agents as bodies
from .elements import ElementTable
from .errors import EditError
from .jit import jit_parallel, jit_step_parallel
from .kernels import agents as agent_kernel
from .kernels import margolus
from .kernels.summary import _book_reactions
from .partition import _keeps
from .rng import DOMAIN_BLOCK, step_key
from .rules import TILE
from .simulation import Simulation


@jit_step_parallel
def step_batch(active, grids, offsets, seeds, steps, blocks, tables, stable, dirty,
               use_stable, counts, paths, ints, carried, tool, free, solid, wall, agent_id, cos,
               sin, consumes, produces, consumed, produced, view_k, view_wall, views) -> None:
    """One step of every world ``b`` of the batch with ``active[b]``, as Simulation.step
    takes it: arrays are stacked on a first axis of B (``offsets[b]`` the world's partition
    offsets, ``seeds[b]`` and ``steps[b]`` its seed and step counter, ``blocks[b]`` the blocks
    stepped, ``consumed[b]`` and ``produced[b]`` its ledger's reaction counts, all updated in
    place). The worlds share out over the threads, one world per iteration: a small world
    steps faster on one thread than it wakes a second, and the worlds are independent, so the
    result is the same whatever the thread count. With ``view_k`` > 0, agent 0's voxel view
    of every world, stepped or not, goes into ``views[b]`` afterwards (:func:`observe_batch`'s
    cells, in the same call: one parallel dispatch instead of two)."""
    for b in prange(grids.shape[0]):
        if not active[b]:
            if view_k > 0:
                agent_kernel.observe_voxels(grids[b], ints[b], 0, view_k, view_wall, views[b])
            continue
        grid = grids[b]
        counts[b] = 0
        agent_kernel.step_agents(grid, ints[b], carried[b], tool[b], free, solid, wall, agent_id,
                                 stable[b], TILE, cos, sin)
        ox, oy, oz = offsets[b, 0], offsets[b, 1], offsets[b, 2]
        nx, ny, nz = grid.shape
        blocks[b] += ((nx + ox + 1) // 2) * ((ny + oy + 1) // 2) * ((nz + oz + 1) // 2)
        margolus.step_worker(grid, (ox, oy, oz), step_key(seeds[b], steps[b], DOMAIN_BLOCK),
                             tables, stable[b], dirty[b], use_stable, counts[b], paths[b], 0, 1,
                             np.zeros(margolus.SHARE_STRIDE, dtype=np.int64))
        if use_stable:
            margolus.settle_tiles(stable[b], dirty[b], 1 << (ox + 2 * oy + 4 * oz))
        step = steps[b] + 1
        steps[b] = step
        # partition.next_offsets
        offsets[b, 0] = ox if _keeps(seeds[b], step, 0) else 1 - ox
        offsets[b, 1] = oy if _keeps(seeds[b], step, 1) else 1 - oy
        offsets[b, 2] = step % 2
        _book_reactions(counts[b], consumes, produces, consumed[b], produced[b])
        if view_k > 0:
            agent_kernel.observe_voxels(grid, ints[b], 0, view_k, view_wall, views[b])


@jit_parallel
def observe_batch(grids, ints, k: int, wall: int, out) -> None:
    """``kernels.agents.observe_voxels`` of agent 0 of every world into ``out[b]`` (B, k, k,
    k), the worlds shared out over the threads."""
    for b in prange(grids.shape[0]):
        agent_kernel.observe_voxels(grids[b], ints[b], 0, k, wall, out[b])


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
        self.consumed = np.zeros((size, table.size), np.int64)
        self.produced = np.zeros((size, table.size), np.int64)
        self.offsets = np.zeros((size, 3), np.int64)
        self.seeds = np.zeros(size, np.uint64)
        self.steps = np.zeros(size, np.int64)
        self.blocks = np.zeros(size, np.int64)
        self.sims: list[Simulation | None] = [None] * size
        self._tables = margolus.kernel_tables(table)
        self._agent_tables = bodies.agent_tables(table)
        self._stale = np.zeros(size, np.bool_)  # slots stepped since their sim was brought up to date
        self._all = np.ones(size, np.bool_)
        self._held = np.zeros(size, np.bool_)  # slots that hold a Simulation
        self._no_views = np.zeros((size, 0, 0, 0), np.uint8)  # step_batch's views when none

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
                 (self.carried, w.agents, "carried"), (self.tool, w.agents, "tool"),
                 (self.consumed, w.ledger, "consumed"), (self.produced, w.ledger, "produced"))
        for stacked, owner, name in pairs:
            stacked[index] = getattr(owner, name)
            setattr(owner, name, stacked[index])  # a view: the Simulation works on the slot
        self.offsets[index] = w.offsets
        self.seeds[index] = w.seed
        self.steps[index] = w.step
        self.blocks[index] = 0
        self.sims[index] = sim
        self._held[index] = True
        self._stale[index] = False

    def step(self, active: np.ndarray | None = None, sync: bool = True,
             views: tuple[int, np.ndarray] | None = None) -> None:
        """One step of every world, or of those with ``active[b]`` (a bool per slot); each
        stepped slot must hold a Simulation. Parallel over worlds, on the calling thread's
        numba thread count. ``views=(k, out)``: afterwards, :meth:`observe_voxels` of every
        world (stepped or not) into ``out``, in the same call.

        With ``sync=False`` the worlds' step counters, partition offsets and block counts
        (plain Python values of each World and Simulation) are left behind in the batch's
        arrays until :meth:`sync`: the vector environment's step then costs no Python per
        world. Everything else (grid, agents, ledger, tile caches) is a view of the batch and
        is always current."""
        active = self._all if active is None else np.asarray(active, np.bool_)
        if active.shape != (self.size,):
            msg = f"active needs one bool per slot ({self.size}), got shape {active.shape}"
            raise ValueError(msg)
        if not self._held.all() and (active & ~self._held).any():
            empty = [b for b in range(self.size) if active[b] and self.sims[b] is None]
            msg = f"batch slots {empty} hold no simulation: adopt one first"
            raise EditError(msg)
        if views is None:
            k, out = 0, self._no_views
        else:
            k, out = views
            self._check_views(k, out)
        a, t = self._agent_tables, self.table
        step_batch(active, self.grids, self.offsets, self.seeds, self.steps, self.blocks,
                   self._tables, self.stable, self.dirty, self.skip_settled, self.counts,
                   self.paths, self.ints, self.carried, self.tool, a.free, a.solid, a.wall,
                   a.agent_id, a.cos, a.sin, t.reaction_consumes, t.reaction_produces,
                   self.consumed, self.produced, k, t.wall, out)
        self._stale |= active
        if sync:
            self.sync()

    def sync(self) -> None:
        """Bring every stepped world's step counter, offsets and block count up to date."""
        for b in np.flatnonzero(self._stale):
            sim = self.sims[b]
            w = sim.world
            w.step = int(self.steps[b])
            w.offsets = tuple(int(v) for v in self.offsets[b])
            sim._blocks_stepped += int(self.blocks[b])
            self.blocks[b] = 0
        self._stale[...] = False

    def observe_voxels(self, k: int, out: np.ndarray) -> None:
        """Agent 0's ``Simulation.observe_voxels(..., k)`` of every world into ``out`` (B, k,
        k, k) uint8, in one call."""
        self._check_views(k, out)
        observe_batch(self.grids, self.ints, k, self.table.wall, out)

    def _check_views(self, k: int, out: np.ndarray) -> None:
        if k < 1 or out.shape != (self.size, k, k, k) or out.dtype != np.uint8:
            msg = f"out must be uint8 of shape {(self.size, k, k, k)}, got {out.dtype} {out.shape}"
            raise ValueError(msg)

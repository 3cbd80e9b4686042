"""A world, its element table and the kernel's caches: the object a user steps and edits."""

from __future__ import annotations

import numpy as np

from . import agents as bodies
from . import edits
from .agents import ACTIONS, AgentState, ToolResult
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

    Agents (docs/agents.md): bodies added with :meth:`add_agent` act at the start of every
    step, in name order, before the automaton steps; :meth:`dig` and :meth:`place` act at
    once, between steps, as edits do. Every refusal raises :class:`EditError` and changes
    nothing.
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
        self._tables, self._agent_tables = _compiled(table)
        # edits never change bodies (None: the table has no agent element)
        self._protected = self._agent_tables.agent_id if self._agent_tables.agent_id >= 0 \
            else None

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
                if len(w.agents):
                    bodies.step(w, self._agent_tables, self._stable)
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
                w.ledger.record_reactions(self._counts, t.reaction_consumes,
                                           t.reaction_produces)

    def invalidate(self) -> None:
        """Forget every settled tile (after the grid was changed from outside)."""
        self._stable[...] = 0

    def _forget(self, bounds) -> None:
        """Forget the settled tiles within one cell of the box ``bounds`` (lo, hi inclusive)."""
        if bounds is None:
            return
        lo, hi = (int(v) for v in bounds[0]), (int(v) for v in bounds[1])
        bodies.kernel.forget_tiles(self._stable, TILE, self.world.shape, *lo, *hi)

    # -- agents ------------------------------------------------------------------------------
    def add_agent(self, name: str, cell, yaw: float = 0.0, size=bodies.DEFAULT_SIZE,
                  capacity: int = bodies.DEFAULT_CAPACITY) -> AgentState:
        """A new body of ``size`` cells whose lowest cell is ``cell``, heading ``yaw`` radians
        (0 = +x, counter-clockwise); every body cell must be vacuum."""
        return self._state(self.add_body(name, cell, yaw, size, capacity))

    def add_body(self, name: str, cell, yaw: float = 0.0, size=bodies.DEFAULT_SIZE,
                 capacity: int = bodies.DEFAULT_CAPACITY) -> int:
        """:meth:`add_agent` returning the new agent's index instead of its
        :class:`AgentState` (an env's reset has no use for one, and building it cost a
        fifth of the reset's add)."""
        return bodies.add(self.world, self._agent_tables, self._stable, name, cell, yaw, size,
                          capacity)

    def remove_agent(self, name: str) -> ToolResult:
        """Take a body out; what it carried goes back around it (``returned``), what does not
        fit is booked as removed (``lost``)."""
        return bodies.remove(self.world, self._agent_tables, self._stable, name)

    def agents(self) -> list[str]:
        """The agents' names, in the order they act."""
        return list(self.world.agents.names)

    def agent(self, name: str) -> AgentState:
        return self._state(self.world.agents.index(name))

    def _state(self, a: int) -> AgentState:
        w = self.world
        supported = bool(bodies.kernel.supported(w.grid, self._agent_tables.solid,
                                                 w.agents.ints[a]))
        return bodies.state_of(w.agents, a, self._agent_tables.names, supported)

    def act(self, name: str, action: str | int) -> None:
        """One discrete action (a name of ``ACTIONS`` or its index) for the next step."""
        a = self.world.agents.index(name)
        self.world.agents.ints[a, bodies.kernel.ACTION] = _action_code(action)

    def act_all(self, codes) -> None:
        """One discrete action code per agent (in :meth:`agents` order) for the next step."""
        codes = np.asarray(codes)
        n = len(self.world.agents)
        if codes.shape != (n,) or not np.issubdtype(codes.dtype, np.integer) or (
                n and (codes.min() < 0 or codes.max() >= len(ACTIONS))):
            msg = (f"act_all needs {n} action codes from 0 to {len(ACTIONS) - 1}, got "
                   f"{codes.tolist()!r}")
            raise EditError(msg)
        self.world.agents.ints[:, bodies.kernel.ACTION] = codes

    def command(self, name: str, forward: float = 0.0, lateral: float = 0.0,
                turn: float = 0.0, jump: bool = False) -> None:
        """A velocity held until changed: ``forward`` and ``lateral`` (+ = left) in cells per
        step, ``turn`` in radians per step (+ = counter-clockwise); ``jump`` asks for a jump
        every step the body can."""
        self.world.agents.index(name)  # an unknown name first
        forward = bodies.check_number("forward", forward, bodies.MAX_SPEED)
        lateral = bodies.check_number("lateral", lateral, bodies.MAX_SPEED)
        turn = bodies.check_number("turn", turn, np.pi)
        if not isinstance(jump, (bool, np.bool_)):
            msg = f"jump must be true or false, got {jump!r}"
            raise EditError(msg)
        speed, rate = bodies.MAX_SPEED_FIXED, bodies.MAX_TURN_FIXED
        clamp = lambda value, limit: max(-limit, min(limit, value))  # noqa: E731 (rounding)
        self.command_fixed(name, clamp(bodies.speed_to_fixed(forward), speed),
                           clamp(bodies.speed_to_fixed(lateral), speed),
                           clamp(bodies.turn_rate_to_fixed(turn), rate), bool(jump))

    def command_fixed(self, name: str, forward: int, lateral: int, turn: int,
                      jump: bool) -> None:
        """:meth:`command` in the core's own units, as the state hash and replay see it:
        1/65536 cell per step and 1/65536 turn per step (``AgentState.command_fixed``)."""
        a = self.world.agents.index(name)
        limits = (("forward", forward, bodies.MAX_SPEED_FIXED),
                  ("lateral", lateral, bodies.MAX_SPEED_FIXED),
                  ("turn", turn, bodies.MAX_TURN_FIXED))
        for what, value, limit in limits:
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) \
                    or abs(value) > limit:
                msg = f"{what} must be a whole number from {-limit} to {limit}, got {value!r}"
                raise EditError(msg)
        row = self.world.agents.ints[a]
        k = bodies.kernel
        row[k.CMD_FORWARD], row[k.CMD_LATERAL], row[k.CMD_TURN] = forward, lateral, turn
        row[k.CMD_JUMP] = int(bool(jump))

    def dig(self, name: str, target="front", count: int = 1, reach: int = 1) -> ToolResult:
        """Take up to ``count`` cells of matter from ``target`` into the agent's inventory,
        nearest first, until its capacity."""
        return bodies.use_tool(self.world, self._agent_tables, self._stable, name, True,
                               target, count, None, reach)

    def place(self, name: str, target="front", count: int = 1, element: str | None = None,
              reach: int = 1) -> ToolResult:
        """Put up to ``count`` carried cells of ``element`` (default: the one carried most)
        into the target's vacuum cells, lowest first."""
        return bodies.use_tool(self.world, self._agent_tables, self._stable, name, False,
                               target, count, element, reach)

    def observe_voxels(self, name: str, k: int = 9) -> np.ndarray:
        """The k x k x k element ids around the agent, axes (forward, left, up); cells
        outside the world read as the table's wall id."""
        k = bodies.check_integers("k", [k], 1, 1, bodies.MAX_VIEW)[0]
        out = np.empty((k, k, k), np.uint8)
        bodies.kernel.observe_voxels(self.world.grid, self.world.agents.ints,
                                     self.world.agents.index(name), k, self.table.wall, out)
        return out

    def observe_all_voxels(self, k: int = 9) -> np.ndarray:
        """observe_voxels of every agent (in :meth:`agents` order) in one call."""
        k = bodies.check_integers("k", [k], 1, 1, bodies.MAX_VIEW)[0]
        out = np.empty((len(self.world.agents), k, k, k), np.uint8)
        bodies.kernel.observe_all(self.world.grid, self.world.agents.ints, k, self.table.wall,
                                  out)
        return out

    def carried_counts(self) -> np.ndarray:
        """Cells all agents carry, per element id."""
        return self.world.carried()

    # -- edits -------------------------------------------------------------------------------
    def element_id(self, name: str) -> int:
        try:
            return self.table.id_of(name)
        except KeyError as exc:
            raise EditError(exc.args[0]) from None

    def spawn(self, region: edits.Region, element: str, mode: str = "fill",
              max_cells: int | None = None) -> edits.EditResult:
        result = edits.spawn(self.world, region, self.element_id(element), mode, max_cells,
                             self._known, self._protected)
        self._forget(result.changed_bounds)
        return result

    def remove(self, region: edits.Region, element: str | None = None,
               max_cells: int | None = None) -> edits.EditResult:
        element_id = None if element is None else self.element_id(element)
        result = edits.remove(self.world, region, element_id, max_cells, self._protected)
        self._forget(result.changed_bounds)
        return result

    def clear(self) -> edits.EditResult:
        result = edits.clear(self.world, self._protected)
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
        """Whether grid + carried matches the ledger, element by element."""
        return self.world.ledger.balanced(self.world.grid, self.world.carried())

    def state_hash(self) -> str:
        return state_hash(self.world)


#: What the kernels read about each element table in use, by id(table) (the table itself is
#: kept, so its id is not reused): compiled once, not for every Simulation (0.6 ms, which every
#: environment reset paid). The arrays are read-only to the kernels.
_COMPILED: dict[int, tuple[ElementTable, margolus.KernelTables, bodies.AgentTables]] = {}


def _compiled(table: ElementTable) -> tuple[margolus.KernelTables, bodies.AgentTables]:
    entry = _COMPILED.get(id(table))
    if entry is None or entry[0] is not table:
        entry = _COMPILED[id(table)] = (table, margolus.kernel_tables(table),
                                        bodies.agent_tables(table))
    return entry[1], entry[2]


def _action_code(action: str | int) -> int:
    if isinstance(action, str) and action in ACTIONS:
        return ACTIONS.index(action)
    if isinstance(action, (int, np.integer)) and not isinstance(action, bool) \
            and 0 <= action < len(ACTIONS):
        return int(action)
    msg = f"unknown action {action!r}; allowed: {', '.join(ACTIONS)} (or their index)"
    raise EditError(msg)

"""Agents: bodies of cells in the world, their pose, what they carry (docs/agents.md).

The agents of a world are one :class:`Agents` value, part of the :class:`~.world.World`: names
in sorted order (the order they act in), one row of integers per agent (the columns of
:mod:`.kernels.agents`) and one row of carried cells per element id. Everything is integers, so
the state hash and replay are exact. This module validates requests and turns rows into plain
:class:`AgentState` values; the moves and tools themselves are the jitted kernels'.
"""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .errors import EditError
from .kernels import agents as kernel
from .rules import TILE

if TYPE_CHECKING:
    from .elements import ElementTable
    from .world import World

#: Discrete actions, by code (the learning environments' Discrete action space).
ACTIONS = ("noop", "forward", "backward", "left", "right", "turn_left", "turn_right", "jump",
           "dig", "place")
TARGETS = ("front", "below", "above")
#: A ROS name token: a letter, then letters, digits or underscores.
NAME_PATTERN = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,63}")
DEFAULT_SIZE = (1, 1, 2)
DEFAULT_CAPACITY = 1000
MAX_CAPACITY = 1_000_000
MAX_COUNT = 1_000_000
#: Integers up to this magnitude are exact in float64 (check_integers' fast path).
_EXACT = 2**53
#: How far (Chebyshev, cells) a tool may reach from the body at most.
MAX_REACH = 8
#: Largest egocentric view (cells per side).
MAX_VIEW = 65
#: How far around a removed body the cells it carried may go back.
RETURN_MARGIN = 8
#: |velocity| below this many cells per step (progress stays below two cells), |turn rate|
#: below half a turn per step; the same bounds in the core's fixed point.
MAX_SPEED = 2.0
MAX_SPEED_FIXED = 2 * kernel.ONE - 1
MAX_TURN_FIXED = kernel.ONE // 2 - 1
#: The element every body is made of.
AGENT_ELEMENT = "agent"


@dataclass
class Agents:
    """The agents of one world: ``names`` sorted; ``ints[a]`` and ``carried[a]`` are agent
    ``a``'s row; ``tool[a]`` holds what its last dig or place moved, per element."""

    names: list[str]
    ints: np.ndarray
    carried: np.ndarray
    tool: np.ndarray

    @classmethod
    def none(cls, table_size: int) -> Agents:
        return cls([], np.zeros((0, kernel.COLUMNS), np.int64),
                   np.zeros((0, table_size), np.int64), np.zeros((0, table_size), np.int64))

    def __len__(self) -> int:
        return len(self.names)

    def copy(self) -> Agents:
        return Agents(list(self.names), self.ints.copy(), self.carried.copy(), self.tool.copy())

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            known = ", ".join(self.names) or "none"
            msg = f"no agent named {name!r}; agents: {known}"
            raise EditError(msg) from None

    def insert(self, name: str, row: np.ndarray) -> int:
        """Add an agent's row at its place in name order; returns its index."""
        a = int(np.searchsorted(np.array(self.names, dtype=object), name)) if self.names else 0
        self.names.insert(a, name)
        # concatenated pieces rather than np.insert (the same new arrays, a fifth of the time:
        # an env's reset adds a body)
        zeros = np.zeros((1, self.carried.shape[1]), np.int64)
        self.ints = np.concatenate((self.ints[:a], row[None], self.ints[a:]))
        self.carried = np.concatenate((self.carried[:a], zeros, self.carried[a:]))
        self.tool = np.concatenate((self.tool[:a], zeros, self.tool[a:]))
        return a

    def delete(self, a: int) -> None:
        del self.names[a]
        self.ints = np.delete(self.ints, a, axis=0)
        self.carried = np.delete(self.carried, a, axis=0)
        self.tool = np.delete(self.tool, a, axis=0)

    def box(self, a: int) -> tuple[np.ndarray, np.ndarray]:
        """Agent ``a``'s body: its lowest and highest cell (inclusive)."""
        lo = self.ints[a, kernel.X:kernel.Z + 1].copy()
        return lo, lo + self.ints[a, kernel.W:kernel.H + 1] - 1

    def carried_counts(self) -> np.ndarray:
        """Cells carried by all agents, per element id."""
        return self.carried.sum(axis=0)

    def digest_bytes(self) -> bytes:
        """Every agent's state, canonically: what the state hash folds in."""
        parts = [np.int64(len(self.names)).tobytes()]
        for a, name in enumerate(self.names):
            encoded = name.encode()
            parts += [np.int64(len(encoded)).tobytes(), encoded, self.ints[a].tobytes(),
                      self.carried[a].tobytes(), self.tool[a].tobytes()]
        return b"".join(parts)

    def to_dict(self) -> dict:
        """Plain data for a snapshot header."""
        return {"columns": kernel.COLUMNS, "names": list(self.names),
                "ints": self.ints.tolist(), "carried": self.carried.tolist(),
                "tool": self.tool.tolist()}

    @classmethod
    def from_dict(cls, data: dict, table_size: int) -> Agents:
        """The inverse of :meth:`to_dict`; ValueError, KeyError or TypeError when malformed."""
        names = [str(n) for n in data["names"]]
        n = len(names)
        if int(data["columns"]) != kernel.COLUMNS:
            msg = f"agents have {data['columns']} columns; this build has {kernel.COLUMNS}"
            raise ValueError(msg)
        # reshape raises ValueError where the numbers do not fit n rows
        ints = np.asarray(data["ints"], dtype=np.int64).reshape(n, kernel.COLUMNS)
        carried = np.asarray(data["carried"], dtype=np.int64).reshape(n, table_size)
        tool = np.asarray(data["tool"], dtype=np.int64).reshape(n, table_size)
        if names != sorted(names) or len(set(names)) != n or not all(
                NAME_PATTERN.fullmatch(name) for name in names):
            msg = f"agent names must be distinct valid names in sorted order, got {names!r}"
            raise ValueError(msg)
        if (carried < 0).any() or (ints[:, kernel.W:kernel.H + 1] < 1).any():
            msg = "agents hold negative counts or empty bodies"
            raise ValueError(msg)
        return cls(names, ints, carried, tool)


@dataclass(frozen=True)
class ToolResult:
    """What a dig, a place or a removal moved. ``carried`` is the total carried afterwards."""

    dug: int = 0
    placed: int = 0
    carried: int = 0
    per_element: dict[str, int] = field(default_factory=dict)
    returned: int = 0
    lost: int = 0

    def summary(self) -> str:
        """The head of a reply: ``dug=N placed=N carried=N`` and the cells per element."""
        head = f"dug={self.dug} placed={self.placed} carried={self.carried}"
        if self.returned or self.lost:
            head += f" returned={self.returned} lost={self.lost}"
        return " ".join([head, *(f"{name}={n}" for name, n in self.per_element.items())])

    def as_dict(self) -> dict:
        return {"dug": self.dug, "placed": self.placed, "carried": self.carried,
                "per_element": dict(self.per_element), "returned": self.returned,
                "lost": self.lost}


@dataclass(frozen=True)
class AgentState:
    """One agent as a user reads it (``Simulation.agent``)."""

    name: str
    cells: tuple[tuple[int, int, int], tuple[int, int, int]]
    size: tuple[int, int, int]
    yaw: float
    yaw_fixed: int
    front: tuple[int, int]
    carried: dict[str, int]
    capacity: int
    blocked: dict | None
    moved: tuple[int, int, int]
    command: tuple[float, float, float, bool]
    command_fixed: tuple[int, int, int, bool]
    last_tool: ToolResult | None
    supported: bool

    def as_dict(self) -> dict:
        """Plain data (YAML- and JSON-able)."""
        return {"name": self.name, "cells": [list(self.cells[0]), list(self.cells[1])],
                "size": list(self.size), "yaw": self.yaw, "yaw_fixed": self.yaw_fixed,
                "front": list(self.front), "carried": dict(self.carried),
                "capacity": self.capacity, "blocked": self.blocked, "moved": list(self.moved),
                "command": {"forward": self.command[0], "lateral": self.command[1],
                            "turn": self.command[2], "jump": self.command[3]},
                "last_tool": None if self.last_tool is None else self.last_tool.as_dict(),
                "supported": self.supported}


# -- validation ---------------------------------------------------------------------------------
def check_name(name: object) -> str:
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        msg = (f"agent name {name!r} is not valid: a letter, then letters, digits or '_', at "
               f"most 64 characters")
        raise EditError(msg)
    return name


def check_integers(what: str, values, count: int, low: int, high: int) -> tuple[int, ...]:
    """``count`` whole numbers from ``low`` to ``high``; EditError otherwise."""
    if type(values) in (tuple, list) and len(values) == count and all(
            type(v) is int and low <= v <= high and -_EXACT <= v <= _EXACT for v in values):
        # plain ints in range, the usual call: what the float64 path below returns for them
        # (exact below 2**53), without its six NumPy calls
        return tuple(values)
    try:
        array = np.asarray(values, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        msg = f"{what} must be {count} whole numbers, got {values!r}"
        raise EditError(msg) from None
    if array.size != count:
        msg = f"{what} needs exactly {count} numbers, got {array.size}"
        raise EditError(msg)
    if not np.isfinite(array).all():
        msg = f"{what} holds a NaN or infinite number: {array.tolist()}"
        raise EditError(msg)
    if not (array == np.round(array)).all() or (array < low).any() or (array > high).any():
        msg = f"{what} must be whole numbers from {low} to {high}, got {array.tolist()}"
        raise EditError(msg)
    return tuple(int(v) for v in array)


def check_number(what: str, value, bound: float | None = None) -> float:
    """A finite number (below ``bound`` in magnitude, when given); EditError otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        msg = f"{what} must be a number, got {value!r}"
        raise EditError(msg)
    value = float(value)
    if not math.isfinite(value):
        msg = f"{what} must be finite, got {value}"
        raise EditError(msg)
    if bound is not None and abs(value) >= bound:
        msg = f"{what} must be below {bound} in magnitude, got {value}"
        raise EditError(msg)
    return value


def check_count(count) -> int:
    return check_integers("count", [count], 1, 1, MAX_COUNT)[0]


def check_reach(reach) -> int:
    return check_integers("reach", [reach], 1, 1, MAX_REACH)[0]


# -- fixed point --------------------------------------------------------------------------------
def yaw_to_fixed(radians: float) -> int:
    """Radians to 1/65536 of a turn (0 .. 65535)."""
    return int(round(radians / (2 * math.pi) * kernel.ONE)) % kernel.ONE


def yaw_from_fixed(fixed: int) -> float:
    """1/65536 of a turn to radians in [-pi, pi)."""
    turns = ((int(fixed) + kernel.ONE // 2) % kernel.ONE - kernel.ONE // 2) / kernel.ONE
    return turns * 2 * math.pi


def speed_to_fixed(cells_per_step: float) -> int:
    return int(round(cells_per_step * kernel.ONE))


def turn_rate_to_fixed(radians_per_step: float) -> int:
    return int(round(radians_per_step / (2 * math.pi) * kernel.ONE))


def new_row(cell: tuple[int, int, int], size: tuple[int, int, int], yaw: float,
            capacity: int) -> np.ndarray:
    row = np.zeros(kernel.COLUMNS, np.int64)
    row[kernel.X:kernel.Z + 1] = cell
    row[kernel.W:kernel.H + 1] = size
    row[kernel.YAW] = yaw_to_fixed(yaw)
    row[kernel.CAPACITY] = capacity
    row[kernel.BLOCKED_ELEMENT] = -1
    return row


def carried_of(agents: Agents, a: int, names: dict[int, str]) -> dict[str, int]:
    """What agent ``a`` carries, by element name (``AgentState.carried``)."""
    # over a list: iterating a NumPy row makes a scalar of every entry (an env's every info)
    return {names[e]: n for e, n in enumerate(agents.carried[a].tolist()) if n}


def last_tool_of(agents: Agents, a: int, names: dict[int, str]) -> ToolResult | None:
    """What agent ``a``'s last dig or place moved (``AgentState.last_tool``), None before
    its first."""
    tool = int(agents.ints[a, kernel.TOOL])
    if tool == kernel.TOOL_NONE:
        return None
    moved = int(agents.ints[a, kernel.TOOL_CELLS])
    dug = moved if tool == kernel.TOOL_DIG else 0
    return ToolResult(dug=dug, placed=moved - dug, carried=sum(agents.carried[a].tolist()),
                      per_element={names[e]: n for e, n in enumerate(agents.tool[a].tolist())
                                   if n})


def state_of(agents: Agents, a: int, names: dict[int, str], supported: bool) -> AgentState:
    """Agent ``a`` as plain values; ``names`` maps element ids to names (walls: 'wall')."""
    row = [int(v) for v in agents.ints[a]]
    lo = (row[kernel.X], row[kernel.Y], row[kernel.Z])
    size = (row[kernel.W], row[kernel.D], row[kernel.H])
    hi = tuple(lo[i] + size[i] - 1 for i in range(3))
    blocked = None
    if row[kernel.BLOCKED_ELEMENT] >= 0:
        blocked = {"element": names.get(row[kernel.BLOCKED_ELEMENT], "wall"),
                   "cell": (row[kernel.BLOCKED_X], row[kernel.BLOCKED_Y], row[kernel.BLOCKED_Z])}
    carried = carried_of(agents, a, names)
    last_tool = last_tool_of(agents, a, names)
    fixed = (row[kernel.CMD_FORWARD], row[kernel.CMD_LATERAL], row[kernel.CMD_TURN],
             bool(row[kernel.CMD_JUMP]))
    command = (fixed[0] / kernel.ONE, fixed[1] / kernel.ONE, fixed[2] / kernel.ONE * 2 * math.pi,
               fixed[3])
    quadrant = kernel.front_quadrant(row[kernel.YAW])
    front = ((1, 0), (0, 1), (-1, 0), (0, -1))[quadrant]
    return AgentState(name=agents.names[a], cells=(lo, hi), size=size,
                      yaw=yaw_from_fixed(row[kernel.YAW]), yaw_fixed=row[kernel.YAW], front=front,
                      carried=carried, capacity=row[kernel.CAPACITY], blocked=blocked,
                      moved=(row[kernel.MOVED_X], row[kernel.MOVED_Y], row[kernel.MOVED_Z]),
                      command=command, command_fixed=fixed, last_tool=last_tool,
                      supported=supported)


# -- operations on a world ---------------------------------------------------------------------
class AgentTables(NamedTuple):
    """What the agents' kernels read about an element table (passed as arguments: numba
    would freeze a global)."""

    free: np.ndarray       # [element]: a body may enter it (vacuum, liquid, gas)
    solid: np.ndarray      # [element]: it supports a body (agents are solid)
    wall: int              # the id that stands for the cells outside the box
    agent_id: int          # the element of bodies, or -1 when the table has none
    cos: np.ndarray
    sin: np.ndarray
    names: dict[int, str]  # element names by id, the walls' id named 'wall'


#: kernel.trig_tables once per process (read-only arrays, 3 ms to build: every Simulation, so
#: every environment reset, asks for them)
_trig_tables = functools.cache(kernel.trig_tables)


def agent_tables(table: ElementTable) -> AgentTables:
    free = np.zeros(table.size, dtype=np.bool_)
    solid = np.zeros(table.size, dtype=np.bool_)
    for e in table.elements:
        free[e.id] = e.state != "solid"
        solid[e.id] = e.state == "solid"
    agent_id = next((e.id for e in table.elements if e.name == AGENT_ELEMENT), -1)
    cos, sin = _trig_tables()
    return AgentTables(free, solid, table.wall, agent_id, cos, sin,
                       {**table.names, table.wall: "wall"})


def _need_agent_element(tables: AgentTables) -> int:
    if tables.agent_id < 0:
        msg = (f"the element table has no {AGENT_ELEMENT!r} element, so it cannot hold agents; "
               f"add one (a solid with no rules, as config/elements.yaml does)")
        raise EditError(msg)
    return tables.agent_id


def add(world: World, tables: AgentTables, stable: np.ndarray, name: str, cell, yaw: float,
        size, capacity: int) -> int:
    """Put a new body in the world (every check first: a refusal changes nothing); returns
    its index."""
    agent_id = _need_agent_element(tables)
    check_name(name)
    if name in world.agents.names:
        msg = f"an agent named {name!r} exists already"
        raise EditError(msg)
    shape = world.shape
    size = check_integers("size", size, 3, 1, max(shape))
    if any(s > n for s, n in zip(size, shape)):
        msg = f"size {list(size)} does not fit the world of {list(shape)} cells"
        raise EditError(msg)
    cell = check_integers("cell", cell, 3, -(2**40), 2**40)
    yaw = check_number("yaw", yaw)
    capacity = check_integers("capacity", [capacity], 1, 0, MAX_CAPACITY)[0]
    # on Python ints: a handful of values, where NumPy's calls cost an env's reset more
    lo, hi = cell, tuple(c + s - 1 for c, s in zip(cell, size))
    if min(lo) < 0 or any(h >= n for h, n in zip(hi, shape)):
        msg = (f"a body of size {list(size)} at cell {list(cell)} reaches outside the world of "
               f"{list(shape)} cells")
        raise EditError(msg)
    body = world.grid[lo[0]:hi[0] + 1, lo[1]:hi[1] + 1, lo[2]:hi[2] + 1]
    if body.any():
        first = np.argwhere(body)[0]
        occupied = tuple(int(v) for v in np.array(lo) + first)
        msg = (f"cell {list(occupied)} of the new body holds "
               f"{tables.names[int(body[tuple(first)])]}; every body cell must be vacuum")
        raise EditError(msg)
    body[...] = agent_id
    world.ledger.record_fill(agent_id, body.size)  # every cell was vacuum (checked above)
    kernel.forget_tiles(stable, TILE, shape, *lo, *hi)
    return world.agents.insert(name, new_row(cell, size, yaw, capacity))


def remove(world: World, tables: AgentTables, stable: np.ndarray, name: str) -> ToolResult:
    """Take a body out; what it carried goes back into the vacuum cells of its former body and
    of the box up to RETURN_MARGIN cells around it, lowest first; the rest is booked removed."""
    agents = world.agents
    a = agents.index(name)
    row = agents.ints[a]
    lo, hi = agents.box(a)
    body = world.grid[lo[0]:hi[0] + 1, lo[1]:hi[1] + 1, lo[2]:hi[2] + 1]
    world.ledger.record_edit(body.ravel().copy(), np.zeros(body.size, np.uint8))
    body[...] = 0
    shape = np.array(world.shape)
    near_lo = np.maximum(lo - RETURN_MARGIN, 0)
    near_hi = np.minimum(hi + RETURN_MARGIN, shape - 1)
    cells = kernel.box_cells(*near_lo, *near_hi)
    carried = agents.carried[a].copy()
    moved = np.zeros_like(carried)
    for element in np.flatnonzero(carried):
        kernel.transfer(world.grid, tables.agent_id, stable, TILE, row, carried, moved, cells,
                        int(element), int(carried[element]))
    lost = carried  # what did not fit
    world.ledger.removed += lost
    kernel.forget_tiles(stable, TILE, world.shape, *lo, *hi)
    agents.delete(a)
    per_element = {tables.names[e]: int(n) for e, n in enumerate(moved) if n}
    return ToolResult(placed=int(moved.sum()), carried=0, per_element=per_element,
                      returned=int(moved.sum()), lost=int(lost.sum()))


def target_cells(world: World, a: int, target, reach: int) -> np.ndarray:
    """The cells of a tool's target for agent ``a``: ``front``, ``below``, ``above`` or a
    Region whose every cell (inside the world) lies within ``reach`` of the body."""
    from . import edits  # edits imports the world, which imports this module

    row = world.agents.ints[a]
    if isinstance(target, str):
        if target not in TARGETS:
            msg = f"unknown target {target!r}; allowed: {', '.join(TARGETS)} or a region"
            raise EditError(msg)
        box = kernel.target_box(row, TARGETS.index(target), reach, world.shape)
        return kernel.box_cells(*box)
    if not isinstance(target, edits.Region):
        msg = (f"target must be one of {', '.join(TARGETS)} or a region (box, sphere, cells, "
               f"points), got {target!r}")
        raise EditError(msg)
    selection = edits.resolve(world, target, MAX_COUNT)
    cells = selection.cells if selection.cells is not None else kernel.box_cells(
        *selection.lo, *selection.hi)
    lo, hi = world.agents.box(a)
    far = np.maximum(np.maximum(lo - cells, cells - hi), 0).max(axis=1)
    if (far > reach).any():
        worst = int(np.argmax(far))
        msg = (f"target cell {cells[worst].tolist()} is {int(far[worst])} cells from agent "
               f"{world.agents.names[a]!r}'s body; its reach is {reach}")
        raise EditError(msg)
    return cells


def use_tool(world: World, tables: AgentTables, stable: np.ndarray, name: str, dig: bool,
             target, count, element: str | None, reach) -> ToolResult:
    """Dig (``dig``) or place now, between steps; every check comes first."""
    agents = world.agents
    a = agents.index(name)
    count, reach = check_count(count), check_reach(reach)
    cells = target_cells(world, a, target, reach)
    carried = agents.carried[a]
    chosen = kernel.DIGGING
    if not dig:
        if element is None:
            chosen = kernel.most_carried(carried)
            if chosen == kernel.NOTHING_CARRIED:
                msg = f"agent {name!r} carries nothing to place"
                raise EditError(msg)
        else:
            ids = {n: e for e, n in tables.names.items()}
            if element not in ids or element == "wall" or ids[element] == 0:
                msg = f"unknown element {element!r} to place"
                raise EditError(msg)
            chosen = ids[element]
            if carried[chosen] == 0:
                held = ", ".join(f"{tables.names[e]}={n}" for e, n in enumerate(carried) if n)
                msg = f"agent {name!r} carries no {element} (it carries: {held or 'nothing'})"
                raise EditError(msg)
    row, tool = agents.ints[a], agents.tool[a]
    tool[:] = 0
    moved = kernel.transfer(world.grid, tables.agent_id, stable, TILE, row, carried, tool,
                            cells, chosen, count)
    row[kernel.TOOL] = kernel.TOOL_DIG if dig else kernel.TOOL_PLACE
    row[kernel.TOOL_CELLS] = moved
    per_element = {tables.names[e]: int(n) for e, n in enumerate(tool) if n}
    return ToolResult(dug=moved if dig else 0, placed=0 if dig else moved,
                      carried=int(carried.sum()), per_element=per_element)


def step(world: World, tables: AgentTables, stable: np.ndarray) -> None:
    """Every agent's turn of one step (before the automaton's step)."""
    agents = world.agents
    kernel.step_agents(world.grid, agents.ints, agents.carried, agents.tool, tables.free,
                       tables.solid, tables.wall, tables.agent_id, stable, TILE, tables.cos,
                       tables.sin)

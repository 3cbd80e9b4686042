"""The world as the node serves it, without ROS: load, step, edit, save, report.

Three objects, from the outside in: a :class:`ServedWorld` (this module: the lock, the request
checks, the snapshot folder, the edit numbering, the step rate) holds a
:class:`~cellworld_ros.core.Simulation` (the kernel and its caches), which steps and edits a
:class:`~cellworld_ros.core.World` (the state itself: grid, step, seed, ledger), reached here as
:attr:`ServedWorld.state`.

The node class only wires topics, services and timers to this object; each method takes plain
values, returns plain values and raises ``RequestError`` or a core error for a refused request
(the world is then unchanged). One lock serialises every access, so callbacks on any thread
see a consistent world.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core import (CellworldError, ElementTable, ElementTableError, SceneError, Simulation,
                    World, build_world, find_scene, load_element_table, load_scene, load_snapshot,
                    save_snapshot)
from ..core.edits import EditResult
from . import requests
from .parameters import ConfigError, NodeConfig
from .paths import config_dir

#: Steps over which the achieved step rate is averaged.
RATE_WINDOW = 50


@dataclass(frozen=True)
class EditOutcome:
    """What an applied change did, for the reply and for ``~/edits``."""

    step: int
    result: EditResult
    state_hash: str
    #: The edit's number in this run, from 1 (a reset or a load starts a run, as its edit 1).
    seq: int


class ServedWorld:
    def __init__(self, config: NodeConfig) -> None:
        self.config = config
        try:
            self.table: ElementTable = load_element_table(config.elements_file)
            scene_path = find_scene(config.scene, config_dir() / "scenes")
            self.scene = load_scene(scene_path)
            self.simulation = Simulation(self._initial_world(), self.table)
        except (SceneError, ElementTableError) as exc:
            raise ConfigError(str(exc)) from None
        except CellworldError as exc:
            msg = f"scene {config.scene!r}: {exc}"
            raise ConfigError(msg) from None
        self.lock = threading.Lock()
        self.max_edit_cells = config.max_edit_cells  # may change at run time
        self.version = 0  # bumped by every change of the grid
        self.edits_in_run = 0
        self.snapshot_info: dict = {}
        #: The agents of the node's parameters (AgentSpec: ``add_to(simulation)``, ``as_dict()``),
        #: added after the scene's at the start and at every reset.
        self.start_agents: list = []
        self._step_times: deque[float] = deque(maxlen=RATE_WINDOW)
        self._step_stamps: deque[float] = deque(maxlen=RATE_WINDOW)

    @property
    def state(self) -> World:
        """The world state (grid, step, seed, ledger) being served."""
        return self.simulation.world

    def _initial_world(self) -> World:
        c = self.config
        return build_world(self.scene, self.table, size=c.world_size, voxel_size=c.voxel_size,
                           origin=c.origin, seed=c.seed)

    # -- stepping ----------------------------------------------------------------------------
    def step(self, steps: int = 1) -> None:
        with self.lock:
            for _ in range(steps):
                start = time.perf_counter()
                self.simulation.step()
                end = time.perf_counter()
                self._step_times.append(end - start)
                self._step_stamps.append(end)
            self.version += 1

    def step_paused(self, steps: int, paused: bool, limit: int, after_each=None,
                    before_each=None) -> str:
        """``~/step_simulation``: ``steps`` steps of a paused world, ``before_each()`` before
        (the agents' commands) and ``after_each()`` after every one (odometry, ``/clock``);
        the reply's reason."""
        if not paused:
            raise requests.RequestError(
                "refused: the simulation is running; pause it first (~/set_paused true)")
        if not 1 <= steps <= limit:
            raise requests.RequestError(
                f"steps must be from 1 to max_steps_per_call={limit}, got {steps}")
        for _ in range(steps):
            if before_each is not None:
                before_each()
            self.step(1)
            if after_each is not None:
                after_each()
        return f"stepped={steps} step={self.state.step} state_hash={self.simulation.state_hash()}"

    def last_step_s(self) -> float:
        """How long the last step took (0 before the first)."""
        times = self._step_times
        return times[-1] if times else 0.0

    def rates(self) -> tuple[float, float]:
        """Achieved steps per second (over the last steps) and mean ms per step."""
        with self.lock:
            stamps, times = list(self._step_stamps), list(self._step_times)
        if len(stamps) < 2 or time.perf_counter() - stamps[-1] > 2.0:
            rate = 0.0
        else:
            rate = (len(stamps) - 1) / max(stamps[-1] - stamps[0], 1e-9)
        return rate, 1e3 * float(np.mean(times)) if times else 0.0

    # -- edits -------------------------------------------------------------------------------
    def _outcome(self, result: EditResult, new_run: bool = False) -> EditOutcome:
        self.version += 1
        self.edits_in_run = 1 if new_run else self.edits_in_run + 1
        return EditOutcome(self.state.step, result, self.simulation.state_hash(),
                           self.edits_in_run)

    def spawn(self, values: dict) -> EditOutcome:
        if "element" not in values:
            names = ", ".join(e.name for e in self.table.elements if e.id)
            msg = f"spawn needs element (string): one of {names}"
            raise requests.RequestError(msg)
        region = requests.region(values)
        with self.lock:
            result = self.simulation.spawn(region, values["element"], values.get("mode", "fill"),
                                    self.max_edit_cells)
            return self._outcome(result)

    def remove(self, values: dict) -> EditOutcome:
        region = requests.region(values)
        with self.lock:
            result = self.simulation.remove(region, values.get("element"), self.max_edit_cells)
            return self._outcome(result)

    def apply(self, change) -> EditOutcome:
        """Any other change of the world (an agent's, ros/agents.py): ``change(simulation)``
        under the lock, its return value as the outcome's result; an exception from it (a
        refusal: nothing changed) is no edit."""
        with self.lock:
            return self._outcome(change(self.simulation))

    def clear(self) -> EditOutcome:
        with self.lock:
            return self._outcome(self.simulation.clear())

    def reset(self) -> EditOutcome:
        world = self._initial_world()
        with self.lock:
            return self._continue_from(world, {}, self.start_agents)

    def _continue_from(self, world, snapshot_info: dict, agents=()) -> EditOutcome:
        """Replace the world (a reset or a load; the lock is held) and add ``agents``; counts
        the cells that changed."""
        before = self.state.grid.copy()
        self.simulation.replace_world(world)
        for agent in agents:
            agent.add_to(self.simulation)
        changed = int((before != self.state.grid).sum())
        self.snapshot_info = snapshot_info
        return self._outcome(EditResult(changed, world.grid.size - changed, 0), new_run=True)

    def add_start_agents(self, agents: list) -> None:
        """Add the agents of the node's parameters to the world it starts with; ConfigError
        names one that cannot be added."""
        with self.lock:
            for agent in agents:
                try:
                    agent.add_to(self.simulation)
                except CellworldError as exc:
                    raise ConfigError(f"agent {agent.name!r}: {exc}") from None
            self.start_agents = list(agents)
            self.version += 1

    @property
    def run_info(self) -> dict:
        """What ``~/world_info`` adds about this run's start: the snapshot it loaded, or the
        agents the node added to the scene's."""
        if self.snapshot_info:
            return self.snapshot_info
        if self.start_agents:
            return {"parameter_agents": [a.as_dict() for a in self.start_agents]}
        return {}

    # -- snapshots ---------------------------------------------------------------------------
    def _snapshot_path(self, name: str) -> Path:
        return self.config.worlds_dir / requests.snapshot_file(name)

    def save(self, name: str) -> str:
        path = self._snapshot_path(name)
        path.parent.mkdir(parents=True, exist_ok=True)
        with self.lock:
            return save_snapshot(path, self.simulation.world, self.table, scene=self.scene.name)

    def load(self, name: str) -> EditOutcome:
        path = self._snapshot_path(name)
        world, table, header = load_snapshot(path)
        if not table.same_as(self.table):
            msg = (f"snapshot {name!r} was saved with another element table "
                   f"({', '.join(e.name for e in table.elements)}); this node runs "
                   f"{', '.join(e.name for e in self.table.elements)}")
            raise requests.RequestError(msg)
        with self.lock:
            if world.shape != self.state.shape:
                msg = (f"snapshot {name!r} is a world of {list(world.shape)} cells; this node's "
                       f"world is {list(self.state.shape)}")
                raise requests.RequestError(msg)
            return self._continue_from(world, {"snapshot": {
                "name": name, "state_hash": header["state_hash"],
                "scene": header.get("scene", "")}})

    def list_snapshots(self) -> list[str]:
        folder = self.config.worlds_dir
        if not folder.is_dir():
            return []
        return sorted(p.name[: -len(requests.SNAPSHOT_SUFFIX)]
                      for p in folder.glob(f"*{requests.SNAPSHOT_SUFFIX}")
                      if not p.name.startswith("."))

    # -- reports -----------------------------------------------------------------------------
    def report(self) -> dict:
        """Step, counts, ledger and hash: what ``/diagnostics`` says."""
        with self.lock:
            world = self.simulation.world
            counts = self.simulation.counts()  # one pass over the grid for counts and ledger
            carried = self.simulation.carried_counts()  # what agents carry is on the ledger
            ledger = world.ledger.as_dict(self.table.names, current=counts, carried=carried)
            balanced = world.ledger.matches(counts, carried)
            digest = self.simulation.state_hash()
            step = world.step
        return {"step": step, "counts": counts, "ledger": ledger, "balanced": balanced,
                "state_hash": digest}

"""The base of every task: one world, its agents and the task's mission in one class.

As in MiniGrid, a task is a small subclass that only lays out its world (:meth:`_generate`,
drawing every number from ``self.np_random``, so that the reset seed decides the terrain, the
placement and the automaton's own seed) and scores it (:meth:`_score`, :meth:`_success`). The
base class builds the :class:`~cellworld_ros.core.Simulation`, spawns the agents, turns actions
into steps and the world into observations. The same object serves one agent (Gymnasium) and
several (:mod:`.parallel`, PettingZoo): ``agents=N`` puts N bodies into the one world.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

from ..core import ACTIONS, ElementTable, Simulation, World, load_element_table
from ..core import agents as bodies
from ..core.jit import jit, threads_for
from ..render.camera import Camera, Intrinsics, Pose, framing
from ..render.mount import mounted_poses
from ..render.renderers import make_renderer
from ..render.traversal import BatchRenderer
from ..render.scene import VoxelScene
from ..ros.paths import config_dir
from . import terrain

#: What ``observations=`` may name; each is one key of the observation ``Dict``.
OBSERVATIONS = ("rgb", "depth", "labels", "voxels", "state")
#: Those the mounted camera renders.
CAMERA_OBSERVATIONS = frozenset({"rgb", "depth", "labels"})
#: The cheap pair: a step costs well under a millisecond of observation (no rendering).
DEFAULT_OBSERVATIONS = ("voxels", "state")
#: The agent's mounted camera: pixels (width, height) and horizontal field of view.
CAMERA_SIZE = (64, 64)
CAMERA_FOV_DEG = 90.0
#: The edge of the ``voxels`` cube (cells). 15 sees 7 cells each way: every task places what
#: the agent needs within that distance of where it starts.
VOXELS_K = 15
#: The ``render_mode="rgb_array"`` frame: pixels and field of view of the framing camera.
RENDER_SIZE = (320, 240)
RENDER_FOV_DEG = 60.0
#: The render camera's distance, as a fraction of ``camera.framing``'s.
RENDER_DISTANCE = 0.7
VOXEL_SIZE = 0.1
MAX_AGENTS = 8
#: Headings an agent starts with (radians): one of the four axes, drawn per agent.
START_YAWS = (0.0, math.pi / 2, -math.pi, -math.pi / 2)


@cache
def element_table() -> ElementTable:
    """The default element table (config/elements.yaml), read once per process."""
    return load_element_table(config_dir() / "elements.yaml")


#: :func:`_free_columns`' distances when no point is near.
_NOWHERE = np.zeros((0, 0))


@jit
def _free_columns(grid, x0: int, x1: int, y0: int, y1: int, z: int, solid, nearest,
                  closest: float, farthest: float, out) -> int:
    """The columns of x0..x1-1, y0..y1-1 with vacuum at z and z + 1 on a solid cell, and
    (unless ``nearest`` is empty) ``nearest[x - x0, y - y0]`` from ``closest`` to
    ``farthest``: their indices in the order of ``np.flatnonzero`` over that box (x down, y
    across) into ``out``; returns how many. (The masks NumPy needs for this cost a reset
    tens of microseconds.)"""
    near = nearest.size > 0
    n = 0
    for x in range(x0, x1):
        for y in range(y0, y1):
            if grid[x, y, z] != 0 or grid[x, y, z + 1] != 0 or not solid[grid[x, y, z - 1]]:
                continue
            if near and not closest <= nearest[x - x0, y - y0] <= farthest:
                continue
            out[n] = (x - x0) * (y1 - y0) + (y - y0)
            n += 1
    return n


def _distances(x0: int, x1: int, y0: int, y1: int, px, py) -> np.ndarray:
    """The distance (cells) of every column of x0..x1-1, y0..y1-1 (x down, y across) to the
    point (px, py): ``np.hypot`` of the offsets, for whole-number points a slice of a table of
    them (the same float64 inputs, so the same numbers; a reset's two hypots of 900 columns
    were most of drawing its starts)."""
    if type(px) is int and type(py) is int:
        n = max(x1 - px, px - x0, y1 - py, py - y0, 1)
        table = _offset_distances(1 << (n - 1).bit_length())  # one table per power of two
        m = table.shape[0] // 2
        return table[x0 - px + m:x1 - px + m, y0 - py + m:y1 - py + m]
    return np.hypot(np.arange(x0, x1)[:, None] - px, np.arange(y0, y1)[None, :] - py)


@cache
def _offset_distances(n: int) -> np.ndarray:
    """``np.hypot(i, j)`` for the whole offsets i, j from -n to n - 1, at [i + n, j + n]."""
    offsets = np.arange(-n, n)
    table = np.hypot(offsets[:, None], offsets[None, :])
    table.flags.writeable = False  # shared by every reset
    return table


@dataclass
class Layout:
    """What a task's :meth:`CellworldEnv._generate` returns: the initial grid, one start cell
    per agent (the body's lowest cell) and, for tasks with one, the goal box (lowest and highest
    cell, inclusive)."""

    grid: np.ndarray
    starts: list[tuple[int, int, int]]
    goal: tuple[tuple[int, int, int], tuple[int, int, int]] | None = None


class CellworldEnv(gymnasium.Env):
    """One task in one small world (see docs/envs.md for the tasks).

    ``observations``: a sequence of names from :data:`OBSERVATIONS`; ``render_mode``: None or
    ``"rgb_array"``; ``agents``: bodies in the world (1 for Gymnasium, 2 to 8 through
    :func:`cellworld_ros.envs.parallel_env`); ``time_limit``: steps before ``truncated``
    (default: the task's). The Gymnasium API (``reset``, ``step``) drives
    the first agent; :mod:`.parallel` drives all of them with :meth:`advance`.
    """

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 10}
    #: Set by each task.
    task: ClassVar[str] = ""
    world_shape: ClassVar[tuple[int, int, int]] = (32, 32, 16)
    time_limit: ClassVar[int] = 200
    has_goal: ClassVar[bool] = False

    def __init__(self, observations: Sequence[str] = DEFAULT_OBSERVATIONS,
                 render_mode: str | None = None, agents: int = 1,
                 camera_size: tuple[int, int] = CAMERA_SIZE, voxels_k: int = VOXELS_K,
                 render_size: tuple[int, int] = RENDER_SIZE, time_limit: int | None = None
                 ) -> None:
        if isinstance(observations, str):
            observations = (observations,)
        observations = tuple(observations)
        bad = [o for o in observations if o not in OBSERVATIONS]
        if bad or not observations or len(set(observations)) != len(observations):
            msg = (f"observations must be distinct names from {', '.join(OBSERVATIONS)}, "
                   f"got {list(observations)!r}")
            raise ValueError(msg)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            msg = f"render_mode must be None or 'rgb_array', got {render_mode!r}"
            raise ValueError(msg)
        if isinstance(agents, bool) or not isinstance(agents, int) or not 1 <= agents <= MAX_AGENTS:
            msg = f"agents must be a whole number from 1 to {MAX_AGENTS}, got {agents!r}"
            raise ValueError(msg)
        if not (isinstance(voxels_k, int) and voxels_k >= 1 and voxels_k % 2 == 1):
            msg = f"voxels_k must be an odd whole number >= 1, got {voxels_k!r}"
            raise ValueError(msg)
        if time_limit is not None:
            if isinstance(time_limit, bool) or not isinstance(time_limit, int) or time_limit < 1:
                msg = f"time_limit must be a whole number of steps >= 1, got {time_limit!r}"
                raise ValueError(msg)
            self.time_limit = time_limit  # this env's own, over the task's default
        self.observations = observations
        self.render_mode = render_mode
        self.n_agents = agents
        self.voxels_k = voxels_k
        self.table = element_table()
        self._names = self.table.names  # element names by id
        self.names = ["agent"] if agents == 1 else [f"agent_{i}" for i in range(agents)]
        self.camera = Intrinsics(int(camera_size[0]), int(camera_size[1]), CAMERA_FOV_DEG)
        self._render_intrinsics = Intrinsics(int(render_size[0]), int(render_size[1]),
                                             RENDER_FOV_DEG)
        # the ids a task counts as matter that stands: solids, but not the bodies
        self._solid = np.zeros(self.table.size, dtype=bool)
        for element in self.table.elements:
            self._solid[element.id] = element.state == "solid" and element.name != "agent"
        self.observation_space = self._observation_space()
        self.action_space = spaces.Discrete(len(ACTIONS))
        self.sim: Simulation | None = None
        self.goal: tuple[tuple[int, int, int], tuple[int, int, int]] | None = None
        self._renderer = None
        self._camera_renderer: BatchRenderer | None = None  # the mounted cameras'
        # which of the camera's (rgb, depth, labels) are observed
        self._camera_wanted = tuple(key in observations for key in ("rgb", "depth", "labels"))
        # per agent: its body's cells and heading (row columns X to YAW) and the camera they
        # give, in cells (mounted_poses), kept while the body stays put
        self._poses: dict[int, tuple[tuple, np.ndarray, np.ndarray]] = {}
        # per agent: info()'s carried counts and tool summary, with the rows they came from
        self._infos_kept: dict[int, tuple[tuple, dict[str, int], str | None]] = {}
        self._episode = 0
        self._steps = 0
        self._score = np.zeros(agents)
        self._success = False

    # -- the task's part -----------------------------------------------------------------------
    def _generate(self) -> Layout:
        """The initial world and start cells, every number drawn from ``self.np_random``."""
        raise NotImplementedError

    def _scores(self) -> np.ndarray:
        """Per agent, the task's running score; each step's reward is its increase."""
        raise NotImplementedError

    def _is_success(self, scores: np.ndarray) -> bool:
        raise NotImplementedError

    def _batch_scores(self, envs: Sequence[CellworldEnv], batch, goals: np.ndarray,
                      previous: np.ndarray) -> np.ndarray:
        """Agent 0's :meth:`_scores` in every world of a vector (one agent per world, world b
        in ``batch``'s slot b: :class:`~cellworld_ros.core.batch.Batch`), where ``goals[b]``
        is world b's goal box and ``previous[b]`` its last score. Tasks replace this world by
        world fallback with arrays over the batch; the numbers must be the same (the vector
        keeps them as float64, as the single env's scores are)."""
        scores = np.empty(len(envs), np.float64)
        for b, env in enumerate(envs):
            env._score = previous[b:b + 1].copy()  # the vector keeps the scores meanwhile
            scores[b] = env._scores()[0]
        return scores

    def _batch_success(self, scores: np.ndarray) -> np.ndarray:
        """:meth:`_is_success` of every world of a vector from its one agent's score."""
        return np.array([self._is_success(scores[b:b + 1]) for b in range(scores.size)])

    # -- Gymnasium -----------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None
              ) -> tuple[dict[str, Any], dict[str, Any]]:
        self._start(seed, options)
        return self.observe(self.names[0]), self.info(0)

    def _start(self, seed: int | None, options: dict | None) -> None:
        """:meth:`reset` without the observation and the info (the vector observes all its
        worlds at once)."""
        super().reset(seed=seed)
        layout = self._generate()
        if len(layout.starts) != self.n_agents:
            msg = f"{self.task}: the layout has {len(layout.starts)} starts for {self.n_agents} agents"
            raise RuntimeError(msg)
        world = World.fresh(layout.grid, self.table.size, voxel_size=VOXEL_SIZE,
                            seed=int(self.np_random.integers(0, 2**63 - 1)))
        self.sim = Simulation(world, self.table)
        for name, cell in zip(self.names, layout.starts):
            yaw = START_YAWS[int(self.np_random.integers(len(START_YAWS)))]
            self.sim.add_body(name, tuple(int(c) for c in cell), yaw=yaw)
        self.goal = layout.goal
        self._episode += 1
        self._steps = 0
        self._score = np.zeros(self.n_agents)  # a task's scores may build on the last ones
        self._score = self._scores()
        self._success = False

    def step(self, action) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        rewards, terminated, truncated = self.advance([action])
        return self.observe(self.names[0]), float(rewards[0]), terminated, truncated, self.info(0)

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        self._need_reset()
        w = self.sim.world
        low = np.asarray(w.origin, np.float64)
        position, target = framing(low, low + np.array(w.shape) * w.voxel_size,
                                   self._render_intrinsics)
        # closer than the node's framing: a task world is flat, its floor fills the frame
        position = target + RENDER_DISTANCE * (position - target)
        camera = Camera(self._render_intrinsics, Pose.looking_at(position, target))
        return self._render(camera).rgb

    # -- shared by the single- and multi-agent views ------------------------------------------
    def advance(self, actions: Sequence) -> tuple[np.ndarray, bool, bool]:
        """One step with one action per agent (in ``self.names`` order): the rewards, whether
        the task succeeded (terminated) and whether the time limit ended it (truncated)."""
        self._act(actions)
        # a small world steps far faster on one thread than it wakes a second (30 against
        # 0.7 ms a step at 32 x 32 x 16 on a busy 2-core host)
        with threads_for(self.sim.world.grid.size):
            self.sim.step()
        return self._stepped()

    def _act(self, actions: Sequence) -> None:
        """The first half of :meth:`advance`: the agents' actions for the next step."""
        self._need_reset()
        codes = [self._action_code(a) for a in actions]  # each checked, ValueError naming it
        rows = self.sim.world.agents.ints
        if len(codes) != self.n_agents or rows.shape[0] != self.n_agents:
            msg = (f"{self.task}: need {self.n_agents} actions, one per agent, got "
                   f"{len(codes)} (the world holds {rows.shape[0]} bodies)")
            raise ValueError(msg)
        # straight into the agents' rows (Simulation.act_all's checks, done above per action,
        # cost more than the step's agents' turn)
        rows[:, bodies.kernel.ACTION] = codes

    def _stepped(self) -> tuple[np.ndarray, bool, bool]:
        """The second half of :meth:`advance`, once the world stepped (here or in a batch,
        :mod:`.vector`): the rewards, terminated and truncated."""
        self._steps += 1
        scores = self._scores()
        rewards = scores - self._score
        self._score = scores
        self._success = self._success or self._is_success(scores)
        return rewards, self._success, (not self._success and self._steps >= self.time_limit)

    def observe(self, name: str) -> dict[str, Any]:
        """The observation of agent ``name``: a dict with the keys of ``observations``."""
        self._need_reset()
        obs = self.observe_camera(name)
        if "voxels" in self.observations:
            obs["voxels"] = self.sim.observe_voxels(name, k=self.voxels_k)
        if "state" in self.observations:
            state = self.sim.agent(name)
            carried = np.zeros(self.table.size, dtype=np.int64)
            for element, count in state.carried.items():
                carried[self.table.id_of(element)] = count
            obs["state"] = {"position": np.array(state.cells[0], dtype=np.int64),
                            "yaw": np.array([state.yaw], dtype=np.float32),
                            "carried": carried}
            if self.has_goal:
                obs["state"]["goal"] = np.array([*self.goal[0], *self.goal[1]], dtype=np.int64)
        return obs

    def observe_camera(self, name: str) -> dict[str, Any]:
        """The camera's part of :meth:`observe` (``rgb``, ``depth``, ``labels``, those
        observed): empty without them."""
        obs: dict[str, Any] = {}
        want = self._camera_wanted
        if any(want):
            # the batch renderer with a batch of one: the camera's pose straight from the
            # agent's row, and the frame kept where neither the grid nor the pose changed
            # (each frame the traversal renderer's of the mounted camera, bit for bit)
            if self._camera_renderer is None:
                self._camera_renderer = BatchRenderer()
            w = self.sim.world
            a = w.agents.index(name)
            rows = w.agents.ints[a:a + 1]
            body = (rows[0, :bodies.kernel.YAW + 1].tobytes(), w.voxel_size, w.origin)
            kept = self._poses.get(a)
            if kept is None or kept[0] != body:  # the camera in cells, kept while it stays
                kept = self._poses[a] = (body, *mounted_poses(rows, w.voxel_size, w.origin,
                                                              in_cells=True))
            _, cams, rots = kept
            with threads_for(w.grid.size):
                rgb, depth, labels = self._camera_renderer.render_cells(
                    w.grid[None], cams, rots, self.camera, self.table.colors, want=want)
            if rgb is not None:
                obs["rgb"] = rgb[0]
            if depth is not None:
                # no hit (+inf) reads as the farthest depth the space allows
                obs["depth"] = np.minimum(depth[0], self._max_depth)
            if labels is not None:
                obs["labels"] = labels[0]
        return obs

    def info(self, index: int) -> dict[str, Any]:
        # from the agent's rows, not a whole AgentState (a step's Python adds up); what it
        # carries and its last tool's summary kept while those rows read the same
        agents = self.sim.world.agents
        a = agents.index(self.names[index])
        key = (agents.carried[a].tobytes(), agents.tool[a].tobytes(),
               agents.ints[a, bodies.kernel.TOOL:bodies.kernel.TOOL_CELLS + 1].tobytes())
        kept = self._infos_kept.get(a)
        if kept is None or kept[0] != key:
            tool = bodies.last_tool_of(agents, a, self._names)
            kept = self._infos_kept[a] = (key, bodies.carried_of(agents, a, self._names),
                                          None if tool is None else tool.summary())
        _, carried, summary = kept
        info = {"success": self._success, "score": float(self._score[index]),
                "step": self._steps, "carried": dict(carried)}  # the caller's own dict
        if summary is not None:
            info["tool"] = summary
        return info

    # -- helpers -------------------------------------------------------------------------------
    def _need_reset(self) -> None:
        if self.sim is None:
            msg = f"{self.task}: call reset() before step(), observe() or render()"
            raise gymnasium.error.ResetNeeded(msg)

    def _action_code(self, action) -> int:
        if type(action) is int and 0 <= action < self.action_space.n:
            return action  # the common case, without Discrete.contains' conversions
        if not self.action_space.contains(action):
            msg = (f"action must be an integer from 0 to {len(ACTIONS) - 1} "
                   f"({', '.join(ACTIONS)}), got {action!r}")
            raise ValueError(msg)
        return int(action)

    @functools.cached_property
    def _max_depth(self) -> float:
        """The world's diagonal in metres: no ray inside the box is longer."""
        return float(np.linalg.norm(self.world_shape)) * VOXEL_SIZE

    def _observation_space(self) -> spaces.Dict:
        w, h = self.camera.width, self.camera.height
        k = self.voxels_k
        longest = max(self.world_shape) - 1
        made = {
            "rgb": lambda: spaces.Box(0, 255, (h, w, 3), np.uint8),
            "depth": lambda: spaces.Box(0.0, self._max_depth, (h, w), np.float32),
            "labels": lambda: spaces.Box(0, 255, (h, w), np.uint8),
            "voxels": lambda: spaces.Box(0, 255, (k, k, k), np.uint8),
        }
        out = {}
        for name in self.observations:
            if name != "state":
                out[name] = made[name]()
                continue
            state = {"position": spaces.Box(0, longest, (3,), np.int64),
                     "yaw": spaces.Box(-math.pi, math.pi, (1,), np.float32),
                     "carried": spaces.Box(0, 1_000_000, (self.table.size,), np.int64)}
            if self.has_goal:
                state["goal"] = spaces.Box(0, longest, (6,), np.int64)
            out["state"] = spaces.Dict(state)
        return spaces.Dict(out)

    def _render(self, camera: Camera):
        if self._renderer is None:
            self._renderer = make_renderer("traversal")  # one per env, reused every frame
        w = self.sim.world
        # the grid changes only in step(): (episode, step) names its content
        scene = VoxelScene(w.grid, w.origin, w.voxel_size, self.table.colors,
                           (id(self), self._episode, w.step))
        with threads_for(w.grid.size):
            return self._renderer.render(scene, camera)

    # terrain helpers the tasks share
    def _rand_cell(self, lo: tuple[int, int], hi: tuple[int, int]) -> tuple[int, int]:
        """A column (x, y) drawn uniformly from ``lo`` to ``hi`` inclusive."""
        return (int(self.np_random.integers(lo[0], hi[0] + 1)),
                int(self.np_random.integers(lo[1], hi[1] + 1)))

    def _starts(self, grid: np.ndarray, lo: tuple[int, int], hi: tuple[int, int],
                near: Sequence[tuple[float, float]] = (), closest: float = 0.0,
                farthest: float = math.inf) -> list[tuple[int, int, int]]:
        """One start per agent on free ground in columns ``lo`` to ``hi``, distinct; with
        ``near``, each start's distance (on the ground plane, cells) to the nearest of those
        points lies from ``closest`` to ``farthest``."""
        z = terrain.FLOOR
        (x0, y0), x1, y1 = lo, hi[0] + 1, hi[1] + 1
        if x0 < 0 or y0 < 0 or x1 > grid.shape[0] or y1 > grid.shape[1]:
            msg = f"{self.task}: start columns {lo} to {hi} reach outside the world"
            raise ValueError(msg)
        if grid.shape[2] < z + 2:
            msg = (f"{self.task}: a world {grid.shape[2]} cells deep has no room for a body on "
                   f"its ground (z = {z}, two cells)")
            raise ValueError(msg)
        if near:
            nearest = np.ascontiguousarray(functools.reduce(
                np.minimum, [_distances(x0, x1, y0, y1, px, py) for px, py in near]))
        else:
            nearest = _NOWHERE
        candidates = np.empty(max(x1 - x0, 0) * max(y1 - y0, 0), np.int64)
        candidates = candidates[:_free_columns(grid, x0, x1, y0, y1, z, self._solid, nearest,
                                               float(closest), float(farthest), candidates)]
        if candidates.size < self.n_agents:
            msg = f"{self.task}: room for {candidates.size} starts, need {self.n_agents}"
            raise RuntimeError(msg)
        chosen = self.np_random.choice(candidates, size=self.n_agents, replace=False)
        ny = max(y1 - y0, 1)
        return [(x0 + int(c) // ny, y0 + int(c) % ny, z) for c in chosen]

"""The native vector environment: N worlds of one task stepped in one jitted call.

>>> import gymnasium, cellworld_ros.envs
>>> envs = gymnasium.make_vec("cellworld/Dig-v0", num_envs=16,
...                           vectorization_mode="vector_entry_point")
>>> obs, info = envs.reset(seed=0)  # world i seeded with 0 + i

Each world is a task environment of its own (its terrain, agents, scores and observations), but
the automaton and the agents step in one call over all of them (:class:`~..core.batch.Batch`).
Autoreset is Gymnasium's ``NextStep``: the step after a world terminated or truncated resets it
(reward 0, neither flag) instead of stepping it; world i of ``reset(seed=s)`` is seeded with
``s + i``, so a single environment reset with ``s + i`` and given the same actions (and
``reset()`` without a seed where the vector resets a world by itself) shows the same
observations.

Everything of a step is done over the batch's arrays, with no Python per world: the actions go
straight into the agents' rows, the batch steps (in parallel over worlds, on the calling
thread's numba thread count), the ``voxels`` of every world come from one call, ``state`` and
the task's rewards from arrays (each task's ``_batch_scores``), the infos are built once per
batch, the cameras of all worlds are rendered in one call. Only the autoresets go world by
world.
:attr:`CellworldVectorEnv.envs` brings the single environments behind it up to date.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space, create_empty_array

from ..core import agents as bodies
from ..core.batch import Batch
from ..core.jit import jit, threads_for
from ..core.kernels import agents as agent_kernel
from ..render.mount import mounted_poses
from ..render.traversal import BatchRenderer
from .base import CAMERA_OBSERVATIONS, CellworldEnv
from .tasks import TASKS, BuildEnv, DigEnv, QuenchEnv, TunnelEnv


@jit
def _book_step(active, actions, scores, task_success, previous, success, steps, time_limit, ints,
               tool_moved, tool_known, rewards, terminated, truncated, told) -> bool:
    """A vector step's books, world by world, after the batch stepped the ``active`` worlds
    (the others reset instead: reward 0, neither flag, their first score in ``previous``):
    ``scores`` the task's new scores and ``task_success`` its verdict on them; ``previous``,
    ``success`` and ``steps`` (per world) updated in place, ``rewards``, ``terminated`` and
    ``truncated`` written. ``told[b]``: world b's last dig or place reads differently now
    (``tool_moved`` and ``tool_known`` updated): one that moved nothing after one that moved
    nothing reads the same, carried cells change only by a tool. Returns whether any world is
    told. One call in place of some twenty NumPy calls over 16 worlds."""
    anything = False
    for b in range(active.shape[0]):
        stepped = active[b]
        score = scores[b] if stepped else previous[b]
        done = (success[b] or task_success[b]) if stepped else False
        steps[b] += stepped
        rewards[b] = score - previous[b]
        previous[b] = score
        success[b] = done
        terminated[b] = done
        truncated[b] = not done and steps[b] >= time_limit
        moved = ints[b, 0, agent_kernel.TOOL_CELLS] > 0
        tool = actions[b] == agent_kernel.DIG or actions[b] == agent_kernel.PLACE
        told[b] = stepped and tool and (moved or tool_moved[b] or not tool_known[b])
        if told[b]:
            tool_moved[b] = moved
            tool_known[b] = True
            anything = True
    return anything


@jit
def _info_masks(carried, ints, carrying, tooled) -> None:
    """What the infos of a step say per element and per world, in one pass: ``carrying[e]``,
    whether any world's agent carries element e (``carried`` B x size), and ``tooled[b]``,
    whether world b's agent dug or placed yet (``ints`` its rows). (Two NumPy reductions over
    these small arrays took a vector's step 14 us.)"""
    carrying[:] = False
    for b in range(carried.shape[0]):
        tooled[b] = ints[b, 0, agent_kernel.TOOL] != agent_kernel.TOOL_NONE
        for e in range(carried.shape[1]):
            if carried[b, e] != 0:
                carrying[e] = True


class CellworldVectorEnv(VectorEnv):
    """``num_envs`` worlds of :attr:`env_class`; keyword arguments as the single env's (one
    agent per world)."""

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 10,
                                "autoreset_mode": AutoresetMode.NEXT_STEP}
    env_class: ClassVar[type[CellworldEnv]]

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            msg = f"num_envs must be a whole number >= 1, got {num_envs!r}"
            raise ValueError(msg)
        if kwargs.get("agents", 1) != 1:
            msg = f"the vector environment drives one agent per world, got agents={kwargs['agents']!r}"
            raise ValueError(msg)
        self._envs = [self.env_class(**kwargs) for _ in range(num_envs)]
        first = self._first = self._envs[0]
        self.num_envs = num_envs
        self.render_mode = first.render_mode
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.batch = Batch(num_envs, first.world_shape, first.table, agents=1)
        self._obs = create_empty_array(self.single_observation_space, num_envs)
        self._camera = CAMERA_OBSERVATIONS & set(first.observations)
        # per world: the episode's steps, the last score and success (the single envs' own
        # _steps, _score and _success, written back to them by the envs property)
        self._steps = np.zeros(num_envs, np.int64)
        self._scores = np.zeros(num_envs, np.float64)
        self._success = np.zeros(num_envs, np.bool_)
        self._goals = np.zeros((num_envs, 2, 3), np.int64)
        self._told = np.zeros(num_envs, np.bool_)  # _book_step's: whose tool reads anew
        self._autoreset = np.zeros(num_envs, np.bool_)
        # info["tool"] per world, said again only where it changed; whether it is said and
        # whether that tool moved cells
        self._tool_text = np.full(num_envs, None, dtype=object)
        self._tool_known = np.zeros(num_envs, np.bool_)
        self._tool_moved = np.zeros(num_envs, np.bool_)
        self._everywhere = np.ones(num_envs, np.bool_)
        # _info_masks': which elements any agent carries, which worlds' agents used a tool
        self._carrying = np.zeros(first.table.size, np.bool_)
        self._tooled = np.zeros(num_envs, np.bool_)
        self._names = {**first.table.names}
        self._renderer: BatchRenderer | None = None  # made with the first camera observation
        self._started = False

    @property
    def envs(self) -> list[CellworldEnv]:
        """The single environment of each world, brought up to date with the batch (step
        counters, scores): what a step of the vector leaves in arrays."""
        self._sync()
        # a caller may dig or place through them: say every tool afresh
        for b in range(self.num_envs):
            self._tool_text[b] = self._tool_summary(b)
        rows = self.batch.ints[:, 0]
        self._tool_known[...] = rows[:, agent_kernel.TOOL] != agent_kernel.TOOL_NONE
        self._tool_moved[...] = rows[:, agent_kernel.TOOL_CELLS] > 0
        return self._envs

    def _sync(self) -> None:
        self.batch.sync()
        for b, env in enumerate(self._envs):
            env._steps = int(self._steps[b])
            env._score = self._scores[b:b + 1].copy()
            env._success = bool(self._success[b])

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
        if seed is None or isinstance(seed, (int, np.integer)):
            super().reset(seed=seed)
            seeds = [None if seed is None else int(seed) + i for i in range(self.num_envs)]
        else:  # one per world (VectorEnv.reset takes only an int)
            super().reset()
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                msg = f"reset needs one seed per world ({self.num_envs}), got {len(seeds)}"
                raise ValueError(msg)
        for b, s in enumerate(seeds):
            self._restart(b, s, options)
        self._started = True
        self._autoreset[:] = False
        self._observe()
        return self._obs, self._infos()

    def _restart(self, b: int, seed: int | None, options: dict | None = None) -> None:
        """Reset world ``b`` (its single environment) and bind it to slot ``b``."""
        env = self._envs[b]
        env._start(seed, options)
        self.batch.adopt(b, env.sim)
        self._steps[b] = 0
        self._scores[b] = env._score[0]
        self._success[b] = False
        if env.goal is not None:
            self._goals[b] = env.goal
        self._tool_text[b] = None
        self._tool_known[b] = False

    def step(self, actions) -> tuple[dict[str, Any], np.ndarray, np.ndarray, np.ndarray,
                                     dict[str, Any]]:
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs,):
            msg = f"step needs one action per world ({self.num_envs}), got shape {actions.shape}"
            raise ValueError(msg)
        if not self._started:
            msg = f"{self._first.task}: call reset() before step()"
            raise gymnasium.error.ResetNeeded(msg)
        active = ~self._autoreset
        self._check(actions, active)
        rows = self.batch.ints[:, 0]
        # a world about to reset takes the action too: its reset replaces the row
        rows[:, agent_kernel.ACTION] = actions
        # NextStep: a world that ended last step starts again instead (reward 0, no flags).
        # Its reset comes before the others' step (the worlds are independent), so that one
        # call steps every world and then takes every world's voxel view
        resets = np.flatnonzero(self._autoreset)
        if resets.size:
            # a reset's counting kernels on one thread: a small grid (core.jit.threads_for)
            with threads_for(self.batch.grids[0].size):
                for b in resets:
                    self._restart(b, None)
        views = self._obs.get("voxels")
        self.batch.step(active, sync=False,
                        views=None if views is None else (self._first.voxels_k, views))
        scores = self._first._batch_scores(self._envs, self.batch, self._goals, self._scores)
        rewards, terminated = np.empty(self.num_envs), np.empty(self.num_envs, np.bool_)
        truncated, told = np.empty(self.num_envs, np.bool_), self._told
        if _book_step(active, actions.astype(np.int64, copy=False), scores,
                      self._first._batch_success(scores), self._scores, self._success,
                      self._steps, self._first.time_limit, self.batch.ints, self._tool_moved,
                      self._tool_known, rewards, terminated, truncated, told):
            for b in np.flatnonzero(told):
                self._tool_text[b] = self._tool_summary(b)
        self._autoreset = terminated | truncated
        self._observe(voxels=False)
        return self._obs, rewards, terminated, truncated, self._infos()

    def render(self) -> tuple[np.ndarray, ...] | None:
        if self.render_mode != "rgb_array":
            return None
        self.batch.sync()  # the frame cache is keyed on the world's step
        return tuple(env.render() for env in self._envs)

    # -- helpers -------------------------------------------------------------------------------
    def _check(self, actions: np.ndarray, active: np.ndarray) -> None:
        """The single env's refusal of the first bad action of an active world."""
        n = self.single_action_space.n
        if actions.dtype.kind in "iu":
            if actions.size and 0 <= actions.min() and actions.max() < n:
                return  # every action a valid code: the usual case, in two reductions
            bad = active & ((actions < 0) | (actions >= n))
        else:
            bad = active
        if bad.any():
            self._first._action_code(actions[np.flatnonzero(bad)[0]])  # raises, naming it

    def _observe(self, voxels: bool = True) -> None:
        """Every world's observation into the preallocated batch of observations (the
        ``voxels`` too unless ``voxels`` is false: a step takes them with the batch's step)."""
        obs, batch, first = self._obs, self.batch, self._first
        if self._camera:
            self._render_cameras()
        if voxels and "voxels" in obs:
            batch.observe_voxels(first.voxels_k, obs["voxels"])
        if "state" in obs:
            state, rows = obs["state"], batch.ints[:, 0]
            k = agent_kernel
            state["position"][...] = rows[:, k.X:k.Z + 1]
            # core.agents.yaw_from_fixed, over the batch (the same float64 operations)
            half = k.ONE // 2
            turns = ((rows[:, k.YAW] + half) % k.ONE - half) / k.ONE
            state["yaw"][:, 0] = turns * 2 * np.pi
            state["carried"][...] = batch.carried[:, 0]
            if "goal" in state:
                state["goal"][...] = self._goals.reshape(self.num_envs, 6)

    def _render_cameras(self) -> None:
        """Every world's mounted camera in one call (``BatchRenderer``: each frame is the
        single env's, bit for bit) into the observation buffers."""
        obs, first = self._obs, self._first
        world = first.sim.world  # every world of the batch: one shape, origin, voxel size
        if self._renderer is None:
            self._renderer = BatchRenderer(parallel_loop=True)  # after the batch's step
            h, w = first.camera.height, first.camera.width
            self._frames = {"rgb": np.empty((self.num_envs, h, w, 3), np.uint8),
                            "depth": np.empty((self.num_envs, h, w), np.float32),
                            "labels": np.empty((self.num_envs, h, w), np.uint8)}
        frames = {**self._frames, **{key: obs[key] for key in ("rgb", "labels") if key in obs}}
        cams, rots = mounted_poses(self.batch.ints[:, 0], world.voxel_size, world.origin,
                                   in_cells=True)
        # only the images observed are copied out (16 frames' depth alone are 256 KiB)
        self._renderer.render_cells(self.batch.grids, cams, rots, first.camera,
                                    first.table.colors, **frames, want=first._camera_wanted)
        if "depth" in obs:  # as observe_camera: no hit (+inf) reads as the farthest depth
            np.minimum(frames["depth"], first._max_depth, out=obs["depth"])

    def _tool_summary(self, b: int) -> str | None:
        tool = bodies.last_tool_of(self._envs[b].sim.world.agents, 0, self._names)
        return None if tool is None else tool.summary()

    def _infos(self) -> dict[str, Any]:
        """The single envs' infos in Gymnasium's vector form (``_key``: which worlds have
        ``key``), built from the arrays once for the batch."""
        every = self._everywhere
        carried = self.batch.carried[:, 0]
        _info_masks(carried, self.batch.ints, self._carrying, self._tooled)
        per_element: dict[str, np.ndarray] = {}
        present = np.flatnonzero(self._carrying)
        if present.size:
            # the elements carried anywhere, as rows of one copy (a few NumPy calls, not a
            # few per element)
            counts = carried[:, present].T.copy()
            held = counts != 0
            for row, e in enumerate(present.tolist()):
                name = self._names[e]
                per_element[name] = counts[row]
                per_element[f"_{name}"] = held[row]
        infos = {"success": self._success.copy(), "_success": every.copy(),
                 "score": self._scores.copy(), "_score": every.copy(),
                 "step": self._steps.copy(), "_step": every.copy(),
                 "carried": per_element, "_carried": every.copy()}
        if self._tooled.any():
            infos["tool"], infos["_tool"] = self._tool_text.copy(), self._tooled.copy()
        return infos


class DigVectorEnv(CellworldVectorEnv):
    env_class = DigEnv


class QuenchVectorEnv(CellworldVectorEnv):
    env_class = QuenchEnv


class TunnelVectorEnv(CellworldVectorEnv):
    env_class = TunnelEnv


class BuildVectorEnv(CellworldVectorEnv):
    env_class = BuildEnv


#: The vector environment of each task of :data:`~.tasks.TASKS`.
VECTOR_ENVS: dict[str, type[CellworldVectorEnv]] = {
    "Dig": DigVectorEnv, "Quench": QuenchVectorEnv, "Tunnel": TunnelVectorEnv,
    "Build": BuildVectorEnv}
assert set(VECTOR_ENVS) == set(TASKS)

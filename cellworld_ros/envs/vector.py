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
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space, concatenate, create_empty_array

from ..core.batch import Batch
from ..core.jit import threads_for
from .base import CellworldEnv
from .tasks import TASKS, BuildEnv, DigEnv, QuenchEnv, TunnelEnv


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
        self.envs = [self.env_class(**kwargs) for _ in range(num_envs)]
        first = self.envs[0]
        self.num_envs = num_envs
        self.render_mode = first.render_mode
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.batch = Batch(num_envs, first.world_shape, first.table, agents=1)
        self._cells = int(np.prod(first.world_shape))
        self._obs = create_empty_array(self.single_observation_space, num_envs)
        self._rewards = np.zeros(num_envs, np.float64)
        self._terminated = np.zeros(num_envs, np.bool_)
        self._truncated = np.zeros(num_envs, np.bool_)
        self._autoreset = np.zeros(num_envs, np.bool_)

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
        observations, infos = [], {}
        for i, (env, s) in enumerate(zip(self.envs, seeds)):
            obs, info = env.reset(seed=s, options=options)
            self.batch.adopt(i, env.sim)
            observations.append(obs)
            infos = self._add_info(infos, info, i)
        self._autoreset[:] = False
        return concatenate(self.single_observation_space, observations, self._obs), infos

    def step(self, actions) -> tuple[dict[str, Any], np.ndarray, np.ndarray, np.ndarray,
                                     dict[str, Any]]:
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs,):
            msg = f"step needs one action per world ({self.num_envs}), got shape {actions.shape}"
            raise ValueError(msg)
        active = ~self._autoreset
        for i in np.flatnonzero(active):
            self.envs[i]._act([actions[i]])
        with threads_for(self._cells):  # a small world: one thread (see base.advance)
            self.batch.step(active)
        observations, infos = [], {}
        for i, env in enumerate(self.envs):
            if active[i]:
                rewards, terminated, truncated = env._stepped()
                self._rewards[i] = rewards[0]
                self._terminated[i], self._truncated[i] = terminated, truncated
                obs, info = env.observe(env.names[0]), env.info(0)
            else:  # NextStep: the world that ended last step starts again instead
                obs, info = env.reset()
                self.batch.adopt(i, env.sim)
                self._rewards[i], self._terminated[i], self._truncated[i] = 0.0, False, False
            observations.append(obs)
            infos = self._add_info(infos, info, i)
        self._autoreset = self._terminated | self._truncated
        return (concatenate(self.single_observation_space, observations, self._obs),
                self._rewards.copy(), self._terminated.copy(), self._truncated.copy(), infos)

    def render(self) -> tuple[np.ndarray, ...] | None:
        if self.render_mode != "rgb_array":
            return None
        return tuple(env.render() for env in self.envs)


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

"""PettingZoo's parallel API over one task world with several agents.

All agents act at once each step (their actions go to the core in name order, the order the
core moves them in), and the episode ends for all of them together: on the task's success
(terminations) or at its time limit (truncations). Agents are named ``agent_0`` to
``agent_<N-1>``.
"""

from __future__ import annotations

from typing import Any

from pettingzoo import ParallelEnv

from .base import MAX_AGENTS, CellworldEnv
from .tasks import TASKS


class CellworldParallelEnv(ParallelEnv):
    """Task ``task`` (a key of :data:`~.tasks.TASKS`) with ``agents`` bodies in one world;
    the other keyword arguments are those of :class:`~.base.CellworldEnv`."""

    def __init__(self, task: str, agents: int = 2, **kwargs: Any) -> None:
        if task not in TASKS:
            msg = f"unknown task {task!r}; tasks: {', '.join(TASKS)}"
            raise ValueError(msg)
        if isinstance(agents, bool) or not isinstance(agents, int) or not 2 <= agents <= MAX_AGENTS:
            msg = f"agents must be a whole number from 2 to {MAX_AGENTS}, got {agents!r}"
            raise ValueError(msg)
        self.world: CellworldEnv = TASKS[task](agents=agents, **kwargs)
        self.metadata = {**self.world.metadata, "name": f"cellworld_{task.lower()}_v0",
                         "is_parallelizable": True}
        self.render_mode = self.world.render_mode
        self.possible_agents = list(self.world.names)
        self.agents: list[str] = []
        # one space object per agent, the same object on every call
        self._observation_spaces = {a: self.world.observation_space for a in self.possible_agents}
        self._action_spaces = {a: self.world.action_space for a in self.possible_agents}

    def observation_space(self, agent: str):
        return self._observation_spaces[agent]

    def action_space(self, agent: str):
        return self._action_spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None):
        self.world.reset(seed=seed, options=options)
        self.agents = list(self.possible_agents)
        return ({a: self.world.observe(a) for a in self.agents},
                {a: self.world.info(i) for i, a in enumerate(self.agents)})

    def step(self, actions: dict[str, Any]):
        unknown = sorted(set(actions) - set(self.agents))
        missing = [a for a in self.agents if a not in actions]
        if unknown or missing or not self.agents:
            msg = (f"step needs one action for each live agent {self.agents}; "
                   f"missing {missing}, not live {unknown}" if self.agents
                   else "the episode is over: call reset()")
            raise ValueError(msg)
        rewards, terminated, truncated = self.world.advance(
            [actions[a] for a in self.possible_agents])
        names = self.agents
        observations = {a: self.world.observe(a) for a in names}
        infos = {a: self.world.info(i) for i, a in enumerate(names)}
        out = (observations, {a: float(r) for a, r in zip(names, rewards)},
               {a: terminated for a in names}, {a: truncated for a in names}, infos)
        if terminated or truncated:
            self.agents = []
        return out

    def render(self):
        return self.world.render()

    def close(self) -> None:
        self.world.close()

    def state(self):
        """The whole world's element ids (x, y, z): the global view centralised critics use."""
        return self.world.sim.world.grid.copy()

"""Learning environments over the core agent model: Gymnasium (one agent) and PettingZoo
(several). No ROS: the core library only.

>>> import gymnasium, cellworld_ros.envs
>>> env = gymnasium.make("cellworld/Dig-v0", observations=("voxels", "state"))
>>> obs, info = env.reset(seed=0)

Importing this module registers ``cellworld/<Task>-v0`` for every task of
:data:`~.tasks.TASKS`; ``gymnasium.make("cellworld_ros.envs:cellworld/Dig-v0")`` imports it by
itself. :func:`parallel_env` gives the PettingZoo parallel environment of a task;
``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")`` the native
vector environment of :mod:`.vector` (N worlds stepped in one call).
"""

from __future__ import annotations

from typing import Any

from gymnasium.envs.registration import register, registry

from .base import DEFAULT_OBSERVATIONS, OBSERVATIONS, CellworldEnv, Layout
from .tasks import TASKS, BuildEnv, DigEnv, QuenchEnv, TunnelEnv

__all__ = ["DEFAULT_OBSERVATIONS", "OBSERVATIONS", "TASKS", "BuildEnv", "CellworldEnv",
           "DigEnv", "Layout", "QuenchEnv", "TunnelEnv", "env_id", "parallel_env"]


def env_id(task: str) -> str:
    """The Gymnasium id of a task: ``cellworld/<task>-v0``."""
    return f"cellworld/{task}-v0"


def parallel_env(task: str, agents: int = 2, **kwargs: Any):
    """The PettingZoo ``ParallelEnv`` of ``task`` (Dig, Quench, Tunnel, Build) with
    ``agents`` (2 to 8) bodies in one world; keyword arguments as the Gymnasium env's."""
    from .parallel import CellworldParallelEnv  # pettingzoo only when asked for
    return CellworldParallelEnv(task, agents=agents, **kwargs)


for _task, _cls in TASKS.items():
    if env_id(_task) not in registry:  # a reload registers nothing twice
        # vector_entry_point: gymnasium.make_vec(..., vectorization_mode="vector_entry_point")
        register(id=env_id(_task), entry_point=f"{__name__}.tasks:{_cls.__name__}",
                 vector_entry_point=f"{__name__}.vector:{_task}VectorEnv")

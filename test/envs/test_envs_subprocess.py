"""Gymnasium's AsyncVectorEnv runs the environments in subprocesses started by ``spawn`` or
``forkserver`` (numba's OpenMP threads do not survive ``fork``: docs/envs.md)."""

from __future__ import annotations

from functools import partial

import gymnasium
import numpy as np
from gymnasium.vector import AsyncVectorEnv

from cellworld_ros.envs import env_id  # the import registers the tasks here

SEED = 11
ACTIONS = np.array([[1, 8], [8, 5], [5, 1]])  # forward, dig, turn_left: three steps of two envs


#: A factory a spawned child can unpickle (this test module is not importable there): by
#: module path, so that the child imports the package from the id alone.
_make = partial(gymnasium.make, "cellworld_ros.envs:" + env_id("Dig"),
                observations=("voxels", "state"))


def _single_runs() -> list[list[dict]]:
    runs = []
    for i in range(ACTIONS.shape[1]):
        env = _make()
        obs, _ = env.reset(seed=SEED + i)
        run = [obs]
        for actions in ACTIONS:
            run.append(env.step(int(actions[i]))[0])
        runs.append(run)
        env.close()
    return runs


def test_async_vector_env_over_spawn_and_forkserver_matches_single_envs():
    """One test for both contexts: every child imports numba and loads the kernels (from the
    cache this process just filled), seconds each on a busy host."""
    expected = _single_runs()  # also compiles the kernels the children will load
    for context in ("spawn", "forkserver"):
        envs = AsyncVectorEnv([_make] * ACTIONS.shape[1], context=context)
        try:
            got = [envs.reset(seed=SEED)[0]]
            got += [envs.step(actions)[0] for actions in ACTIONS]
        finally:
            envs.close()
        for t, batch in enumerate(got):
            for i, run in enumerate(expected):
                np.testing.assert_array_equal(batch["voxels"][i], run[t]["voxels"],
                                              err_msg=f"{context}, env {i}, step {t}")
                for key, value in run[t]["state"].items():
                    np.testing.assert_array_equal(batch["state"][key][i], value,
                                                  err_msg=f"{context}, env {i}, {key}")

"""The native vector environment (envs/vector.py, core/batch.py): world by world what single
environments give for the same seeds and actions, autoreset (NextStep) included."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from cellworld_ros.envs import TASKS, env_id  # the import registers the tasks

SEED = 3
WORLDS = 3
STEPS = 14
#: Short episodes, so that every world is reset by the vector (twice) within STEPS.
TIME_LIMIT = 5


def _single_runs(task: str, actions: np.ndarray, **kwargs) -> list[list[tuple]]:
    """Per world, per step: (observation, reward, terminated, truncated, state hash), stepped
    one environment at a time, reset by hand where NextStep resets."""
    runs = []
    for i in range(actions.shape[1]):
        env = gymnasium.make(env_id(task), time_limit=TIME_LIMIT, **kwargs).unwrapped
        obs, _ = env.reset(seed=SEED + i)
        run = [(obs, 0.0, False, False, env.sim.state_hash())]
        done = False
        for t in range(actions.shape[0]):
            if done:
                obs, _ = env.reset()
                reward, terminated, truncated = 0.0, False, False
            else:
                obs, reward, terminated, truncated, _ = env.step(int(actions[t, i]))
            done = terminated or truncated
            run.append((obs, reward, terminated, truncated, env.sim.state_hash()))
        runs.append(run)
    return runs


def _assert_obs_equal(batch: dict, i: int, single: dict, where: str) -> None:
    for key, value in single.items():
        if isinstance(value, dict):
            _assert_obs_equal(batch[key], i, value, where)
        else:
            np.testing.assert_array_equal(batch[key][i], value, err_msg=f"{where}: {key}")


@pytest.mark.parametrize(("task", "observations"), [("Dig", ("voxels", "state")),
                                                     ("Quench", ("rgb", "voxels", "state"))])
def test_vector_env_matches_single_envs_world_by_world(task, observations):
    rng = np.random.default_rng(7)
    actions = rng.integers(0, 10, size=(STEPS, WORLDS))
    expected = _single_runs(task, actions, observations=observations)
    envs = gymnasium.make_vec(env_id(task), num_envs=WORLDS,
                              vectorization_mode="vector_entry_point",
                              observations=observations, time_limit=TIME_LIMIT)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.observation_space == gymnasium.vector.utils.batch_space(
        envs.single_observation_space, WORLDS)
    obs, _ = envs.reset(seed=SEED)
    resets = 0
    for t in range(STEPS + 1):
        if t:
            obs, rewards, terminated, truncated, infos = envs.step(actions[t - 1])
        worlds = envs.unwrapped.envs  # brought up to date with the batch (step counters)
        for i, run in enumerate(expected):
            single, reward, term, trunc, digest = run[t]
            where = f"{task}, world {i}, step {t}"
            _assert_obs_equal(obs, i, single, where)
            assert worlds[i].sim.state_hash() == digest, where
            assert worlds[i].sim.balanced(), where
            if t:
                assert (rewards[i], terminated[i], truncated[i]) == (reward, term, trunc), where
                resets += bool(run[t - 1][2] or run[t - 1][3])  # world i reset at step t
    assert resets >= WORLDS  # the comparison ran past a reset in every world
    envs.close()


def test_every_task_has_a_vector_entry_point():
    for task in TASKS:
        envs = gymnasium.make_vec(env_id(task), num_envs=2,
                                  vectorization_mode="vector_entry_point")
        obs, _ = envs.reset(seed=0)
        assert obs["voxels"].shape == (2, 15, 15, 15)
        obs, *_ = envs.step(envs.action_space.sample())
        assert envs.action_space.shape == (2,)
        envs.close()


def test_vector_env_takes_a_seed_per_world():
    envs = gymnasium.make_vec(env_id("Dig"), num_envs=2, vectorization_mode="vector_entry_point")
    obs, _ = envs.reset(seed=[9, 4])
    for i, seed in enumerate([9, 4]):
        single, _ = gymnasium.make(env_id("Dig")).reset(seed=seed)
        _assert_obs_equal(obs, i, single, f"world {i}, seed {seed}")
    with pytest.raises(ValueError, match=r"one seed per world \(2\), got 3"):
        envs.reset(seed=[1, 2, 3])


def test_vector_env_refusals_name_the_bad_value():
    envs = gymnasium.make_vec(env_id("Dig"), num_envs=2, vectorization_mode="vector_entry_point")
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"one action per world \(2\), got shape \(3,\)"):
        envs.step(np.zeros(3, int))
    with pytest.raises(ValueError, match="integer from 0 to 9.*got np.int64\\(12\\)|got 12"):
        envs.step(np.array([0, 12]))
    with pytest.raises(ValueError, match="num_envs must be a whole number >= 1, got 0"):
        gymnasium.make_vec(env_id("Dig"), num_envs=0, vectorization_mode="vector_entry_point")

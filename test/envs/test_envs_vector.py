"""The native vector environment (envs/vector.py, core/batch.py): world by world what single
environments give for the same seeds and actions, autoreset (NextStep) included."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from scripted import BuildPolicy, DigPolicy, QuenchPolicy, TunnelPolicy

from cellworld_ros.core import set_threads
from cellworld_ros.envs import TASKS, env_id  # the import registers the tasks

SEED = 3
WORLDS = 3
STEPS = 14
#: Short episodes, so that every world is reset by the vector (twice) within STEPS.
TIME_LIMIT = 5
POLICIES = {"Dig": DigPolicy, "Quench": QuenchPolicy, "Tunnel": TunnelPolicy,
            "Build": BuildPolicy}
#: Scripted episodes: long enough to score (and mostly succeed), short enough to end in the run.
SCRIPTED_LIMIT = 60
SCRIPTED_STEPS = 90
NOISE = 0.3


def _single_runs(task: str, actions: np.ndarray, **kwargs) -> list[list[tuple]]:
    """Per world, per step: (observation, reward, terminated, truncated, state hash, info), stepped
    one environment at a time, reset by hand where NextStep resets."""
    runs = []
    for i in range(actions.shape[1]):
        env = gymnasium.make(env_id(task), time_limit=TIME_LIMIT, **kwargs).unwrapped
        obs, info = env.reset(seed=SEED + i)
        run = [(obs, 0.0, False, False, env.sim.state_hash(), info)]
        done = False
        for t in range(actions.shape[0]):
            if done:
                obs, info = env.reset()
                reward, terminated, truncated = 0.0, False, False
            else:
                obs, reward, terminated, truncated, info = env.step(int(actions[t, i]))
            done = terminated or truncated
            run.append((obs, reward, terminated, truncated, env.sim.state_hash(), info))
        runs.append(run)
    return runs


def _scripted_runs(task: str, worlds: int, steps: int) -> tuple[np.ndarray, list[list[tuple]]]:
    """Single environments driven by the task's scripted policy (a fresh one per episode; a
    share NOISE of random actions), reset
    where NextStep resets: the actions (steps, worlds) and per world, per step, (observation,
    reward, terminated, truncated, state hash, info)."""
    actions = np.zeros((steps, worlds), np.int64)
    runs = []
    for i in range(worlds):
        env = gymnasium.make(env_id(task), time_limit=SCRIPTED_LIMIT).unwrapped
        obs, info = env.reset(seed=SEED + i)
        policy = POLICIES[task](SEED + i)
        noise = np.random.default_rng(SEED + i)
        run = [(obs, 0.0, False, False, env.sim.state_hash(), info)]
        done = False
        for t in range(steps):
            if done:
                obs, info = env.reset()
                policy = POLICIES[task](SEED + i + t)
                reward, terminated, truncated = 0.0, False, False
            else:
                # a random action now and then: digs and places that move nothing after ones
                # that moved cells (the infos' tool summaries), backing off, failing
                actions[t, i] = policy(obs) if noise.random() > NOISE else noise.integers(10)
                obs, reward, terminated, truncated, info = env.step(int(actions[t, i]))
            done = terminated or truncated
            run.append((obs, reward, terminated, truncated, env.sim.state_hash(), info))
        runs.append(run)
    return actions, runs


def _assert_infos_equal(got: dict, want: dict, where: str) -> None:
    assert set(got) == set(want), f"{where}: info keys {sorted(got)} != {sorted(want)}"
    for key, value in want.items():
        if isinstance(value, dict):
            _assert_infos_equal(got[key], value, f"{where}: {key}")
        else:
            assert got[key].dtype == value.dtype, f"{where}: {key}"
            np.testing.assert_array_equal(got[key], value, err_msg=f"{where}: {key}")


def _assert_obs_equal(batch: dict, i: int, single: dict, where: str) -> None:
    for key, value in single.items():
        if isinstance(value, dict):
            _assert_obs_equal(batch[key], i, value, where)
        else:
            np.testing.assert_array_equal(batch[key][i], value, err_msg=f"{where}: {key}")


@pytest.mark.parametrize(("task", "observations", "dtype"),
                         [("Dig", ("voxels", "state"), np.int64),
                          ("Quench", ("rgb", "voxels", "state"), np.int64),
                          ("Dig", ("depth", "labels"), np.uint8),
                          ("Tunnel", ("voxels",), np.int32)],
                         ids=["Dig voxels+state", "Quench rgb+voxels+state",
                              "Dig depth+labels, uint8 actions", "Tunnel voxels, int32 actions"])
def test_vector_env_matches_single_envs_world_by_world(task, observations, dtype):
    rng = np.random.default_rng(7)
    actions = rng.integers(0, 10, size=(STEPS, WORLDS)).astype(dtype)
    expected = _single_runs(task, actions, observations=observations)
    envs = gymnasium.make_vec(env_id(task), num_envs=WORLDS,
                              vectorization_mode="vector_entry_point",
                              observations=observations, time_limit=TIME_LIMIT)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.observation_space == gymnasium.vector.utils.batch_space(
        envs.single_observation_space, WORLDS)
    obs, infos = envs.reset(seed=SEED)
    resets = 0
    for t in range(STEPS + 1):
        if t:
            obs, rewards, terminated, truncated, infos = envs.step(actions[t - 1])
        # the infos first: the envs property below says every tool afresh
        _assert_step_as_singles(envs.unwrapped, obs, infos, expected, t, task)
        worlds = envs.unwrapped.envs  # brought up to date with the batch (step counters)
        for i, run in enumerate(expected):
            single, reward, term, trunc, digest, info = run[t]
            where = f"{task}, world {i}, step {t}"
            assert worlds[i].sim.state_hash() == digest, where
            assert worlds[i].sim.balanced(), where
            if t:
                assert (rewards[i], terminated[i], truncated[i]) == (reward, term, trunc), where
                resets += bool(run[t - 1][2] or run[t - 1][3])  # world i reset at step t
    assert resets >= WORLDS  # the comparison ran past a reset in every world
    envs.close()


def _assert_step_as_singles(vector, obs, infos, expected, t: int, task: str) -> None:
    """At step ``t`` each world's observation is its single env's, and the infos are
    Gymnasium's merge of the single envs' infos."""
    want: dict = {}
    for i, run in enumerate(expected):
        single, *_, info = run[t]
        _assert_obs_equal(obs, i, single, f"{task}, world {i}, step {t}")
        want = vector._add_info(want, info, i)
    _assert_infos_equal(infos, want, f"{task}, step {t}")


@pytest.mark.parametrize("task", TASKS)
def test_vector_env_scores_every_task_as_single_envs_do_on_two_threads(task):
    """Each task's scores over the batch (_batch_scores, _batch_success) against its single
    envs' own, with scripted play that scores, succeeds and ends; the infos against Gymnasium's
    merge of the single envs' infos; the batch stepped on two threads."""
    actions, expected = _scripted_runs(task, WORLDS, SCRIPTED_STEPS)
    set_threads(2)  # the conftest's one thread comes back after the test
    envs = gymnasium.make_vec(env_id(task), num_envs=WORLDS,
                              vectorization_mode="vector_entry_point",
                              time_limit=SCRIPTED_LIMIT)
    vector = envs.unwrapped
    obs, infos = envs.reset(seed=SEED)
    scored = ended = 0
    for t in range(SCRIPTED_STEPS + 1):
        if t:
            obs, rewards, terminated, truncated, infos = envs.step(actions[t - 1])
        _assert_step_as_singles(vector, obs, infos, expected, t, task)
        for i, run in enumerate(expected):
            _, reward, term, trunc, _, _ = run[t]
            if t:
                assert (rewards[i], terminated[i], truncated[i]) == (reward, term, trunc), \
                    f"{task}, world {i}, step {t}"
                scored += reward != 0
                ended += term or trunc
    for i, run in enumerate(expected):
        assert vector.envs[i].sim.state_hash() == run[-1][4], f"{task}, world {i}"
    assert scored and ended, f"{task}: the play scored {scored} times and ended {ended}"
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

"""The tasks: decided by the seed, solvable and not free, conserving, and Quench's lava out of
the water's reach."""

from __future__ import annotations

import numpy as np
import pytest
from scripted import (FORWARD, JUMP, NOOP, TURN_LEFT, BuildPolicy, DigPolicy, QuenchPolicy,
                      TunnelPolicy, front_of)

from cellworld_ros.envs import OBSERVATIONS, TASKS
from cellworld_ros.envs.terrain import FLOOR

POLICIES = {"Dig": DigPolicy, "Quench": QuenchPolicy, "Tunnel": TunnelPolicy,
            "Build": BuildPolicy}
SEEDS = range(20)


def run_episode(env, seed: int, policy) -> dict:
    """One episode to its end; the ledger must balance after every step."""
    obs, info = env.reset(seed=seed)
    total = 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        assert env.sim.balanced(), f"{env.task} seed {seed}: the ledger does not balance"
        assert terminated == info["success"]
        if terminated or truncated:
            assert truncated == (not terminated and info["step"] == env.time_limit)
            return {**info, "return": total}


def random_policy(seed: int):
    rng = np.random.default_rng(1000 + seed)
    return lambda obs: int(rng.integers(10))


@pytest.mark.parametrize("task", TASKS)
def test_a_scripted_policy_solves_at_least_16_of_20_seeds(task):
    env = TASKS[task]()
    results = [run_episode(env, seed, POLICIES[task](seed)) for seed in SEEDS]
    wins = sum(r["success"] for r in results)
    assert wins >= 16, f"{task}: scripted policy solved {wins} of 20"
    # the reward adds up to the score the task reports
    assert all(r["return"] == pytest.approx(r["score"]) for r in results)


@pytest.mark.parametrize("task", TASKS)
def test_random_actions_solve_at_most_2_of_20_seeds(task):
    env = TASKS[task]()
    wins = sum(run_episode(env, seed, random_policy(seed))["success"] for seed in SEEDS)
    assert wins <= 2, f"{task}: uniformly random actions solved {wins} of 20"


@pytest.mark.parametrize("task", TASKS)
def test_the_same_seed_and_actions_give_the_same_episode(task):
    runs = []
    for _ in range(2):
        env = TASKS[task](observations=OBSERVATIONS)
        obs, _ = env.reset(seed=7)
        rng = np.random.default_rng(3)
        trace = [obs]
        for _ in range(25):
            obs, reward, *_ = env.step(int(rng.integers(10)))
            trace.append((obs, reward))
        runs.append((trace, env.sim.state_hash()))
    (first, hash_a), (second, hash_b) = runs
    assert hash_a == hash_b
    for a, b in zip(first, second):
        np.testing.assert_equal(a, b)
    # and the seed decides: another one lays out another world
    env = TASKS[task]()
    env.reset(seed=8)
    other = env.sim.state_hash()
    env.reset(seed=7)
    assert env.sim.state_hash() != other


def test_quench_water_never_reaches_the_lava_without_the_agent():
    env = TASKS["Quench"]()
    stone = env.table.id_of("stone")
    for seed in range(5):
        env.reset(seed=seed)
        total = 0.0
        for _ in range(3 * env.time_limit):  # idle, well past the time limit
            _, reward, terminated, _, info = env.step(NOOP)
            total += reward
            assert not terminated
        assert total == 0.0 and int(env.sim.world.ledger.produced[stone]) == 0
        assert env.sim.balanced()


def test_quench_reward_is_the_stone_the_ledger_says_was_produced():
    env = TASKS["Quench"]()
    stone = env.table.id_of("stone")
    info = run_episode(env, 0, QuenchPolicy(0))
    assert info["success"]
    assert info["return"] == int(env.sim.world.ledger.produced[stone]) >= env.STONE


@pytest.mark.parametrize("seed", range(5))
def test_tunnel_barrier_is_three_high_across_the_whole_width_and_not_climbable(seed):
    env = TASKS["Tunnel"]()
    obs, _ = env.reset(seed=seed)
    grid, stone = env.sim.world.grid, env.table.id_of("stone")
    start_x, goal_x = int(obs["state"]["position"][0]), int(obs["state"]["goal"][0])
    walls = [x for x in range(start_x + 1, goal_x)
             if (grid[x, :, FLOOR:FLOOR + 3] == stone).all()]
    assert walls, f"seed {seed}: no plane between start and goal is stone 3 high across y"
    # face east, then jump and walk east in turn, never digging: the barrier holds
    for t in range(env.time_limit):
        facing_east = front_of(float(obs["state"]["yaw"][0])) == (1, 0)
        action = (JUMP if t % 2 else FORWARD) if facing_east else TURN_LEFT
        obs, _, terminated, truncated, _ = env.step(action)
        assert not terminated
    assert int(obs["state"]["position"][0]) < walls[0]
    assert int(obs["state"]["position"][0]) == walls[0] - 1  # it did walk up to the wall


@pytest.mark.parametrize("task", ["Build", "Dig"])
def test_nothing_is_done_at_the_start(task):
    env = TASKS[task]()
    for seed in range(5):
        env.reset(seed=seed)
        assert env._scores().sum() == 0.0 and not env._is_success(env._scores())


@pytest.mark.parametrize("task", TASKS)
def test_parallel_episodes_conserve_matter(task):
    from cellworld_ros.envs import parallel_env
    env = parallel_env(task, agents=4)
    env.reset(seed=2)
    rng = np.random.default_rng(5)
    while env.agents:
        env.step({a: int(rng.integers(10)) for a in env.agents})
        assert env.world.sim.balanced()


def test_the_camera_observations_come_from_the_agents_own_eyes():
    """Walked up to the Tunnel's barrier and facing it, the agent sees stone close by in the
    middle of its images; turned round, it does not."""
    env = TASKS["Tunnel"](observations=("rgb", "depth", "labels", "state"))
    obs, _ = env.reset(seed=1)
    stone = env.table.id_of("stone")
    for _ in range(40):
        if front_of(float(obs["state"]["yaw"][0])) != (1, 0):
            obs, *_ = env.step(TURN_LEFT)
        else:
            obs, *_ = env.step(FORWARD)
    h, w = obs["labels"].shape
    middle = (slice(h // 2 - 4, h // 2 + 4), slice(w // 2 - 4, w // 2 + 4))
    assert (obs["labels"][middle] == stone).all()
    assert obs["depth"][middle].max() < 2 * env.sim.world.voxel_size
    for _ in range(2):
        obs, *_ = env.step(TURN_LEFT)
    assert not (obs["labels"][middle] == stone).all()
    assert obs["depth"][middle].min() > 2 * env.sim.world.voxel_size


def test_parallel_rewards_are_each_agents_in_dig_and_the_teams_in_build():
    from cellworld_ros.envs import parallel_env
    for task, own in (("Dig", True), ("Build", False)):
        env = parallel_env(task, agents=2)
        observations, _ = env.reset(seed=0)
        policy = POLICIES[task](0)
        returns = {a: 0.0 for a in env.agents}
        while env.agents:  # agent_0 works, agent_1 stands still
            observations, rewards, *_ = env.step(
                {"agent_0": policy(observations["agent_0"]), "agent_1": NOOP})
            for a, r in rewards.items():
                returns[a] += r
        assert returns["agent_0"] > 0
        assert returns["agent_1"] == (0.0 if own else returns["agent_0"])

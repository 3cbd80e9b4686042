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


def test_start_columns_are_the_free_columns_in_flatnonzero_order():
    """The kernel that gathers a reset's candidate starts gives the columns the masks say
    (vacuum at the ground and above it, on a solid cell, within the distances), in the
    order np.flatnonzero gives them: np_random.choice then draws the same starts."""
    from cellworld_ros.envs.base import _NOWHERE, _free_columns
    rng = np.random.default_rng(31)
    solid = np.array([False, True, True, False, True])
    for _ in range(300):
        shape = (int(rng.integers(3, 20)), int(rng.integers(3, 20)), int(rng.integers(3, 8)))
        grid = (rng.integers(0, 5, shape) * (rng.random(shape) < 0.5)).astype(np.uint8)
        x0, y0 = int(rng.integers(0, shape[0])), int(rng.integers(0, shape[1]))
        x1, y1 = int(rng.integers(x0, shape[0] + 1)), int(rng.integers(y0, shape[1] + 1))
        z = int(rng.integers(1, shape[2] - 1))
        ground = grid[x0:x1, y0:y1, z - 1:z + 2]
        free = (ground[:, :, 1] == 0) & (ground[:, :, 2] == 0) & solid[ground[:, :, 0]]
        nearest = _NOWHERE
        closest, farthest = 1.5, 4.0
        if rng.random() < 0.7:
            # the bounds themselves among the distances: both are inside
            nearest = rng.choice([0.5, closest, 2.5, farthest, 5.0], (x1 - x0, y1 - y0))
            free &= (nearest >= closest) & (nearest <= farthest)
        out = np.empty((x1 - x0) * (y1 - y0), np.int64)
        count = _free_columns(grid, x0, x1, y0, y1, z, solid, nearest, closest, farthest, out)
        np.testing.assert_array_equal(out[:count], np.flatnonzero(free))


def test_reset_geometry_tables_give_the_numbers_computed_directly():
    """The tables a reset slices (the cone of a mound, the distances of start columns to
    whole-number points) hold what np.hypot of the same offsets gives, bit for bit, at edges
    and corners of the world too."""
    from cellworld_ros.envs.base import _distances
    from cellworld_ros.envs import terrain
    rng = np.random.default_rng(30)
    for _ in range(2000):
        x0, y0 = (int(v) for v in rng.integers(0, 30, 2))
        x1, y1 = x0 + int(rng.integers(1, 12)), y0 + int(rng.integers(1, 12))
        for px, py in ((int(rng.integers(-9, 45)), int(rng.integers(-9, 45))), (2.5, 7.5)):
            direct = np.hypot(np.arange(x0, x1)[:, None] - px, np.arange(y0, y1)[None, :] - py)
            got = _distances(x0, x1, y0, y1, px, py)
            assert got.shape == direct.shape and got.tobytes() == direct.tobytes()
    for _ in range(500):
        shape = (int(rng.integers(1, 20)), int(rng.integers(1, 20)), 12)
        grid = (rng.integers(0, 3, shape) * (rng.random(shape) < 0.3)).astype(np.uint8)
        centre = (int(rng.integers(-6, shape[0] + 6)), int(rng.integers(-6, shape[1] + 6)))
        radius, height = float(rng.choice([0.5, 1.0, 2.5, 3.0, 4.2])), int(rng.integers(1, 6))
        expected = grid.copy()
        for i, j in np.ndindex(shape[:2]):  # the cone's definition, column by column
            top = np.ceil(height * max(1.0 - np.hypot(i - centre[0], j - centre[1]) / radius,
                                       0.0))
            for k in range(int(top)):
                if expected[i, j, terrain.FLOOR + k] == 0:
                    expected[i, j, terrain.FLOOR + k] = 9
        terrain.mound(grid, centre, radius, height, 9)
        np.testing.assert_array_equal(grid, expected)

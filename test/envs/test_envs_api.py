"""The environments against the checkers users run first, and their refusals."""

from __future__ import annotations

import subprocess
import sys

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

import cellworld_ros.envs as envs
from cellworld_ros.envs import OBSERVATIONS, TASKS, env_id, parallel_env

#: Each observation alone, the default pair and all five together.
OBSERVATION_SETS = [(name,) for name in OBSERVATIONS] + [envs.DEFAULT_OBSERVATIONS, OBSERVATIONS]


@pytest.mark.parametrize("observations", OBSERVATION_SETS, ids="+".join)
@pytest.mark.parametrize("task", TASKS)
def test_gymnasium_check_env_passes(task, observations):
    render_mode = "rgb_array" if observations == OBSERVATIONS else None
    env = gymnasium.make(env_id(task), observations=observations, render_mode=render_mode)
    check_env(env.unwrapped)
    obs, _ = env.reset(seed=0)
    assert sorted(obs) == sorted(observations)
    if render_mode:
        frame = env.render()
        assert frame.dtype == np.uint8 and frame.shape == (240, 320, 3) and frame.any()
    env.close()


@pytest.mark.parametrize("task", TASKS)
def test_pettingzoo_parallel_api_test_passes(task):
    env = parallel_env(task, agents=3, observations=("voxels", "state"))
    parallel_api_test(env, num_cycles=40)


@pytest.mark.parametrize("agents", [2, 8])
def test_parallel_env_holds_two_to_eight_agents_in_one_world(agents):
    env = parallel_env("Dig", agents=agents)
    observations, infos = env.reset(seed=4)
    assert env.agents == [f"agent_{i}" for i in range(agents)] == sorted(observations)
    assert env.world.sim.agents() == env.agents  # one world, all the bodies in it
    rng = np.random.default_rng(0)
    while env.agents:
        actions = {a: int(rng.integers(10)) for a in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)
        assert set(rewards) == set(actions)
    assert all(truncations.values()) or all(terminations.values())
    assert env.world.sim.balanced()


def test_every_task_is_registered_under_cellworld():
    for task in ("Dig", "Quench", "Tunnel", "Build"):
        assert f"cellworld/{task}-v0" in gymnasium.registry


def test_make_by_module_path_needs_no_import_and_no_ros():
    code = ("import sys, gymnasium\n"
            "assert 'cellworld_ros.envs' not in sys.modules\n"
            "env = gymnasium.make('cellworld_ros.envs:cellworld/Dig-v0')\n"
            "env.reset(seed=0); env.step(0)\n"
            "import cellworld_ros.envs; cellworld_ros.envs.parallel_env('Build', agents=2)\n"
            "print(sorted(m for m in ('rclpy', 'open3d') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_refusals_name_the_bad_value():
    with pytest.raises(ValueError, match="'colour'"):
        envs.DigEnv(observations=("rgb", "colour"))
    with pytest.raises(ValueError, match="agents must be .* 1 to 8, got 9"):
        envs.DigEnv(agents=9)
    with pytest.raises(ValueError, match="from 2 to 8, got 1"):
        parallel_env("Dig", agents=1)
    with pytest.raises(ValueError, match="unknown task 'Swim'"):
        parallel_env("Swim")
    env = envs.TunnelEnv()
    with pytest.raises(gymnasium.error.ResetNeeded, match="reset"):
        env.step(0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="got 10"):
        env.step(10)
    pz = parallel_env("Tunnel", agents=2)
    pz.reset(seed=0)
    with pytest.raises(ValueError, match=r"missing \['agent_1'\]"):
        pz.step({"agent_0": 0})


@pytest.mark.parametrize("observations", [("depth",), ("labels",), ("rgb", "depth", "labels")],
                         ids="+".join)
def test_camera_observations_are_the_mounted_cameras_frames(observations):
    """Each camera image observed is the frame of the agent's mounted camera from a renderer
    that keeps nothing (the env keeps its camera in cells per body position, its renderer the
    derived data and the last frame, and copies out only the images observed)."""
    from cellworld_ros.render.camera import Camera
    from cellworld_ros.render.mount import mounted_pose
    from cellworld_ros.render.scene import VoxelScene
    from cellworld_ros.render.traversal import TraversalRenderer
    env = gymnasium.make(env_id("Dig"), observations=observations).unwrapped
    obs, _ = env.reset(seed=4)
    rng = np.random.default_rng(4)
    for t in range(40):
        w = env.sim.world
        camera = Camera(env.camera, mounted_pose(env.sim.agent("agent"), w.voxel_size, w.origin))
        want = TraversalRenderer().render(
            VoxelScene(w.grid.copy(), w.origin, w.voxel_size, env.table.colors), camera)
        assert sorted(obs) == sorted(observations)
        if "rgb" in obs:
            np.testing.assert_array_equal(obs["rgb"], want.rgb, err_msg=f"step {t}")
        if "depth" in obs:
            assert obs["depth"].dtype == np.float32
            np.testing.assert_array_equal(obs["depth"], np.minimum(want.depth, env._max_depth),
                                          err_msg=f"step {t}")
        if "labels" in obs:
            np.testing.assert_array_equal(obs["labels"], want.labels, err_msg=f"step {t}")
        obs, *_ = env.step(int(rng.integers(10)) if t % 5 else 0)  # some steps stand still

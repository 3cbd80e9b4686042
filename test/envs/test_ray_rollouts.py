"""examples/ray_rollouts.py on a local Ray instance of 2 CPUs: the actors' rollouts equal the
same environments stepped in this process."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

ray = pytest.importorskip("ray")

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "ray_rollouts.py"
SEEDS = [5, 6, 7]
STEPS = 12


def _example():
    spec = importlib.util.spec_from_file_location("ray_rollouts", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_ray_rollouts_equal_the_same_envs_stepped_here():
    example = _example()
    # here first: this process compiles the kernels the actors then load from the cache
    expected = [example.rollout(example.make_env("Dig", time_limit=5), s, STEPS) for s in SEEDS]
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        got = example.collect("Dig", SEEDS, STEPS, workers=2, time_limit=5)
    finally:
        ray.shutdown()
    assert len(got) == len(SEEDS)
    for seed, mine, theirs in zip(SEEDS, expected, got):
        assert sorted(mine) == sorted(theirs)
        assert mine["done"].any()  # past an episode end (time_limit 5 within 12 steps)
        for key in mine:
            np.testing.assert_array_equal(theirs[key], mine[key], err_msg=f"seed {seed}: {key}")

#!/usr/bin/env python3
"""Rollouts of the learning environments from Ray actors, one environment per actor.

    python3 examples/ray_rollouts.py                       # a local Ray instance on this host
    python3 examples/ray_rollouts.py --address auto        # the cluster this host has joined
    python3 examples/ray_rollouts.py --address ray://head:10001 --workers 32

Each actor holds one ``cellworld/<Task>-v0`` environment and plays seeded random actions from a
seeded reset, so a rollout is a function of (task, seed, steps): :func:`rollout` run in this
process gives the same arrays as the actor does (the test checks that). Prints, per rollout,
its seed, return and the steps to its first episode end.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import gymnasium
import numpy as np

from cellworld_ros.envs import TASKS, env_id  # the import registers the tasks


def rollout(env: gymnasium.Env, seed: int, steps: int) -> dict[str, np.ndarray]:
    """``steps`` random actions (drawn from ``seed``) from ``env.reset(seed=seed)``, reset
    again (without a seed) when an episode ends: the voxels and positions seen, the actions,
    rewards and episode ends."""
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    out: dict[str, list] = {"voxels": [obs["voxels"]], "position": [obs["state"]["position"]],
                            "action": [], "reward": [], "done": []}
    for _ in range(steps):
        action = int(rng.integers(env.action_space.n))
        obs, reward, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset()
        out["voxels"].append(obs["voxels"])
        out["position"].append(obs["state"]["position"])
        out["action"].append(action)
        out["reward"].append(reward)
        out["done"].append(terminated or truncated)
    return {key: np.array(value) for key, value in out.items()}


def make_env(task: str, **kwargs: Any) -> gymnasium.Env:
    return gymnasium.make(env_id(task), observations=("voxels", "state"), **kwargs)


def collect(task: str, seeds: list[int], steps: int, workers: int,
            **env_kwargs: Any) -> list[dict[str, np.ndarray]]:
    """One rollout per seed from ``workers`` Ray actors (ray.init must have been called),
    in the order of ``seeds``."""
    import ray

    @ray.remote(num_cpus=1)
    class RolloutWorker:
        def __init__(self) -> None:
            # numba's threads would fight the other actors' for the cores: one per actor
            from cellworld_ros.core import set_threads
            set_threads(1)
            self.env = make_env(task, **env_kwargs)

        def rollout(self, seed: int) -> dict[str, np.ndarray]:
            return rollout(self.env, seed, steps)

    actors = [RolloutWorker.remote() for _ in range(max(1, min(workers, len(seeds))))]
    futures = [actors[i % len(actors)].rollout.remote(s) for i, s in enumerate(seeds)]
    try:
        return ray.get(futures)
    finally:
        for actor in actors:
            ray.kill(actor)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="Dig", choices=sorted(TASKS))
    parser.add_argument("--address", default=None,
                        help="a Ray cluster (auto, or ray://host:10001); default: start one here")
    parser.add_argument("--workers", type=int, default=2, help="actors (one env each)")
    parser.add_argument("--rollouts", type=int, default=4)
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args(argv)
    import ray
    if args.address:
        ray.init(address=args.address)
    else:
        ray.init(num_cpus=args.workers, include_dashboard=False)
    try:
        seeds = list(range(args.rollouts))
        for seed, r in zip(seeds, collect(args.task, seeds, args.steps, args.workers)):
            ends = np.flatnonzero(r["done"])
            first = int(ends[0]) + 1 if ends.size else None
            print(f"seed {seed}: return {r['reward'].sum():.1f} over {args.steps} steps, "
                  f"first episode end at step {first}")
    finally:
        ray.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

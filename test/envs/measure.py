"""The figures and pictures of docs/envs.md (not a test: run it by hand).

    .venv/bin/python test/envs/measure.py rates [--seeds 100]   # scripted and random success
    .venv/bin/python test/envs/measure.py pictures docs/envs    # <task>_start.png, <task>_solved.png
    .venv/bin/python test/envs/measure.py steps                 # ms per step, per observation set

Seeds 0 to N-1; the random policy of seed s draws its actions from default_rng(1000 + s), as
the tests do.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # scripted.py beside this file

from scripted import BuildPolicy, DigPolicy, QuenchPolicy, TunnelPolicy  # noqa: E402

from cellworld_ros.core import set_threads  # noqa: E402
from cellworld_ros.envs import TASKS  # noqa: E402

POLICIES = {"Dig": DigPolicy, "Quench": QuenchPolicy, "Tunnel": TunnelPolicy,
            "Build": BuildPolicy}


def episode(env, seed: int, scripted: bool) -> dict:
    obs, info = env.reset(seed=seed)
    policy = POLICIES[env.task](seed)
    rng = np.random.default_rng(1000 + seed)
    while True:
        action = policy(obs) if scripted else int(rng.integers(10))
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return info


def rates(seeds: int) -> None:
    print("| task | time limit | scripted | random | scripted steps (mean, max) |")
    print("|---|---|---|---|---|")
    for task, cls in TASKS.items():
        env = cls()
        scripted = [episode(env, s, True) for s in range(seeds)]
        random = [episode(env, s, False) for s in range(seeds)]
        steps = [i["step"] for i in scripted if i["success"]]
        print(f"| {task} | {cls.time_limit} | {sum(i['success'] for i in scripted)}/{seeds} "
              f"| {sum(i['success'] for i in random)}/{seeds} "
              f"| {np.mean(steps):.0f}, {max(steps)} |", flush=True)


def steps(count: int = 300) -> None:
    """Milliseconds per step (uniformly random actions, the observations built every step)
    of Dig with each observation set, and of its parallel env with 8 agents."""
    from cellworld_ros.envs import DEFAULT_OBSERVATIONS, OBSERVATIONS, parallel_env
    print("| env | observations | ms per step (median of 3 runs) |")
    print("|---|---|---|")
    for label, make, observations in (
            ("Dig-v0", lambda o: TASKS["Dig"](observations=o), DEFAULT_OBSERVATIONS),
            ("Dig-v0", lambda o: TASKS["Dig"](observations=o), ("rgb",)),
            ("Dig-v0", lambda o: TASKS["Dig"](observations=o), OBSERVATIONS),
            ("parallel Dig, 8 agents", lambda o: parallel_env("Dig", 8, observations=o),
             DEFAULT_OBSERVATIONS)):
        env = make(observations)
        rng = np.random.default_rng(0)
        runs = []
        for run in range(4):  # the first warms the JIT and the renderer
            env.reset(seed=run)
            start = time.perf_counter()
            for _ in range(count):
                if hasattr(env, "possible_agents"):
                    env.step({a: int(rng.integers(10)) for a in env.possible_agents})
                    if not env.agents:
                        env.reset(seed=run)
                elif any(env.step(int(rng.integers(10)))[2:4]):
                    env.reset(seed=run)
            runs.append((time.perf_counter() - start) / count * 1000)
        print(f"| {label} | {'+'.join(observations)} | {np.median(runs[1:]):.2f} |", flush=True)


def pictures(directory: Path, seed: int = 0) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    directory.mkdir(parents=True, exist_ok=True)
    for task, cls in TASKS.items():
        env = cls(render_mode="rgb_array", render_size=(480, 360))
        obs, info = env.reset(seed=seed)
        plt.imsave(directory / f"{task.lower()}_start.png", env.render())
        policy = POLICIES[task](seed)
        while True:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            if terminated or truncated:
                break
        plt.imsave(directory / f"{task.lower()}_solved.png", env.render())
        print(f"{task}: seed {seed}, success {info['success']} at step {info['step']}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    sub.add_parser("rates").add_argument("--seeds", type=int, default=20)
    sub.add_parser("pictures").add_argument("directory", type=Path)
    sub.add_parser("steps")
    args = parser.parse_args()
    set_threads(1)  # small worlds: one thread is faster
    if args.what == "rates":
        rates(args.seeds)
    elif args.what == "steps":
        steps()
    else:
        pictures(args.directory)


if __name__ == "__main__":
    main()

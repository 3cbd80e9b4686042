"""Benchmark group ``envs``: environment steps per second with random actions, beside Crafter.

Crafter (Hafner 2021, ``crafter`` 1.8.3, 64 x 64 RGB) is a benchmark-only dependency, not in
requirements.lock: ``pip install crafter==1.8.3`` into the venv to get the comparison (with
numba importable its world generation is not pure Python). Without it the rows carry
``crafter: "missing"`` and no ratio. Every figure of a run is measured in that one run, so the
ratios compare the two under the same load.

Rows: one ``cellworld/Dig-v0`` env with 64 x 64 ``rgb`` in this process on one thread; the native
vector of 16 with ``rgb`` and with ``voxels`` only, on two threads (the worlds shared out). Autoresets are part of the
steps (a random policy ends Dig by its time limit).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable

import numpy as np

from ..core import set_threads

TASK = "Dig"
VECTOR = 16
SECONDS = 6.0  # of stepping per row, after a warm-up
QUICK_SECONDS = 1.5
WARMUP_STEPS = 20
#: Threads of the vector rows (the issue's targets are for 2 cores).
VECTOR_CORES = 2


def _rate(step: Callable[[], None], per_call: int, seconds: float) -> float:
    """Environment steps per second of ``step`` (``per_call`` env steps each) over ``seconds``."""
    for _ in range(WARMUP_STEPS):
        step()
    calls, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < seconds:
        step()
        calls += 1
    return calls * per_call / elapsed


def crafter_rate(seconds: float) -> float | None:
    """Steps per second of one Crafter env (64 x 64 RGB), or None without ``crafter``."""
    try:
        import crafter
    except ImportError:
        return None
    env = crafter.Env(size=(64, 64), seed=0)
    env.reset()
    rng = np.random.default_rng(0)

    def step() -> None:
        _, _, done, _ = env.step(int(rng.integers(env.action_space.n)))
        if done:
            env.reset()

    return _rate(step, 1, seconds)


def _single(observations: tuple[str, ...], seconds: float) -> float:
    import gymnasium

    import cellworld_ros.envs as envs
    env = gymnasium.make(envs.env_id(TASK), observations=observations)
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def step() -> None:
        _, _, terminated, truncated, _ = env.step(int(rng.integers(10)))
        if terminated or truncated:
            env.reset()

    return _rate(step, 1, seconds)


def _vector(observations: tuple[str, ...], seconds: float) -> float:
    import gymnasium

    import cellworld_ros.envs as envs
    vec = gymnasium.make_vec(envs.env_id(TASK), num_envs=VECTOR,
                             vectorization_mode="vector_entry_point", observations=observations)
    vec.reset(seed=0)
    rng = np.random.default_rng(0)
    return _rate(lambda: vec.step(rng.integers(0, 10, VECTOR)), VECTOR, seconds)


def envs_rows(quick: bool, record, progress) -> list[dict]:
    seconds = QUICK_SECONDS if quick else SECONDS
    set_threads(1)  # what the envs pick for a 32 x 32 x 16 world (core.jit.threads_for)
    progress("envs: Crafter, one env, 64x64 RGB")
    crafter = crafter_rate(seconds)
    if crafter is None:
        progress("envs: crafter is not installed (pip install crafter==1.8.3): no ratios")
    # the vector shares its worlds out over the cores (the "on 2 cores"); Crafter and
    # the one env are one process on one core
    cores = min(VECTOR_CORES, os.cpu_count() or 1)
    cases = (("one env, 64x64 rgb", 1, 1, lambda: _single(("rgb",), seconds)),
             (f"vector of {VECTOR}, 64x64 rgb", VECTOR, cores,
              lambda: _vector(("rgb",), seconds)),
             (f"vector of {VECTOR}, voxels", VECTOR, cores,
              lambda: _vector(("voxels",), seconds)))
    rows = []
    for what, count, threads, measure in cases:
        progress(f"envs: {what}")
        set_threads(threads)
        rate = measure()
        rows.append(record(
            "envs", "32x32x16", TASK, threads, what=what, envs=count,
            steps_per_s=round(rate, 1),
            crafter_steps_per_s=round(crafter, 1) if crafter is not None else "missing",
            ratio_to_crafter=round(rate / crafter, 1) if crafter is not None else None,
            load_average=round(os.getloadavg()[0], 1)))  # the ratios' context: a busy host
    return rows

"""Benchmark group ``envs``: environment steps per second with random actions, beside Crafter.

Crafter (Hafner 2021, ``crafter`` 1.8.3, 64 x 64 RGB) is a benchmark-only dependency, not in
requirements.lock: ``pip install crafter==1.8.3`` into the venv to get the comparison (with
numba importable its world generation is not pure Python). Without it the rows carry
``crafter: "missing"`` and no ratio. Each row's stepping alternates with Crafter's in
:data:`WINDOWS` windows of equal length: a host whose speed drifts (this one moves by half
within minutes) slows both alike, and the ratio is the median of each window's ratio to the
Crafter window just before it.

Rows: one ``cellworld/Dig-v0`` env with 64 x 64 ``rgb`` in this process on one thread; the native
vector of 16 with ``rgb`` and with ``voxels`` only, on two threads (the worlds shared out). Autoresets are part of the
steps (a random policy ends Dig by its time limit).
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable

import numpy as np

from ..core import set_threads

TASK = "Dig"
VECTOR = 16
SECONDS = 6.0  # of stepping per row (and as long of Crafter beside it), after a warm-up
QUICK_SECONDS = 1.5
#: Windows a row's stepping and Crafter's alternate in.
WINDOWS = 6
WARMUP_STEPS = 20
#: Threads of the vector rows (the issue's targets are for 2 cores).
VECTOR_CORES = 2


def _rate(step: Callable[[], None], per_call: int, seconds: float) -> float:
    """Environment steps per second of ``step`` (``per_call`` env steps each) over ``seconds``."""
    calls, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < seconds:
        step()
        calls += 1
    return calls * per_call / elapsed


def _warmed(step: Callable[[], None]) -> Callable[[], None]:
    for _ in range(WARMUP_STEPS):
        step()
    return step


def crafter_stepper() -> Callable[[], None] | None:
    """One step of one Crafter env (64 x 64 RGB) a call, or None without ``crafter``."""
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

    return _warmed(step)


def _single(observations: tuple[str, ...]) -> Callable[[], None]:
    import gymnasium

    import cellworld_ros.envs as envs
    env = gymnasium.make(envs.env_id(TASK), observations=observations)
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def step() -> None:
        _, _, terminated, truncated, _ = env.step(int(rng.integers(10)))
        if terminated or truncated:
            env.reset()

    return _warmed(step)


def _vector(observations: tuple[str, ...]) -> Callable[[], None]:
    import gymnasium

    import cellworld_ros.envs as envs
    vec = gymnasium.make_vec(envs.env_id(TASK), num_envs=VECTOR,
                             vectorization_mode="vector_entry_point", observations=observations)
    vec.reset(seed=0)
    rng = np.random.default_rng(0)
    return _warmed(lambda: vec.step(rng.integers(0, 10, VECTOR)))


def beside_crafter(step: Callable[[], None], per_call: int, threads: int,
                   crafter: Callable[[], None] | None, seconds: float
                   ) -> tuple[float, float | None, float | None]:
    """(env steps per second, Crafter's, their ratio): ``seconds`` of ``step`` on ``threads``
    numba threads in :data:`WINDOWS` windows, each after as long a window of ``crafter`` (on one
    thread); medians over the windows, the ratio the median of the windows' own ratios."""
    if crafter is None:
        set_threads(threads)
        return _rate(step, per_call, seconds), None, None
    rates, crafters = [], []
    for _ in range(WINDOWS):
        set_threads(1)
        crafters.append(_rate(crafter, 1, seconds / WINDOWS))
        set_threads(threads)
        rates.append(_rate(step, per_call, seconds / WINDOWS))
    ratios = [r / c for r, c in zip(rates, crafters)]
    return statistics.median(rates), statistics.median(crafters), statistics.median(ratios)


def envs_rows(quick: bool, record, progress) -> list[dict]:
    seconds = QUICK_SECONDS if quick else SECONDS
    set_threads(1)  # what the envs pick for a 32 x 32 x 16 world (core.jit.threads_for)
    progress("envs: Crafter, one env, 64x64 RGB")
    crafter = crafter_stepper()
    if crafter is None:
        progress("envs: crafter is not installed (pip install crafter==1.8.3): no ratios")
    # the vector shares its worlds out over the cores (the "on 2 cores"); Crafter and
    # the one env are one process on one core
    cores = min(VECTOR_CORES, os.cpu_count() or 1)
    cases = (("one env, 64x64 rgb", 1, 1, lambda: _single(("rgb",))),
             (f"vector of {VECTOR}, 64x64 rgb", VECTOR, cores, lambda: _vector(("rgb",))),
             (f"vector of {VECTOR}, voxels", VECTOR, cores, lambda: _vector(("voxels",))))
    rows = []
    for what, count, threads, make in cases:
        progress(f"envs: {what}")
        set_threads(threads)
        rate, crafter_rate, ratio = beside_crafter(make(), count, threads, crafter, seconds)
        rows.append(record(
            "envs", "32x32x16", TASK, threads, what=what, envs=count,
            steps_per_s=round(rate, 1),
            crafter_steps_per_s=round(crafter_rate, 1) if crafter_rate is not None else "missing",
            ratio_to_crafter=round(ratio, 1) if ratio is not None else None,
            windows=WINDOWS if crafter_rate is not None else 1,
            load_average=round(os.getloadavg()[0], 1)))  # the ratios' context: a busy host
    return rows

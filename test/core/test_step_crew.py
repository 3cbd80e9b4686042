"""The step's workers on helper threads (margolus.StepCrew): whichever thread steps a group,
whenever a helper joins, whichever worlds take turns and however many workers each step has, a
world's states are those of one thread."""

import os
import subprocess
import sys
import textwrap
import threading
import time

import pytest

from cellworld_ros.core import set_threads
from cellworld_ros.core.jit import max_threads, threads
from cellworld_ros.core.kernels import margolus
from worlds import ELEMENTS, make_sim, random_grid

pytestmark = pytest.mark.skipif(max_threads() < 2, reason="one numba thread: no helpers")

#: Long enough to end any of these runs; a run that has not ended by then hangs.
HANG_S = 120.0


def _hashes(sim, steps, pause_s=0.0):
    out = []
    for _ in range(steps):
        sim.step()
        out.append(sim.state_hash())
        if pause_s:
            time.sleep(pause_s)
    return out


def _one_thread(grid, table, steps, seed):
    before = threads()
    set_threads(1)
    try:
        return _hashes(make_sim(grid, table, seed=seed), steps)
    finally:
        set_threads(before)


def _in_time(function):
    """``function()`` on a thread of its own, failing the test if it has not ended in HANG_S
    (a helper that is never woken, or a caller waiting for a share that never ends)."""
    result, errors = [], []

    def run():
        set_threads(2)
        try:
            result.append(function())
        except BaseException as exc:  # noqa: BLE001 - raised again below
            errors.append(exc)
    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(HANG_S)
    assert not thread.is_alive(), "the step did not end: a helper was never woken or counted"
    if errors:
        raise errors[0]
    return result[0]


@pytest.fixture
def grids(table):
    return [random_grid((40, 24, 20), table, 0.35, seed) for seed in (3, 4)]


def test_helpers_that_fell_asleep_between_steps_still_join(table, grids):
    # 3 ms between steps: longer than a helper waits reading the cue, so it sleeps each time
    expected = _one_thread(grids[0], table, 40, seed=3)
    got = _in_time(lambda: _hashes(make_sim(grids[0], table, seed=3), 40, pause_s=0.003))
    assert got == expected
    crew = margolus._crew.made
    assert crew is not None and crew._threads, "no helper ever stepped"


def test_helpers_that_fall_asleep_as_the_step_is_handed_out(table, grids, monkeypatch):
    # a helper reads the cue once before sleeping: it nearly always sleeps just as a step comes
    monkeypatch.setattr(margolus, "SPIN_READS", 1)
    expected = _one_thread(grids[0], table, 60, seed=3)
    assert _in_time(lambda: _hashes(make_sim(grids[0], table, seed=3), 60)) == expected


def test_worlds_stepped_by_turns_keep_their_own_states(table, grids):
    expected = [_one_thread(grid, table, 50, seed=5) for grid in grids]

    def by_turns():
        sims = [make_sim(grid, table, seed=5) for grid in grids]
        out = [[], []]
        for _ in range(50):
            for sim, hashes in zip(sims, out):
                sim.step()
                hashes.append(sim.state_hash())
        return out
    assert _in_time(by_turns) == expected


def test_two_callers_at_once_each_step_their_own_world(table, grids):
    expected = [_one_thread(grid, table, 80, seed=9) for grid in grids]
    got = [None, None]

    def both():
        def one(i):
            set_threads(2)
            got[i] = _hashes(make_sim(grids[i], table, seed=9), 80)
        threads = [threading.Thread(target=one, args=(i,)) for i in (0, 1)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        return got
    assert _in_time(both) == expected


#: Steps one world with 1 to 4 workers by turns (4 numba threads: helpers hired and retired
#: between steps) and the same world on one thread; prints whether every state was the same.
_WORKER_COUNTS = textwrap.dedent("""
    import sys
    import numpy as np
    from cellworld_ros.core import load_element_table, set_threads
    from cellworld_ros.core.kernels import margolus
    sys.path.insert(0, sys.argv[2])
    from worlds import make_sim, random_grid
    table = load_element_table(sys.argv[1])
    grid = random_grid((40, 24, 20), table, 0.35, 6)
    counts = [4, 2, 3, 4, 1, 3, 2, 4] * 8
    sims = [make_sim(grid, table, seed=7) for _ in range(2)]
    same = True
    for workers in counts:
        set_threads(workers)
        sims[0].step()
        set_threads(1)
        sims[1].step()
        same = same and sims[0].state_hash() == sims[1].state_hash()
    helpers = len(margolus._crew.get()._threads)
    print(same, helpers)
""")


def test_steps_with_more_or_fewer_workers_by_turns_keep_one_threads_states(table):
    test_dir = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = subprocess.run([sys.executable, "-c", _WORKER_COUNTS, str(ELEMENTS), test_dir],
                         env={**os.environ, "NUMBA_NUM_THREADS": "4"}, capture_output=True,
                         text=True, timeout=HANG_S)
    assert out.returncode == 0, out.stderr[-2000:]
    same, helpers = out.stdout.split()
    assert same == "True"
    assert helpers == "3", "the last step had 4 workers: 3 helpers"

"""The step's workers on two threads (margolus.StepCrew): whichever thread steps a group, whenever
a helper joins, and whichever worlds take turns, a world's states are those of one thread."""

import threading
import time

import pytest

from cellworld_ros.core import set_threads
from cellworld_ros.core.kernels import margolus
from worlds import make_sim, random_grid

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
    set_threads(1)
    try:
        return _hashes(make_sim(grid, table, seed=seed), steps)
    finally:
        set_threads(2)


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
    assert margolus._crew is not None and margolus._crew._threads, "no helper ever stepped"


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

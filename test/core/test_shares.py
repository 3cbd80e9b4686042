"""core.shares: a kernel run on several threads at once, each item of work taken once, and
nothing still running once run_shares has returned or raised."""

import threading
import time

import numpy as np
import pytest

from cellworld_ros.core import shares
from cellworld_ros.core.jit import jit, max_threads

pytestmark = pytest.mark.skipif(max_threads() < 2, reason="needs two threads")


@jit
def _count_items(counter, seen, owner, me, work):
    """Take items until none is left; each costs about ``work`` multiply-adds."""
    while True:
        item = shares.take(counter)
        if item >= seen.size:
            return
        x = item
        for _ in range(work):
            x = (x * 6364136223846793005 + 1442695040888963407) & 0xFFFF
        seen[item] += 1
        owner[item] = (me << 20) | x  # x kept: the work is not optimised away


def test_every_item_is_taken_exactly_once_by_one_of_the_threads():
    # items of a few microseconds, tens of milliseconds in all: the pool's thread has started
    # well before the end, so both take items, and an item taken twice or not at all shows
    for _ in range(5):
        seen, owner = np.zeros(10_000, np.int64), np.zeros(10_000, np.int64)
        counter = shares.new_counter()

        def kernel():
            me = 1 if threading.current_thread() is threading.main_thread() else 2
            _count_items(counter, seen, owner, me, 2000)

        shares.run_shares(kernel, 2)
        assert (seen == 1).all()
        assert set(np.unique(owner >> 20)) == {1, 2}, "one thread took every item"


def test_the_calls_run_side_by_side():
    # each call waits at a barrier for the other: run one after the other, it would time out
    meet = threading.Barrier(2, timeout=10)
    threads = set()

    def kernel():
        threads.add(threading.get_ident())
        meet.wait()

    shares.run_shares(kernel, 2)
    assert len(threads) == 2


def test_a_helpers_error_reaches_the_caller():
    ended = []

    def kernel():
        if threading.current_thread() is not threading.main_thread():
            raise ValueError("a helper's share failed")
        time.sleep(0.2)  # the helper fails first; the calling thread's share still runs
        ended.append(True)

    with pytest.raises(ValueError, match="helper's share"):
        shares.run_shares(kernel, 2)
    assert ended == [True]


def test_the_calling_threads_error_waits_for_the_helper():
    ended = []

    def kernel():
        if threading.current_thread() is threading.main_thread():
            raise KeyboardInterrupt  # as Ctrl-C inside the caller's share
        time.sleep(0.2)
        ended.append(True)

    with pytest.raises(KeyboardInterrupt):
        shares.run_shares(kernel, 2)
    assert ended == [True], "run_shares raised while a helper still ran"


def test_one_share_runs_on_the_calling_thread():
    where = []
    shares.run_shares(lambda: where.append(threading.get_ident()), 1)
    assert where == [threading.get_ident()]

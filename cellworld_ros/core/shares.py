"""A jitted kernel run on several Python threads at once, in place of a numba parallel loop.

A parallel loop (``prange``) costs seconds of cold compile on top of its serial body (numba
lowers the loop into a function of its own and LLVM optimises the whole kernel again for it):
the camera's took 2.5 s of its 7. The kernels jit with ``nogil``, so plain threads run them
side by side: :func:`run_shares` calls ``kernel(*args)`` on the calling thread and on threads of
a pool kept for the process, and every call takes items of work from one counter
(:func:`take`) until none is left. A thread that starts late (a woken thread can take a
fraction of a millisecond on a busy host) takes fewer items instead of holding the others up;
which thread does an item never changes what it writes.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor, wait
from typing import Generic, TypeVar

import numpy as np

from .jit import jit_inline, max_threads
from .kernels.words import fetch_add

T = TypeVar("T")


class PerProcess(Generic[T]):
    """One ``make()`` per process, made at its first :meth:`get` (under a lock) and forgotten
    in a forked child, which has none of its parent's threads: for what holds threads (this
    module's pool, the step's crew)."""

    def __init__(self, make: Callable[[], T]) -> None:
        self._make = make
        self._forget()
        os.register_at_fork(after_in_child=self._forget)

    def _forget(self) -> None:
        self.made: T | None = None  # (None until the first get)
        self._lock = threading.Lock()

    def get(self) -> T:
        with self._lock:
            if self.made is None:
                self.made = self._make()
            return self.made


_pool = PerProcess(lambda: ThreadPoolExecutor(max(1, max_threads() - 1), "cellworld_share"))


def new_counter() -> np.ndarray:
    """The counter :func:`take` reads, zero: the kernel's argument, new for each run."""
    return np.zeros(1, np.int64)


@jit_inline
def take(counter) -> int:
    """The next item of work (0, 1, 2, ... across every thread of a run)."""
    return fetch_add(counter, 0)


def run_shares(kernel: Callable[..., None], shares: int, *args) -> None:
    """``kernel(*args)`` on ``shares`` threads at once (at most
    :func:`~cellworld_ros.core.jit.max_threads`; the calling thread is one), the kernel taking
    its work with :func:`take` from a counter among ``args``. Returns, or raises (the first
    error; an interrupt included), only once every call has ended, so that nothing still writes
    into the arrays afterwards."""
    shares = max(1, min(int(shares), max_threads()))
    if shares == 1:
        kernel(*args)
        return
    pool = _pool.get()
    futures: list[Future] = []
    failure: BaseException | None = None
    try:
        for _ in range(shares - 1):
            try:
                futures.append(pool.submit(kernel, *args))
            except RuntimeError:  # the interpreter is shutting down: no new pool work
                break
        kernel(*args)
    except BaseException as exc:  # noqa: BLE001 - raised again below, once the others ended
        failure = exc
    while True:
        try:
            wait(futures)
            break
        except BaseException as exc:  # noqa: BLE001 - an interrupt while the others still write
            failure = failure or exc
    for future in futures:
        if failure is None and future.exception() is not None:
            failure = future.exception()
    if failure is not None:
        raise failure

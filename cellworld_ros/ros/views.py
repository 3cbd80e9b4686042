"""The node's views of its world (clouds, markers, camera images): built off the executor.

:class:`ViewThread` runs each view's build-and-publish job on one worker thread, so that
services are answered and steps taken meanwhile (numba's OpenMP layer allows two parallel
kernels at once). A view whose previous job is still running is skipped, never queued; a view
whose job raises is stopped (see :mod:`faults`). :class:`MarkerCap` is the marker size policy.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor

import numpy as np

from ..core import World, set_threads
from . import priority
from .faults import Faults


def _view_thread_start(threads: int) -> None:
    priority.lower()
    if threads:
        set_threads(threads)


class ViewThread:
    def __init__(self, faults: Faults, alive: Callable[[], bool], threads: int = 0) -> None:
        """``threads``: the parallel kernels' threads on the view thread (0: numba's default)."""
        self._faults = faults
        self._alive = alive  # false while shutting down: a failed publish is no fault then
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="cellworld_views",
                                        initializer=_view_thread_start, initargs=(threads,))
        self._jobs: dict[str, Future] = {}

    def may_run(self, view: str) -> bool:
        """Whether ``view`` may start a job now: not stopped by a fault, not still busy."""
        running = self._jobs.get(view)
        return view not in self._faults and (running is None or running.done())

    def run(self, view: str, job: Callable[[], None], here: bool = False) -> None:
        """Run ``job`` for ``view`` on the view thread (``here``: now, on the caller's)."""
        if here:
            self._guarded(view, job)
        else:
            self._jobs[view] = self._pool.submit(self._guarded, view, job)

    def _guarded(self, view: str, job: Callable[[], None]) -> None:
        try:
            job()
        except Exception as exc:  # noqa: BLE001 - a view's fault stops that view only
            if self._alive():
                self._faults.report(view, exc)

    def shutdown(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


class WorldCopy:
    """One reusable copy of the served world for view jobs: a job refreshes it under the
    world's lock, then builds from it while the world steps on. One grid's worth of memory
    however many views there are, and no allocation per frame (a 512³ grid is 134 MB)."""

    def __init__(self) -> None:
        self._grid: np.ndarray | None = None
        self._lock = threading.Lock()
        self.version = -1  # the served world's version at the last take

    def take(self, served) -> World:
        """The served world now; valid until the next ``take`` (view jobs run one at a time)."""
        with self._lock, served.lock:
            state = served.state
            if self._grid is None or self._grid.shape != state.grid.shape:
                self._grid = np.empty_like(state.grid)
            np.copyto(self._grid, state.grid)
            self.version = served.version
            return World(self._grid, state.voxel_size, state.origin, state.seed, state.step,
                         state.offsets, state.ledger.copy())


class MarkerCap:
    """Markers above ``markers_max_voxels`` (0: always): one DELETEALL, one warning, then
    nothing until the world is small enough again."""

    def __init__(self) -> None:
        self.over = False

    def decide(self, total: int, cap: int) -> str:
        """``publish`` the markers, ``delete`` them all (with the warning), or ``skip``."""
        if cap and total <= cap:
            self.over = False
            return "publish"
        if self.over:
            return "skip"
        self.over = True
        return "delete"

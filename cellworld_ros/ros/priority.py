"""Thread priorities: where the node's views and its stepping want the same cores, stepping
wins. Views (clouds, markers, cameras, the live view's sending) run nicer than the node, so
the kernel's threads keep about nine tenths of contended cores and views use what is left;
on idle cores nothing changes. Linux only (a thread id is a process id to ``setpriority``);
elsewhere every thread keeps the node's priority.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

#: How much nicer than the node a view thread runs.
VIEW_NICENESS = 10
_TASKS = Path("/proc/self/task")
T = TypeVar("T")


def lower(thread_id: int | None = None) -> None:
    """Make a thread (default: the calling one) nicer by VIEW_NICENESS; threads it starts
    later (OpenMP's, for one) inherit that."""
    thread_id = threading.get_native_id() if thread_id is None else thread_id
    try:
        nice = os.getpriority(os.PRIO_PROCESS, thread_id)
        os.setpriority(os.PRIO_PROCESS, thread_id, min(19, nice + VIEW_NICENESS))
    except (AttributeError, OSError):  # not Linux, or the thread is gone
        pass


def lower_threads_started_by(start: Callable[[], T]) -> T:
    """Call ``start()`` and lower every thread of this process that appeared meanwhile (a
    library's own worker threads); its result."""
    before = _thread_ids()
    result = start()
    for thread_id in _thread_ids() - before:
        lower(thread_id)
    return result


def _thread_ids() -> set[int]:
    try:
        return {int(p.name) for p in _TASKS.iterdir()}
    except OSError:
        return set()

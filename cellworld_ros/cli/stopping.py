"""Waiting on the main thread for a stop that a signal may bring."""

from __future__ import annotations

import threading
import time


def sleep_unless(stop: threading.Event, seconds: float | None = None) -> bool:
    """Sleep ``seconds`` (None: until ``stop``), less once ``stop`` is set; whether it is set.

    Not ``stop.wait()`` on the main thread: Ctrl-C's KeyboardInterrupt raised inside it can
    leave its lock released twice ("release unlocked lock", a traceback instead of a clean
    end), and a SIGTERM handler that sets ``stop`` runs on this thread and would wait for the
    lock this thread holds there. ``time.sleep`` takes both signals cleanly."""
    end = None if seconds is None else time.monotonic() + seconds
    while not stop.is_set():
        left = 0.05 if end is None else end - time.monotonic()
        if left <= 0:
            break
        time.sleep(min(0.05, left))
    return stop.is_set()

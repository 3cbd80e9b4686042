"""Views run nicer than the node's stepping (Linux thread priorities)."""

import os
import threading

import pytest

from cellworld_ros.ros import priority
from cellworld_ros.ros.faults import Faults
from cellworld_ros.ros.views import ViewThread

pytestmark = pytest.mark.skipif(not hasattr(os, "setpriority"), reason="Linux thread priorities")


def _nice() -> int:
    return os.getpriority(os.PRIO_PROCESS, threading.get_native_id())


def _expected() -> int:
    return min(19, _nice() + priority.VIEW_NICENESS)


def test_view_jobs_run_nicer_than_the_thread_that_started_them():
    seen, before = [], _nice()
    views = ViewThread(Faults(lambda message: None), alive=lambda: True)
    views.run("probe", lambda: seen.append(_nice()))
    views.shutdown()
    assert seen == [min(19, before + priority.VIEW_NICENESS)]
    assert _nice() == before  # the caller keeps its priority


def test_threads_a_library_starts_are_lowered_and_others_are_not():
    started, release = threading.Event(), threading.Event()
    seen = []

    def worker():
        seen.append(_nice())
        started.set()
        release.wait(10)
        seen.append(_nice())

    def start_library():
        thread = threading.Thread(target=worker)
        thread.start()
        started.wait(10)
        return thread

    thread = priority.lower_threads_started_by(start_library)
    release.set()
    thread.join(10)
    assert seen == [_nice(), _expected()]

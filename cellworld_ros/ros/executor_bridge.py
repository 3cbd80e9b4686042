"""Work from foreign threads, run on the node's executor.

The Foxglove SDK calls back on threads of its own; the world, the parameters and the node's
service callbacks belong to the executor's thread. A callback posts a function here (a
thread-safe queue), re-arms a timer that sleeps (cancelled) while there is nothing to do, and,
where it needs a reply, waits on a future; the timer's callback, run by the executor between
two of the node's other callbacks, drains the queue. A timer rather than a guard condition:
the events executor (the ``executor`` parameter) supports no guard conditions.
"""

from __future__ import annotations

import queue
from concurrent.futures import Future
from typing import Any, Callable

from rclpy.clock import Clock
from rclpy.node import Node


#: How soon the executor picks up posted work.
WAKE_PERIOD_S = 0.0005


class ExecutorClosed(RuntimeError):
    """The node is shutting down: the posted work will not run."""


class ExecutorBridge:
    def __init__(self, node: Node, clock: Clock | None = None) -> None:
        self._queue: queue.SimpleQueue[tuple[Callable[[], Any], Future]] = queue.SimpleQueue()
        self._closed = False
        self._node = node
        self._timer = node.create_timer(WAKE_PERIOD_S, self._drain, clock=clock)
        self._timer.cancel()
        self._logger = node.get_logger()

    def post(self, fn: Callable[[], Any]) -> Future:
        """Run ``fn`` on the executor; its result (or exception) arrives in the future."""
        future: Future = Future()
        if self._closed:
            future.set_exception(ExecutorClosed("the node is shutting down"))
            return future
        self._queue.put((fn, future))
        self._timer.reset()
        executor = self._node.executor
        if hasattr(executor, "wake"):  # a Python executor waits on a wait set built before
            executor.wake()
        return future

    def run(self, fn: Callable[[], Any]) -> None:
        """Run ``fn`` on the executor, nobody waiting: an exception is logged."""
        def logged() -> None:
            try:
                fn()
            except Exception as exc:  # noqa: BLE001 - logged, the node runs on
                self._logger.error(f"{getattr(fn, '__name__', 'work')} failed: {exc!r}")
        self.post(logged)

    def call(self, fn: Callable[[], Any], timeout: float) -> Any:
        """Run ``fn`` on the executor and wait for its result (re-raising its exception)."""
        return self.post(fn).result(timeout)

    def _drain(self) -> None:
        self._timer.cancel()  # before draining: work posted from now on re-arms it
        while True:
            try:
                fn, future = self._queue.get_nowait()
            except queue.Empty:
                return
            if not future.set_running_or_notify_cancel():
                continue
            try:
                future.set_result(fn())
            except Exception as exc:  # noqa: BLE001 - handed to the waiting thread
                future.set_exception(exc)

    def close(self) -> None:
        """Refuse new work and fail what is still queued (no waiter hangs at shutdown)."""
        self._closed = True
        while True:
            try:
                _, future = self._queue.get_nowait()
            except queue.Empty:
                return
            if future.set_running_or_notify_cancel():
                future.set_exception(ExecutorClosed("the node is shutting down"))

"""The step kernel, loaded on a thread of its own while the node already serves its world.

Compiling the kernel is most of a first start (a minute or two on two cores; later starts
load it from numba's cache in about a second). The node publishes its world and answers
services first and steps once the kernel is in: a user sees the world at once. A call that
needs the kernel before then (``~/step_simulation``) waits for it: numba compiles a kernel
once, whoever asks.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from ..core import ElementTable, Simulation, World, threading_layer


class KernelLoader:
    def __init__(self, world: World, table: ElementTable,
                 done: Callable[[float, str, Exception | None], None]) -> None:
        """``done(seconds, threading_layer, error)`` is called on the loader's thread when
        the kernel is in (``error`` None), or could not be loaded; ``ready`` is set first."""
        # a tiny world of the same cells: compiling is the cost
        self._probe = World.fresh(world.grid[:4, :4, :4].copy(), table.size)
        self._table, self._done = table, done
        self.ready = threading.Event()
        self._thread = threading.Thread(target=self._load, name="cellworld_kernel", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def _load(self) -> None:
        start = time.perf_counter()
        try:
            Simulation(self._probe, self._table).step(1)
        except Exception as exc:  # noqa: BLE001 - reported by the node as a stepping fault
            self.ready.set()  # done trying: a step from now on raises, and is a fault again
            self._done(time.perf_counter() - start, "", exc)
            return
        self.ready.set()
        self._done(time.perf_counter() - start, threading_layer(), None)

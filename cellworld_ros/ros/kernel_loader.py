"""The kernels, loaded on a thread of its own while the node already serves its world.

Compiling the kernels is most of a first start (about 25 s on two cores; later starts load them
from numba's cache in about a second, and after ``./dev setup`` the cache is warm). Two worker
processes compile them side by side (:mod:`..tools.precompile`), started as soon as the node
has its world; this thread then loads each part from the cache as its worker is done with it.
The node publishes its world and answers services first and steps once the kernels a step runs
are in: a user sees the world at once. A call that needs a kernel before then
(``~/step_simulation``) waits for it. After those the loader loads what the node uses next (the
cloud, the camera, ...), at a lower priority than stepping, and so do the workers.

A stop may come at any moment of a compile: the node then kills the workers and ends the
process without waiting for this thread (node.main says why).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from ..core import ElementTable, World, threading_layer
from ..tools.precompile import STEPPING, compile_parts, probe_grid, start_workers
from . import priority


class KernelLoader:
    def __init__(self, world: World, table: ElementTable,
                 done: Callable[[float, str, Exception | None], None],
                 rest_done: Callable[[float, list[str]], None] | None = None) -> None:
        """``done(seconds, threading_layer, error)`` is called on the loader's thread when
        the kernels a step runs are in (the step kernel, and the agents' step where the table
        has agents: else the first step would compile it on the executor's thread, which
        answers no service meanwhile), or could not be loaded (``error``: the first failure);
        ``ready`` is set first.
        ``rest_done(seconds, failures)`` when the other kernels are in as well (``failures``:
        a line per part that failed, which the node compiles again when it needs it)."""
        self._grid = probe_grid(world.grid)  # a corner: its type is what counts
        self._table, self._done, self._rest_done = table, done, rest_done
        self.ready = threading.Event()
        self._loaded: set[str] = set()  # the parts run here
        self._thread = threading.Thread(target=self._load, name="cellworld_kernel", daemon=True)
        # compiling starts now, in processes of their own, while the node sets up
        self._workers = start_workers(self._grid, table, lower_after_stepping=True)

    def start(self) -> None:
        """Load the kernels as the workers have them (on a thread of the loader's)."""
        self._thread.start()

    def loaded(self, name: str) -> bool:
        """Whether this loader has run part ``name`` (loaded, or failed: then it compiles
        again where it is used, which reports the fault)."""
        return name in self._loaded

    def wait(self, name: str) -> None:
        """Until the workers have part ``name`` in the cache (at once without workers): what
        the node runs before the loader starts then loads instead of compiling a third time
        beside them."""
        if self._workers is not None:
            self._workers.wait(name)

    def stop(self) -> None:
        """Kill the workers (a stop of the node: what they finished stays in the cache)."""
        if self._workers is not None:
            self._workers.stop()

    def busy(self) -> bool:
        """Whether the loader is still compiling."""
        return self._thread.is_alive()

    def _load(self) -> None:
        start = time.perf_counter()
        failures = []
        stepping_error: Exception | None = None
        for name, _, error in compile_parts(self._grid, self._table, self._workers):
            self._loaded.add(name)
            if name in STEPPING:
                stepping_error = stepping_error or error
                if name != STEPPING[-1]:
                    continue
                self.ready.set()  # done trying: after a failure a step raises, a fault again
                self._done(time.perf_counter() - start,
                           "" if stepping_error else threading_layer(), stepping_error)
                # the rest may take the cores stepping does not use, no more
                priority.lower()
                start = time.perf_counter()
            elif error is not None:
                failures.append(f"{name}: {type(error).__name__}: {error}")
        if self._rest_done is not None:
            self._rest_done(time.perf_counter() - start, failures)

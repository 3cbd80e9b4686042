"""numba configuration shared by every kernel.

Imported before numba itself anywhere in the package, so that the threading layer and the cache
directory are fixed before numba reads its configuration:

- the OpenMP layer is named explicitly: numba's fallback (workqueue) aborts the process when two
  threads enter parallel code at once, and a layer that is named but cannot load fails loudly;
- compiled kernels are cached (the cold JIT is what a user waits for at start-up);
- no fastmath: bit-identical worlds matter more than speed.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

os.environ.setdefault("NUMBA_THREADING_LAYER", "omp")
if "NUMBA_CACHE_DIR" not in os.environ:
    # A checkout keeps its cache beside the code (ignored by git); an install uses the user cache.
    _checkout = Path(__file__).resolve().parents[2]
    _cache = _checkout / ".numba_cache" if (_checkout / "package.xml").exists() else (
        Path.home() / ".cache" / "cellworld_ros" / "numba")
    os.environ["NUMBA_CACHE_DIR"] = str(_cache)

import numba  # noqa: E402

#: Decorator preset for serial helpers and kernels.
jit = numba.njit(cache=True, nogil=True, error_model="numpy")
#: Decorator preset for the one parallel entry point of each kernel family.
jit_parallel = numba.njit(cache=True, nogil=True, parallel=True, error_model="numpy")
#: Small helpers inlined into their callers.
jit_inline = numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")


def set_threads(count: int) -> None:
    """Use ``count`` threads for parallel kernels called from this thread (numba keeps the
    count per calling thread; at most the number numba started with)."""
    numba.set_num_threads(max(1, min(int(count), numba.config.NUMBA_NUM_THREADS)))


def threads() -> int:
    """The number of threads parallel kernels called from this thread use."""
    return numba.get_num_threads()


def threading_layer() -> str:
    """The threading layer numba loaded (valid after the first parallel call)."""
    return numba.threading_layer()


#: Below this many cells a parallel pass over a grid runs on the calling thread alone: waking the
#: pool's other threads costs milliseconds where idle vCPUs are descheduled (a 2-core VM packed a
#: 1 M-voxel cloud in 5 ms on one thread and 11.7 ms on two), more than the pass itself.
PARALLEL_MIN_CELLS = 4_000_000


@contextmanager
def threads_for(cells: int) -> Iterator[None]:
    """Within the block, parallel kernels called from this thread use one thread for a grid of
    fewer than :data:`PARALLEL_MIN_CELLS` cells (numba's thread count is per calling thread,
    so a stepping thread beside it keeps its own)."""
    before = numba.get_num_threads()
    if cells < PARALLEL_MIN_CELLS:
        numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)

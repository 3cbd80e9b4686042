"""numba configuration shared by every kernel.

Imported before numba itself anywhere in the package, so that the threading layer and the cache
directory are fixed before numba reads its configuration:

- the OpenMP layer is named explicitly: numba's fallback (workqueue) aborts the process when two
  threads enter parallel code at once, and a layer that is named but cannot load fails loudly;
- compiled kernels are cached (the cold JIT is what a user waits for at start-up) in a folder
  keyed on a hash of the package's Python sources (:func:`kernel_cache_dir`);
- no fastmath: bit-identical worlds matter more than speed;
- helpers are inlined by LLVM (``forceinline``: the ``alwaysinline`` attribute), not by numba
  (``inline="always"``, which copies a callee's IR into every caller and types it again there,
  and into the parallel loop's body twice): the step kernel's cold compile took 105 s and the
  camera's 51 s that way on two cores. As separate functions LLVM must also see no reference
  counts (``_nrt=False``): with numba's increments and decrements of every array argument (the
  kernel tables hold eleven) around each call, a storm step took twice the time. Plain separate
  functions compile fast but LLVM keeps the larger ones as calls: four times the time.
  docs/performance.md ("Start-up") has the figures.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parents[1]
#: Cache folders of other sources not used for this long are removed (see _prune).
STALE_CACHE_S = 3 * 24 * 3600


def source_hash(package: Path = _PACKAGE) -> str:
    """A digest of every Python source of the package (names and contents).

    numba's own cache index checks only each file's time stamp and size, so it misses a change
    to a jitted function that a kernel of another file calls (the caller's cached machine code
    still holds the old callee): a folder per digest never mixes two versions of the sources."""
    digest = hashlib.blake2b(digest_size=8)
    for path in sorted(package.rglob("*.py")):
        digest.update(path.relative_to(package).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def default_cache_base() -> Path:
    """Where the hash-keyed folders live: beside the code in a checkout (ignored by git), the
    user's cache folder for an install."""
    checkout = _PACKAGE.parent
    if (checkout / "package.xml").exists() and (checkout / "setup.py").exists():
        return checkout / ".numba_cache"
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "cellworld_ros" / "numba"


def _writable(folder: Path) -> str | None:
    """None if numba can write cache files into ``folder`` (made if missing), else why not."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        return exc.strerror or str(exc)
    return None


def _prune(base: Path, keep: Path) -> None:
    """Remove the folders of other source hashes under ``base`` unused for STALE_CACHE_S (a
    folder's time is refreshed by each process that uses it). One in use is never that old."""
    now = time.time()
    try:
        folders = [p for p in base.iterdir() if p.is_dir() and p != keep and len(p.name) == 16]
    except OSError:
        return
    for folder in folders:
        try:
            if now - folder.stat().st_mtime > STALE_CACHE_S:
                shutil.rmtree(folder, ignore_errors=True)
        except OSError:
            pass


def kernel_cache_dir() -> Path | None:
    """The folder numba caches compiled kernels in, set as NUMBA_CACHE_DIR before numba loads.

    An explicit NUMBA_CACHE_DIR wins (used as it is, e.g. an empty folder to time a cold
    start); else ``<base>/<source_hash()>`` (:func:`default_cache_base`), and folders of older
    sources are pruned. A folder that cannot be written falls back to one in the temporary
    folder, and then to no cache at all, with one warning on stderr (not a Python warning: a
    cache is an optimisation, and under ``-W error`` a warning at import would stop the
    program). None: kernels are not cached."""
    given = os.environ.get("NUMBA_CACHE_DIR")
    key = source_hash()
    wanted = Path(given) if given else default_cache_base() / key
    why = _writable(wanted)
    if why is None:
        if not given:
            try:
                os.utime(wanted)  # in use: not pruned
            except OSError:
                pass
            _prune(wanted.parent, wanted)
        return wanted
    fallback = Path(tempfile.gettempdir()) / f"cellworld_ros-numba-{os.getuid()}" / key
    if _writable(fallback) is None:
        print(f"cellworld_ros: kernel cache folder {wanted} is not writable ({why}); caching "
              f"in {fallback} instead", file=sys.stderr)
        return fallback
    print(f"cellworld_ros: kernel cache folder {wanted} is not writable ({why}), nor is "
          f"{fallback}: kernels are compiled afresh in every process", file=sys.stderr)
    return None


os.environ.setdefault("NUMBA_THREADING_LAYER", "omp")
#: The folder kernels are cached in (None: not cached).
CACHE_DIR = kernel_cache_dir()
if CACHE_DIR is not None:
    os.environ["NUMBA_CACHE_DIR"] = str(CACHE_DIR)
_CACHE = CACHE_DIR is not None

import numba  # noqa: E402
from numba.core import errors, types  # noqa: E402
from numba.core import config as numba_config  # noqa: E402
from numba.core.compiler_lock import global_compiler_lock  # noqa: E402
from numba.core.registry import CPUDispatcher  # noqa: E402
from numba.np.ufunc import parallel as _parallel  # noqa: E402


class _PlainArguments(CPUDispatcher):
    """A jitted function that compiles once for the plain types of its arguments when other
    jitted code calls it with constants. numba's own dispatcher compiles a version per literal
    value (``_turn(.., 0)`` and ``_turn(.., c)`` were two compiles, ``_shift_body`` had four):
    the step kernel compiled 16 such extra versions and the agents' step 8. LLVM inlines the
    helpers and propagates the constants anyway. A helper that cannot be typed without the
    literal (an index into a tuple of mixed types) still gets its literal version."""

    def get_call_template(self, args, kws):
        plain = tuple(types.unliteral(a) for a in args)
        plain_kws = {k: types.unliteral(v) for k, v in kws.items()}
        if plain != tuple(args) or plain_kws != kws:
            try:
                return super().get_call_template(plain, plain_kws)
            except errors.TypingError:
                pass  # it needs the literal: compiled for it below
        return super().get_call_template(args, kws)


class _AtLevel(_PlainArguments):
    """A :class:`_PlainArguments` whose compiles run LLVM's optimisation passes at
    ``llvm_opt`` instead of numba's level (NUMBA_OPT, 3 unless set). numba reads its level each
    time it builds a pass manager, so the level is set for this function's compiles alone,
    under numba's compiler lock (its callees compiled meanwhile get the same level)."""

    llvm_opt = 3

    def compile(self, sig):
        with global_compiler_lock:
            before = numba_config.OPT
            numba_config.OPT = numba_config._OptLevel(self.llvm_opt)
            try:
                return super().compile(sig)
            finally:
                numba_config.OPT = before


def _njit(llvm_opt: int | None = None, **options):
    """numba.njit with ``options``, cached where the cache folder is writable, through
    :class:`_PlainArguments` (:class:`_AtLevel` with ``llvm_opt``)."""
    options = {"nopython": True, "boundscheck": None, "nogil": True, "error_model": "numpy",
               **options}
    kind = _PlainArguments
    if llvm_opt is not None:
        kind = type(f"_AtLevel{llvm_opt}", (_AtLevel,), {"llvm_opt": llvm_opt})

    def decorate(function):
        dispatcher = kind(py_func=function, locals={}, targetoptions=options)
        if _CACHE:
            dispatcher.enable_caching()
        return dispatcher
    return decorate


#: Decorator preset for serial helpers and kernels.
jit = _njit()
#: Decorator preset for the one parallel entry point of each kernel family.
jit_parallel = _njit(parallel=True)
#: LLVM's optimisation level for the automaton's step kernels (numba's is 3). Alternated runs
#: on two cores: the step kernel compiled in 9.5 s at 1 against 13.5-14 s at 3, and a storm
#: step ran as fast or a few per cent faster (its branches gain nothing from O3's extra
#: passes); the camera, whose compile hardly changes with the level, ran 5-30 % slower below 3
#: and keeps it. (The target machine, made when the first dispatcher is, keeps numba's level.)
STEP_OPT = 1
#: Decorator preset for the step kernels (:data:`STEP_OPT`).
jit_step = _njit(llvm_opt=STEP_OPT)
#: And for the batch's step of many worlds (parallel over the worlds).
jit_step_parallel = _njit(llvm_opt=STEP_OPT, parallel=True)
#: Small helpers inlined into their callers, by LLVM (see the module's doc). They take no
#: reference counts (``_nrt=False``), so they must not allocate: no arrays, lists or strings.
jit_inline = _njit(forceinline=True, _nrt=False)


def set_threads(count: int) -> None:
    """Use ``count`` threads for parallel kernels called from this thread (numba keeps the
    count per calling thread; at most the number numba started with)."""
    numba.set_num_threads(max(1, min(int(count), max_threads())))


def max_threads() -> int:
    """The most threads parallel kernels can use (numba's pool, fixed at its start)."""
    return numba.config.NUMBA_NUM_THREADS


def threads() -> int:
    """The number of threads parallel kernels called from this thread use."""
    # once numba's threads are up, its own C getter without numba.get_num_threads' two locks
    # (an env's step asks four times; 1 us each); before that, or should numba's private
    # names change, numba.get_num_threads
    if getattr(_parallel, "_is_initialized", False):
        count = _parallel._get_num_threads()
        if count > 0:
            return count
    return numba.get_num_threads()


def threading_layer() -> str:
    """The threading layer numba loads for parallel kernels (loaded now if none ran yet: the
    step kernel is not one)."""
    try:
        from numba.np.ufunc import parallel
        parallel._launch_threads()  # what numba's first parallel call does; once
        return numba.threading_layer()
    except Exception as exc:  # noqa: BLE001 - a private entry point: say so, do not fail
        return f"unknown ({type(exc).__name__}: {exc})"


#: Below this many cells a parallel pass over a grid runs on the calling thread alone: waking the
#: pool's other threads costs milliseconds where idle vCPUs are descheduled (a 2-core VM packed a
#: 1 M-voxel cloud in 5 ms on one thread and 11.7 ms on two), more than the pass itself.
PARALLEL_MIN_CELLS = 4_000_000


class threads_for:  # noqa: N801 - used as a function, like contextlib.suppress
    """Within the block, parallel kernels called from this thread use one thread for a grid of
    fewer than :data:`PARALLEL_MIN_CELLS` cells (numba's thread count is per calling thread,
    so a stepping thread beside it keeps its own). A class, not a generator: an env's step
    enters it twice, and contextlib's wrapping cost more than the check."""

    __slots__ = ("_before", "_cells", "_entered")

    def __init__(self, cells: int) -> None:
        self._cells = cells
        self._before = 0  # the count to restore on exit; 0: none was changed
        self._entered = False

    def __enter__(self) -> None:
        if self._entered:  # as a generator's context manager: one use at a time
            msg = "threads_for is entered already: make one per block"
            raise RuntimeError(msg)
        self._entered = True
        # set only where it changes: numba.set_num_threads costs microseconds even when it
        # changes nothing, and a small world's step is tens of them
        if self._cells < PARALLEL_MIN_CELLS:
            before = threads()
            if before != 1:
                numba.set_num_threads(1)
                self._before = before

    def __exit__(self, *exc: object) -> None:
        self._entered = False
        if self._before:
            numba.set_num_threads(self._before)
            self._before = 0

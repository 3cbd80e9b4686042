"""What keeps the kernels' first compile short (docs/performance.md, "Start-up"): a jitted
helper compiles once for plain argument types, however many constants its callers pass; the
parts of a start compile in worker processes that end when their parent does; a cache that holds
every part starts no workers."""

import os
import pickle
import subprocess
import sys
import time

import numpy as np
import pytest
from numba.core import config as numba_config
from numba.extending import intrinsic

from cellworld_ros.core import load_element_table
from cellworld_ros.core import jit as presets
from cellworld_ros.ros.paths import config_dir
from cellworld_ros.tools import precompile
from processes import alive


def _uncached(function):
    """A dispatcher of the presets' class, compiled afresh in every run (a cached caller would
    load without compiling its helpers, and the test would see nothing)."""
    return presets._PlainArguments(py_func=function, locals={},
                                   targetoptions={"nopython": True, "nogil": True})


@_uncached
def _add(x, k):
    return x + k


@_uncached
def _calls_with_constants(x):
    return _add(x, 0) + _add(x, 1) + _add(x, -1) + _add(x, x)


@_uncached
def _pick(pair, i):
    return pair[i]


@_uncached
def _mixed_tuple(x):
    pair = (x, 1.5)  # an int and a float: only a constant index can be typed
    return _pick(pair, 0) + _pick(pair, 1)


def test_a_helper_called_with_constants_compiles_once():
    assert _calls_with_constants(5) == 5 + 6 + 4 + 10
    assert len(_add.signatures) == 1, _add.signatures


def test_a_helper_that_needs_the_constant_still_gets_it():
    assert _mixed_tuple(2) == 3.5


_levels_seen = []


@intrinsic
def _record_level(typingctx, x):
    """The identity, noting numba's optimisation level when a caller is compiled."""
    _levels_seen.append(int(numba_config.OPT))

    def codegen(context, builder, signature, args):
        return args[0]
    return x(x), codegen


def test_a_step_kernel_compiles_at_its_own_level_and_leaves_numbas_as_it_was():
    at_level = type("_AtTestLevel", (presets._AtLevel,), {"llvm_opt": presets.STEP_OPT})
    before = numba_config.OPT

    def twice(x):
        return _record_level(x) * 2

    kernel = at_level(py_func=twice, locals={}, targetoptions={"nopython": True})
    assert presets.STEP_OPT != int(before)  # else the test could not tell the two apart
    assert kernel(21) == 42
    assert _levels_seen == [presets.STEP_OPT]
    assert numba_config.OPT is before
    plain = presets._PlainArguments(py_func=twice, locals={}, targetoptions={"nopython": True})
    assert plain(1.5) == 3.0  # another type: the intrinsic is typed (and noted) again
    assert _levels_seen == [presets.STEP_OPT, int(before)]


#: Starts the workers on an empty cache, prints their process ids and ends at once (os._exit:
#: no chance to stop them). A process that outlives it keeps the workers' output pipes open,
#: so that a worker is not ended by a broken pipe at its first report instead.
_PARENT = """
import os, subprocess
import numpy as np
from cellworld_ros.core import load_element_table
from cellworld_ros.ros.paths import config_dir
from cellworld_ros.tools import precompile
table = load_element_table(config_dir() / "elements.yaml")
workers = precompile.start_workers(np.zeros((8, 8, 8), np.uint8), table)
keeper = subprocess.Popen(["sleep", "60"], stdout=subprocess.DEVNULL,
                          pass_fds=[p.stdout.fileno() for p in workers._processes])
print(keeper.pid, *(p.pid for p in workers._processes), flush=True)
os._exit(0)
"""


def test_the_workers_end_when_their_parent_is_gone(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    # (the workers write to the parent's stderr: reading only its stdout's first line, the
    # test does not wait for them to end)
    parent = subprocess.Popen([sys.executable, "-c", _PARENT], env=env, text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    keeper, *pids = (int(p) for p in parent.stdout.readline().split())
    parent.wait(timeout=60)
    assert len(pids) == len(precompile.WORKERS)
    try:
        deadline = time.time() + 5.0  # a compile takes tens of seconds; the check 0.2 s
        while any(alive(p) for p in pids) and time.time() < deadline:
            time.sleep(0.05)
        left = [p for p in pids if alive(p)]
        for pid in left:
            os.kill(pid, 9)
        assert not left, "a worker went on compiling after its parent was gone"
    finally:
        os.kill(keeper, 9)


@pytest.fixture
def table():
    return load_element_table(config_dir() / "elements.yaml")


def test_a_complete_run_marks_the_cache_and_the_next_start_needs_no_workers(
        monkeypatch, tmp_path, table):
    monkeypatch.setattr(precompile, "CACHE_DIR", tmp_path)
    monkeypatch.setattr(precompile, "PARTS", (("one", lambda grid, table: None),
                                              ("two", lambda grid, table: None)))
    grid = np.zeros((8, 8, 8), np.uint8)
    assert not precompile._complete_mark().exists()
    assert [name for name, _, error in precompile.compile_parts(grid, table)
            if error is None] == ["one", "two"]
    assert precompile._complete_mark().exists()
    workers = precompile.start_workers(grid, table)
    if workers is not None:
        workers.stop()
    assert workers is None


def test_a_failed_part_leaves_no_mark(monkeypatch, tmp_path, table):
    def fails(grid, table):
        raise RuntimeError("no")
    monkeypatch.setattr(precompile, "CACHE_DIR", tmp_path)
    monkeypatch.setattr(precompile, "PARTS", (("one", lambda grid, table: None),
                                              ("two", fails)))
    errors = [error for _, _, error in precompile.compile_parts(np.zeros((8, 8, 8), np.uint8),
                                                                 table)]
    assert errors[0] is None and isinstance(errors[1], RuntimeError)
    assert not precompile._complete_mark().exists()


def test_a_worker_whose_parent_stopped_listening_ends_without_a_traceback(tmp_path, table):
    # a node that ends at once (a stop before it is ready) closes its end of the workers'
    # pipes: a worker that then reports a part must end quietly, not print a BrokenPipeError
    # on the user's terminal
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    probe = np.zeros((4, 4, 4), np.uint8)
    payload = pickle.dumps((probe, table, precompile._read_only(table), os.getpid()))
    worker = subprocess.Popen([sys.executable, "-m", "cellworld_ros.tools.precompile",
                               "--worker", "voxel grid"], env=env, stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    worker.stdin.write(payload)
    worker.stdin.close()
    worker.stdout.close()  # nobody reads its report
    err = worker.stderr.read().decode()
    worker.wait(timeout=120)
    assert "Traceback" not in err, err

"""Compile the kernels into numba's cache ahead of a first start: ``./dev setup`` runs it
(``python -m cellworld_ros.tools.precompile``), and the node's kernel loader runs the same parts
while the node already serves.

Each part calls a public entry point on a tiny input of the types the node uses, so that numba
compiles (or loads from its cache) exactly the specialisations a start needs: the step kernel
with the settled-tile pass, the agents' step where the element table has agents, the state hash
and the cell counts, the cloud, the foxglove voxel grid, and a small camera frame.

numba compiles one function at a time in a process (under a global lock), but two processes
compile side by side into one cache folder: :func:`compile_parts` hands the parts to two worker
processes (:data:`WORKERS`, about equal CPU time each), and runs each part itself once its
worker is done with it, which then only loads it from the cache. numba writes each cache file
to a temporary name and renames it, so two processes that both compile a shared helper leave
one whole file. A stop is then a kill of the workers; a worker also ends by itself when its
parent is gone.
"""

from __future__ import annotations

import dataclasses
import os
import pickle
import subprocess
import sys
import threading
import time
import weakref
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from ..core import ElementTable, Simulation, World, count_elements, set_threads, state_hash
from ..core import agents as bodies
from ..core.jit import CACHE_DIR, source_hash, threads
from ..core.kernels.summary import count_ids
from ..core.rules import TILE

#: The parts stepping waits for (a step of a world with agents runs both kernels), first.
STEP, AGENTS = "step kernel", "agents' step"
STEPPING = (STEP, AGENTS)
#: The parts a node's first world out needs, and its cameras'.
STATE_HASH, CLOUD, CAMERA = "state hash", "cloud", "camera"


def _step(grid: np.ndarray, table: ElementTable) -> None:
    # on two workers where there are two cores (the helpers' loop compiles too), no more: the
    # crew keeps as many helper threads as the last step had
    before = threads()
    set_threads(2)
    try:
        Simulation(World.fresh(grid.copy(), table.size), table).step(2)
    finally:
        set_threads(before)


def _agents(grid: np.ndarray, table: ElementTable) -> None:
    if "agent" not in {e.name for e in table.elements}:
        return  # no agents in this table: nothing to compile
    empty = np.zeros_like(grid)  # room for a body, whatever the probe holds
    sim = Simulation(World.fresh(empty, table.size), table)
    sim.add_agent("precompile", (1, 1, 0))
    sim.act("precompile", "forward")
    # the agents' kernel alone, as Simulation.step calls it (which would compile the step
    # kernel too: another worker's part)
    tiles = tuple(-(-n // TILE) for n in empty.shape)
    bodies.step(sim.world, bodies.agent_tables(table), np.zeros(tiles, dtype=np.uint8))
    sim.agent("precompile")


def _summaries(grid: np.ndarray, table: ElementTable) -> None:
    world = World.fresh(grid.copy(), table.size)
    state_hash(world)
    count_elements(world.grid, table.size)  # the probe's: one chunk, counted serially
    # and the parallel count a world of more than one chunk takes
    count_ids(world.grid.reshape(-1), table.size, np.zeros(table.size, np.int64))


def _cloud(grid: np.ndarray, table: ElementTable) -> None:
    from ..render.cloud import point_buffer
    point_buffer(grid, (0.0, 0.0, 0.0), 0.1, table.colors, "auto")


def _voxel_grid(grid: np.ndarray, table: ElementTable) -> None:
    from ..render.voxel_grid import voxel_bytes
    voxel_bytes(grid, table.colors)


def _camera(grid: np.ndarray, table: ElementTable) -> None:
    from ..render.camera import Camera, Intrinsics, Pose
    from ..render.scene import VoxelScene
    from ..render.traversal import TraversalRenderer
    scene = VoxelScene(grid, (0.0, 0.0, 0.0), 0.1, table.colors, 0)
    high = np.array(grid.shape) * 0.1
    camera = Camera(Intrinsics(8, 8, 60.0), Pose.looking_at(high * 2.0, high * 0.5))
    TraversalRenderer().render(scene, camera)


#: (name, part), in the order a start needs them.
PARTS: tuple[tuple[str, Callable[[np.ndarray, ElementTable], None]], ...] = (
    (STEP, _step), (AGENTS, _agents), (STATE_HASH, _summaries), (CLOUD, _cloud),
    ("voxel grid", _voxel_grid), (CAMERA, _camera))


def probe_grid(grid: np.ndarray) -> np.ndarray:
    """A corner of ``grid`` (at most 8 cells a side), a copy of the same type: compiling is
    the cost, not the work."""
    return np.ascontiguousarray(grid[:8, :8, :8]).copy()


#: The parts each worker process compiles, in this order: about equal CPU time each (on this
#: 2-core host, alone, the step kernel 12.5 s, the agents' step 7.5 s, the camera 7 s, the
#: cloud 3 s and the rest 2 s: docs/performance.md, "Start-up"; two compiles side by side
#: each take about 1.4 times as long), and the two kernels a step runs in two workers. The
#: state hash and the cloud first: a node publishes its world with them before anything.
WORKERS: tuple[tuple[str, ...], ...] = ((STATE_HASH, CLOUD, STEP),
                                        (AGENTS, CAMERA, "voxel grid"))
#: How often a worker looks whether the process that started it is still there.
ORPHAN_CHECK_S = 0.2
#: A worker's line on stdout when a part is in the cache: the prefix, name and seconds.
_DONE = "compiled\t"


class Workers:
    """The worker processes of :data:`WORKERS`, compiling into the cache folder ``cache`` the
    parts of a start on ``probe`` (a grid of the node's type) and ``table``.

    ``lower_after_stepping``: a worker runs at a lower priority once the parts stepping waits
    for are done (a node already steps beside it)."""

    def __init__(self, probe: np.ndarray, table: ElementTable, cache: os.PathLike | str,
                 lower_after_stepping: bool = False) -> None:
        payload = pickle.dumps((probe, table, _read_only(table), os.getpid()))
        env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
        self._ended: set[str] = set()  # parts whose worker reported them or ended
        #: The seconds each part took in its worker, as they are reported.
        self.seconds: dict[str, float] = {}
        self._changed = threading.Condition()
        self._processes: list[subprocess.Popen] = []
        _STARTED.add(self)
        for names in WORKERS:
            command = [sys.executable, "-m", "cellworld_ros.tools.precompile", "--worker",
                       *(["--lower-after-stepping"] if lower_after_stepping else []), *names]
            process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                       env=env, text=False)
            self._processes.append(process)
            process.stdin.write(payload)
            process.stdin.close()
            threading.Thread(target=self._follow, args=(process, names), daemon=True,
                             name="cellworld_compile_worker").start()

    def _follow(self, process: subprocess.Popen, names: tuple[str, ...]) -> None:
        for line in process.stdout:
            text = line.decode(errors="replace")
            if text.startswith(_DONE):
                name, seconds = text[len(_DONE):].rstrip("\n").split("\t")
                with self._changed:
                    self.seconds[name] = float(seconds)
                    self._ended.add(name)
                    self._changed.notify_all()
        process.wait()
        with self._changed:  # the rest it did not get to: the parent compiles them itself
            self._ended.update(names)
            self._changed.notify_all()

    def wait(self, name: str) -> None:
        """Until part ``name`` is in the cache, or its worker ended without it."""
        with self._changed:
            self._changed.wait_for(lambda: name in self._ended)

    def kill(self) -> None:
        """Kill the workers that still run, without waiting for them to end (what they
        finished stays in the cache)."""
        for process in self._processes:
            if process.poll() is None:
                try:
                    process.kill()
                except OSError:
                    pass

    def stop(self) -> None:
        """:meth:`kill`, then wait a little for the workers to end."""
        self.kill()
        for process in self._processes:
            try:
                process.wait(timeout=1.0)
            except subprocess.TimeoutExpired:
                pass


#: Every Workers this process started (for :func:`kill_workers`).
_STARTED: weakref.WeakSet[Workers] = weakref.WeakSet()


def kill_workers() -> None:
    """Kill every worker process this process started that still runs, without waiting: for
    a process that ends at once (``os._exit`` skips the orderly :meth:`Workers.stop`), so that
    no worker goes on compiling for a parent that is gone."""
    for workers in list(_STARTED):
        workers.kill()


def _read_only(table: ElementTable) -> list[str]:
    """The table's read-only arrays: pickling makes them writable, which numba types (and
    caches) apart."""
    return [f.name for f in dataclasses.fields(table)
            if isinstance(getattr(table, f.name), np.ndarray)
            and not getattr(table, f.name).flags.writeable]


def _complete_mark() -> Path | None:
    """The file that says every part is in the cache folder for these sources (written once
    a run of every part succeeded): a start with it loads the parts without workers, whose own
    start and loading from the cache would cost a warm start about a second of two cores."""
    if CACHE_DIR is None:
        return None
    return Path(CACHE_DIR) / f"cellworld_parts_{source_hash()}"


def start_workers(grid: np.ndarray, table: ElementTable,
                  lower_after_stepping: bool = False) -> Workers | None:
    """Workers compiling the parts of a start on ``grid`` and ``table`` into the kernel cache;
    None where there is no cache folder to meet in, the cache holds every part already
    (:func:`_complete_mark`) or no process could be started (the parts then compile, or load,
    in the calling process)."""
    mark = _complete_mark()
    if mark is None or mark.exists():
        return None
    try:
        return Workers(probe_grid(grid), table, CACHE_DIR, lower_after_stepping)
    except OSError as exc:
        print(f"cellworld_ros: compiling the kernels in this process: no worker process "
              f"({exc})", file=sys.stderr)
        return None


def compile_parts(grid: np.ndarray, table: ElementTable, workers: Workers | None = None,
                  ) -> Iterator[tuple[str, float, Exception | None]]:
    """Run every part on a probe of ``grid``: (name, seconds, error or None) as each ends. A
    part that fails does not stop the others. With ``workers`` (:func:`start_workers`) a part
    runs here once its worker has put it in the cache (``seconds`` then counts the wait); the
    workers are stopped when the generator ends or is closed."""
    probe = probe_grid(grid)
    failed = False
    try:
        for name, part in PARTS:
            start = time.perf_counter()
            if workers is not None:
                workers.wait(name)
            try:
                part(probe, table)
            except Exception as exc:  # noqa: BLE001 - reported; the node compiles it again at need
                failed = True
                yield name, time.perf_counter() - start, exc
                continue
            yield name, time.perf_counter() - start, None
        mark = _complete_mark()
        if not failed and mark is not None:
            try:
                mark.touch()
            except OSError:
                pass  # workers again next time: slower, not wrong
    finally:
        if workers is not None:
            workers.stop()


def _exit_when_orphaned(parent: int) -> None:
    """End this worker when the process that started it is gone (killed, or it ended without
    stopping the workers): nobody waits for the rest."""
    while os.getppid() == parent:
        time.sleep(ORPHAN_CHECK_S)
    os._exit(1)


def _report(line: str) -> None:
    """A line to the parent; where the parent is gone (its end of the pipe closed), end
    quietly: nobody waits for the rest, and a traceback would land on the user's terminal."""
    try:
        print(line, flush=True)
    except (BrokenPipeError, OSError):
        os._exit(1)


def _worker(args: list[str]) -> int:
    """A worker process: the parts named in ``args``, in order, on the probe and table that
    the parent pickled to stdin; a line on stdout as each is in the cache."""
    lower = "--lower-after-stepping" in args
    names = [a for a in args if not a.startswith("--")]
    probe, table, read_only, parent = pickle.load(sys.stdin.buffer)
    for name in read_only:  # as in the parent: numba compiles read-only arrays apart
        getattr(table, name).setflags(write=False)
    threading.Thread(target=_exit_when_orphaned, args=(parent,), daemon=True).start()
    parts = dict(PARTS)
    for name in names:
        start = time.perf_counter()
        try:
            parts[name](probe, table)
        except Exception as exc:  # noqa: BLE001 - the parent runs the part again and reports it
            print(f"cellworld_ros: compiling {name} failed: {type(exc).__name__}: {exc}",
                  file=sys.stderr, flush=True)
        _report(f"{_DONE}{name}\t{time.perf_counter() - start:.2f}")
        if lower and name in STEPPING:
            try:
                os.setpriority(os.PRIO_PROCESS, 0, min(19, os.getpriority(os.PRIO_PROCESS, 0) + 10))
            except (AttributeError, OSError):
                pass
    return 0


def main() -> int:
    """Compile the kernels on the default scene (island) and table; 1 if a part failed."""
    if sys.argv[1:2] == ["--worker"]:
        return _worker(sys.argv[2:])
    from ..core import build_world, load_element_table, load_scene
    from ..ros.paths import config_dir
    table = load_element_table(config_dir() / "elements.yaml")
    grid = build_world(load_scene(config_dir() / "scenes" / "island.yaml"), table).grid
    print(f"compiling the kernels into {CACHE_DIR or 'no cache (not writable)'}", flush=True)
    failed = []
    started = time.perf_counter()
    workers = start_workers(grid, table)
    for name, seconds, error in compile_parts(grid, table, workers):
        if error is None:
            took = f"{workers.seconds[name]:.1f} s in a worker, " if name in (
                workers.seconds if workers else {}) else ""
            print(f"  {name}: {took}in after {time.perf_counter() - started:.1f} s", flush=True)
        else:
            print(f"  {name}: FAILED after {seconds:.1f} s: {type(error).__name__}: {error}",
                  flush=True)
            failed.append(name)
    print(f"kernels compiled in {time.perf_counter() - started:.1f} s"
          + (f"; failed: {', '.join(failed)}" if failed else ""), flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

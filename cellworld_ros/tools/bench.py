"""The benchmark command: ``./dev bench`` (console script ``cellworld_bench``).

Times the core library on the fixed scenes of docs/performance.md with 1 and 2 threads, the node's
own figures (cloud, start-up, live step rate, memory, service round trips), writes
``bench/results.json`` and the table in README.md. Progress goes to stderr; a full run takes a
few minutes on the 2-core machine.
"""

from __future__ import annotations

import argparse
import datetime
import itertools
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from collections import Counter
from pathlib import Path

import numpy as np

from ..core import Simulation, World, build_world, load_element_table, load_scene, set_threads
from ..core.jit import jit_parallel
from ..ros.paths import config_dir, share_dir
from . import bench_scenes
from .bench_agents import agents_rows
from .bench_agents_node import agents_node_rows
from .bench_envs import envs_rows
from .bench_large import large_rows

ROOT = share_dir()  # the checkout, or share/cellworld_ros of an install
IN_CHECKOUT = (ROOT / "setup.py").is_file()
#: A checkout keeps its figures in the repository (and README's table); an install, here.
RESULTS = ROOT / "bench" / "results.json" if IN_CHECKOUT else Path("cellworld_bench.json")
README = ROOT / "README.md"
TABLE_START, TABLE_END = "<!-- bench:start -->", "<!-- bench:end -->"
RUNS = 3
#: Steps before timing a settled scene: enough for every partition to occur (x and y keep
#: their offset with probability 1/8, so (0, 1) and (1, 0) come only now and then).
SETTLED_WARMUP = 160


def progress(text: str) -> None:
    print(f"[bench] {text}", file=sys.stderr, flush=True)


def machine() -> dict:
    model = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cores": os.cpu_count(), "cpu": model, "python": platform.python_version()}


def record(bench: str, size, scene: str, threads, **figures) -> dict:
    return {"bench": bench, "size": size, "scene": scene, "threads": threads, **figures,
            "machine": machine(), "date": datetime.date.today().isoformat()}


# -- the automaton --------------------------------------------------------------------------

from numba import prange  # noqa: E402


@jit_parallel
def _copy_every_byte(src, dst) -> None:
    a, b = src.reshape(-1), dst.reshape(-1)
    for i in prange(a.size):
        b[i] = a[i]


def memory_floor_ms(grid: np.ndarray) -> float:
    """One parallel read and write of every byte of the grid (median of several)."""
    out = np.empty_like(grid)
    _copy_every_byte(grid, out)
    times = []
    for _ in range(9):
        start = time.perf_counter()
        _copy_every_byte(grid, out)
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def time_steps(make, steps: int = 64, warm: int = 8, each=None) -> tuple[float, dict]:
    """Median seconds per step over RUNS fresh worlds (``warm`` steps first), and the share of
    the timed steps' blocks that took each path of the kernel (settled, nothing, fall,
    general; the same in every run)."""
    results = []
    for _ in range(RUNS):
        sim = make()
        for _ in range(warm):
            if each:
                each(sim)
            sim.step()
        sim.block_paths(reset=True)
        start = time.perf_counter()
        for _ in range(steps):
            if each:
                each(sim)
            sim.step()
        results.append((time.perf_counter() - start) / steps)
    paths = sim.block_paths()
    total = max(sum(paths.values()), 1)
    return statistics.median(results), {p: round(n / total, 4) for p, n in paths.items()}


def step_rows(sizes, table) -> list[dict]:
    rows = []
    for size in sizes:
        floor = memory_floor_ms(bench_scenes.storm_grid((size,) * 3, table))
        for threads in (1, 2):
            set_threads(threads)
            progress(f"storm {size}^3, {threads} thread(s)")
            s, paths = time_steps(lambda: bench_scenes.storm(size, table))
            cells = size ** 3
            rows.append(record("step", size, "storm", threads, steps_per_s=round(1 / s, 1),
                               ms=round(1e3 * s, 3),
                               cell_updates_per_s=round(cells / s),
                               cell_updates_per_s_per_core=round(cells / s / threads),
                               memory_floor_ms=round(floor, 3),
                               ratio_to_memory_floor=round(1e3 * s / floor, 1),
                               block_paths=paths))
    set_threads(2)
    return rows


def settled_rows(size, table) -> list[dict]:
    progress(f"building the rest scene at {size}^3 (settling the island's stone and sand)")
    island = config_dir() / "scenes" / "island.yaml"
    settled = bench_scenes.rest(size, table, island, progress)
    rows = []
    variants = {
        "rest": lambda sim: None,
        "local_storm": lambda sim: bench_scenes.add_storm_regions(sim, 4, table),
        "steam": lambda sim: bench_scenes.add_steam(sim, 0.01, table),
    }
    for scene, prepare in variants.items():
        for threads in (1, 2):
            set_threads(threads)
            progress(f"{scene} {size}^3, {threads} thread(s)")

            def make(prepare=prepare):
                sim = Simulation(settled.world.copy(), table)
                prepare(sim)
                return sim
            # warm-up: the settled-tile cache learns each of the 8 partitions (a steady state)
            s, paths = time_steps(make, warm=SETTLED_WARMUP, each=bench_scenes.sand_stream)
            rows.append(record("step", size, scene, threads, steps_per_s=round(1 / s, 1),
                               ms=round(1e3 * s, 3),
                               cell_updates_per_s_per_core=round(size ** 3 / s / threads),
                               block_paths=paths))
    set_threads(2)
    return rows


#: A process that steps the island once, then renders the node's default camera (640 x 480,
#: framing the world) once, and prints the seconds from its start to each.
_LIBRARY_START = """
import sys, time
t0 = time.perf_counter()
import numpy as np
from cellworld_ros.core import Simulation, build_world, load_element_table, load_scene
from cellworld_ros.render.camera import Camera, Intrinsics, Pose, framing
from cellworld_ros.render.scene import VoxelScene
from cellworld_ros.render.traversal import TraversalRenderer
table = load_element_table(sys.argv[1])
sim = Simulation(build_world(load_scene(sys.argv[2]), table), table)
sim.step(1)
t_step = time.perf_counter() - t0
w = sim.world
k = Intrinsics(640, 480, 60.0)
low = np.asarray(w.origin, np.float64)
position, target = framing(low, low + np.array(w.shape) * w.voxel_size, k)
TraversalRenderer().render(VoxelScene(w.grid, w.origin, w.voxel_size, table.colors, 0),
                           Camera(k, Pose.looking_at(position, target)))
print(t_step, time.perf_counter() - t0)
"""


def startup_rows(quick: bool) -> list[dict]:
    """Start-up of the core library and the default renderer: process start to the first step
    of the island and to the first 640 x 480 camera frame, with an empty JIT cache (cold) and
    then with the cache it filled (warm); then the same for the node (_node_startup_rows)."""
    args = [str(config_dir() / "elements.yaml"), str(config_dir() / "scenes" / "island.yaml")]
    rows = []
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for scene in ("cold", "warm"):
            progress(f"core start-up to the first step and camera frame, {scene} JIT cache")
            start = time.perf_counter()
            out = subprocess.run([sys.executable, "-c", _LIBRARY_START, *args], env=env,
                                 capture_output=True, text=True, check=True)
            wall = time.perf_counter() - start
            to_step, to_frame = (float(v) for v in out.stdout.split()[-2:])
            before_python = wall - to_frame  # the interpreter's start (the process ends at once)
            rows.append(record("startup", 128, scene, 2, ms=round(1e3 * (before_python + to_step)),
                               in_process_ms=round(1e3 * to_step),
                               first_frame_ms=round(1e3 * wall),
                               load_average=round(os.getloadavg()[0], 1),
                               what="core library: process start to the first island step "
                                    "(ms; in_process_ms: from the first line of Python) and "
                                    "to the first 640x480 camera frame (first_frame_ms)"))
    return rows + _node_startup_rows(quick)


# -- load and soak --------------------------------------------------------------------------

_EDITOR = """
import random, sys, time
from cellworld_ros.client import Client
warm_up, seconds, seed = float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
rng = random.Random(seed)
calls = refused = unanswered = 0
with Client(f"soak_client_{seed}") as client:
    client.edit("/cellworld/remove", cells=[0, 0, 0])  # discovery before the clock starts
    print("ready", flush=True)
    for phase_seconds in (warm_up, seconds):  # each phase starts on a line from stdin
        sys.stdin.readline()
        deadline = time.time() + phase_seconds
        while time.time() < deadline:
            x, y = rng.uniform(0.5, 11.5), rng.uniform(0.5, 11.5)
            box = [x, y, 3.0, x + 0.6, y + 0.6, 3.6]
            try:
                if rng.random() < 0.5:
                    reply = client.edit("/cellworld/spawn", box=box,
                                        element=rng.choice(["sand", "water"]))
                else:
                    reply = client.edit("/cellworld/remove", box=box)
                calls += 1
                refused += not reply.successful
            except TimeoutError:
                unanswered += 1
        print(calls, refused, unanswered, flush=True)
        calls = refused = unanswered = 0
"""


def _rss_mb(pid: int, kind: str = "VmRSS") -> float:
    """Resident megabytes of ``pid``: ``VmRSS`` in all, or one part (``RssAnon``: the process's
    own memory; ``RssShmem``: shared memory it has touched, such as Fast DDS's segment)."""
    status = Path(f"/proc/{pid}/status").read_text()
    return int(next(l for l in status.splitlines() if l.startswith(kind)).split()[1]) / 1024


def soak_rows(quick: bool) -> list[dict]:
    """Four clients editing flat out while the node steps; the node flat out for minutes with a
    cloud subscriber (memory growth)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import PointCloud2

    from ..client import Client, NodeProcess
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    seconds = 10.0 if quick else 60.0
    warm_up = 5.0 if quick else 20.0
    rows = []
    rate_hz = 200.0
    progress(f"soak: four clients calling spawn and remove flat out for {seconds:.0f} s, "
             f"node stepping the island at {rate_hz:.0f} Hz")
    with Client("cellworld_bench_soak") as client, \
            NodeProcess({"scene": "island", "step_rate_hz": rate_hz}) as node:
        diag = client.collect("/diagnostics", DiagnosticArray, qos=10)

        def values(after: int) -> dict:
            msg = client.wait_for(diag, count=after, timeout=30)[-1]
            return {kv.key: kv.value for kv in msg.status[0].values}
        # one edit of each kind first: their code (and numba's cache of it) loads on first use
        client.edit("/cellworld/spawn", box=[1.0, 1.0, 3.0, 1.5, 1.5, 3.5], element="sand")
        client.edit("/cellworld/remove", box=[1.0, 1.0, 3.0, 1.5, 1.5, 3.5])
        time.sleep(3)
        before_rate = float(values(len(diag) + 2)["step_rate_hz"])
        start_mb = _rss_mb(node.proc.pid)
        editors = [subprocess.Popen([sys.executable, "-c", _EDITOR, str(warm_up), str(seconds),
                                     str(i)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                    text=True)
                   for i in range(4)]
        for editor in editors:
            assert editor.stdout.readline().strip() == "ready"

        def phase() -> list[int]:
            """Start the editors' next phase; its totals (calls, refusals, unanswered)."""
            for editor in editors:
                editor.stdin.write("go\n")
                editor.stdin.flush()
            counts = [[int(n) for n in editor.stdout.readline().split()] for editor in editors]
            return [sum(c[i] for c in counts) for i in range(3)]
        # The warm-up fills what has a fixed size but is empty at start: the depth-1000
        # history of ~/edits (Fast DDS keeps a payload slot per sample, ~25 MB in all) and the
        # allocator's pools. Growth after it is what a leak would show.
        warm_up_totals = phase()
        time.sleep(3)
        before_mb = _rss_mb(node.proc.pid)
        before_anon = _rss_mb(node.proc.pid, "RssAnon")
        rate_during: list[float] = []
        sampler = threading.Thread(target=lambda: (
            time.sleep(seconds / 2),
            rate_during.append(float(values(len(diag) + 2)["step_rate_hz"]))), daemon=True)
        sampler.start()
        totals = phase()
        sampler.join(timeout=60)
        during_rate = rate_during[0]
        for editor in editors:
            editor.communicate(timeout=60)
        time.sleep(3)
        after = values(len(diag) + 2)
        after_mb = _rss_mb(node.proc.pid)
        after_anon = _rss_mb(node.proc.pid, "RssAnon")
        shmem_mb = _rss_mb(node.proc.pid, "RssShmem")
    rows.append(record("soak", 128, "island_4_editors", 2, steps_per_s=during_rate,
                       idle_steps_per_s=before_rate,
                       step_rate_ratio=round(during_rate / before_rate, 3), calls=totals[0],
                       refusals=totals[1], unanswered=totals[2],
                       ledger_balanced=after["ledger_balanced"] == "True",
                       mb_at_start=round(start_mb, 1), warm_up_s=warm_up,
                       warm_up_calls=warm_up_totals[0],
                       mb_before=round(before_mb, 1), mb_after=round(after_mb, 1),
                       anon_mb_before=round(before_anon, 1), anon_mb_after=round(after_anon, 1),
                       shmem_mb_after=round(shmem_mb, 1),
                       seconds=seconds, what=f"four clients calling spawn/remove flat out "
                                             f"for {seconds:.0f} s after a {warm_up:.0f} s "
                                             f"warm-up of the same, node stepping at "
                                             f"{rate_hz:.0f} Hz; memory before and after the "
                                             f"{seconds:.0f} s"))

    minutes = 1.5 if quick else float(os.environ.get("CELLWORLD_SOAK_MINUTES", 10.0))
    progress(f"soak: node stepping flat out for {minutes} min with a cloud subscriber")
    with Client("cellworld_bench_soak_cloud") as client, \
            NodeProcess({"scene": "island", "step_rate_hz": 5000.0}) as node:
        clouds = client.collect("/cellworld/points", PointCloud2, qos=QoSProfile(depth=1),
                                raw=True)
        start = time.time()
        samples = []
        while time.time() - start < minutes * 60:
            time.sleep(5)
            samples.append((time.time() - start, _rss_mb(node.proc.pid)))
            clouds.clear()  # keep the subscriber's own memory flat
    at_one = next(mb for t, mb in samples if t >= 60)
    final = samples[-1][1]
    rows.append(record("soak", 128, "island_cloud_subscriber", 2, minutes=minutes,
                       mb_at_1_min=round(at_one, 1), mb=round(final, 1),
                       growth_percent=round(100 * (final / at_one - 1), 2),
                       what="resident memory of the node stepping flat out with a cloud "
                            "subscriber, growth after the first minute"))
    return rows


# -- the node -------------------------------------------------------------------------------

def resident_kb(pid: int) -> dict[str, int]:
    """VmRSS (now) and VmHWM (peak) of a process, in kB."""
    status = Path(f"/proc/{pid}/status").read_text()
    return {line.split(":")[0]: int(line.split()[1]) for line in status.splitlines()
            if line.startswith(("VmRSS", "VmHWM"))}


#: Warm node starts measured for the median.
WARM_STARTS = 5


def _node_start(env: dict) -> tuple[int, int, int]:
    """One node start: milliseconds to the first ~/points a fresh subscriber receives, to the
    step kernel loaded, and to the first image of the default camera (subscribed from the
    start, as a user with Foxglove open would be)."""
    from sensor_msgs.msg import Image, PointCloud2

    from ..client import Client, NodeProcess
    with Client("cellworld_bench_startup") as client:
        clouds = client.collect("/cellworld/points", PointCloud2)
        images = client.collect("/cellworld/camera/main/image_raw", Image)
        start = time.perf_counter()
        with NodeProcess({"scene": "island"}, env=env, ready_timeout=300,
                         wait_for_kernel=False) as node:
            client.wait_for(clouds, timeout=300)
            first_points = time.perf_counter() - start
            deadline = time.time() + 300
            while "step kernel loaded" not in node.output() and time.time() < deadline:
                time.sleep(0.05)
            stepping = time.perf_counter() - start
            client.wait_for(images, timeout=300)
            first_frame = time.perf_counter() - start
            return round(1e3 * first_points), round(1e3 * stepping), round(1e3 * first_frame)


def _node_startup_rows(quick: bool) -> list[dict]:
    """The node's start, cold and warm: to the first ~/points, stepping and the first camera
    image."""
    rows = []
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    # start to first ~/points, cold and warm: a fresh subscriber each time, as a user starts
    # one. Warm: the median of WARM_STARTS, and the worst (DDS discovery now and then adds
    # seconds to one start: the subscriber waits for a periodic announcement).
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for scene, starts in (("cold", 1), ("warm", 1 if quick else WARM_STARTS)):
            progress(f"node start to first ~/points, {scene} JIT cache")
            times = [_node_start(env) for _ in range(starts)]
            first_points = [points for points, _, _ in times]
            extra = {"worst_ms": max(first_points), "runs": starts} if starts > 1 else {}
            rows.append(record("startup", 128, scene, 2, ms=statistics.median(first_points),
                               stepping_ms=statistics.median(s for _, s, _ in times),
                               first_frame_ms=statistics.median(f for _, _, f in times),
                               **extra, load_average=round(os.getloadavg()[0], 1),
                               what="node: process start to the first ~/points (stepping_ms: "
                                    "to the step kernel loaded, stepping; first_frame_ms: to "
                                    "the first 640x480 image of camera main)"
                                    + (f"; median of {starts} starts" if starts > 1 else "")))
    return rows


def node_rows(quick: bool) -> list[dict]:
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import PointCloud2

    from ..client import Client, NodeProcess
    from ..ros.parameters import EXECUTORS
    rows = []
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

    with Client("cellworld_bench") as client:
        def diag_rate(diag, wait_s: float = 0.0) -> float:
            """Steps per second over 5 s, after ``wait_s``."""
            time.sleep(wait_s)
            return client.step_rate(diag, 5.0)

        # live step rate against the library, with and without a 100 Hz client
        progress("live node step rate, with and without a 100 Hz service client")
        table = load_element_table(config_dir() / "elements.yaml")
        island = load_scene(config_dir() / "scenes" / "island.yaml")
        lib = Simulation(build_world(island, table), table)
        lib.step(20)
        start = time.perf_counter()
        lib.step(200)
        library_rate = 200 / (time.perf_counter() - start)
        for executor, configured in itertools.product(EXECUTORS, (5000.0, 200.0)):
            progress(f"  {executor} executor, stepping at {configured:.0f} Hz")
            with NodeProcess({"scene": "island", "executor": executor,
                              "step_rate_hz": configured, "points_rate_hz": 1.0}):
                diag = client.collect("/diagnostics", DiagnosticArray, qos=10)
                idle_rates, loaded_rates = [], []
                for _ in range(3):  # alternating: a settling island steps faster as it goes
                    idle_rates.append(diag_rate(diag, 1.0))
                    loaded_rates.append(_with_calls_at_100_hz(client, lambda: diag_rate(diag, 1.0)))
                client.stop_collecting(diag)  # a subscription per row would slow later rows
                idle, loaded = statistics.median(idle_rates), statistics.median(loaded_rates)
            label = "as fast as it can" if configured > 1000 else f"at {configured:.0f} Hz"
            if configured > 1000:
                rows.append(record("step", 128, "island_node", 2, steps_per_s=round(idle, 1),
                                   library_steps_per_s=round(library_rate, 1),
                                   executor=executor,
                                   what="live node stepping the island as fast as it can"))
            rows.append(record("service", 128, "island_100hz_load", 2,
                               steps_per_s=round(loaded, 1), idle_steps_per_s=round(idle, 1),
                               slowdown_percent=round(100 * (1 - loaded / idle), 1),
                               executor=executor,
                               what=f"step rate while a client calls a service at 100 Hz, "
                                    f"node stepping {label}: medians of three 5 s windows "
                                    f"with the calls and three without, alternating"))

        # spawn round trips, paused and stepping, on each executor the node offers
        for executor in EXECUTORS:
            for scene, params in (("paused", {"start_paused": True}),
                                  ("stepping", {"step_rate_hz": 5000.0, "points_rate_hz": 1.0})):
                progress(f"spawn of a 1000-cell box, round trip, {scene}, {executor} executor")
                with NodeProcess({"scene": "island", "executor": executor, **params}):
                    diag = client.collect("/diagnostics", DiagnosticArray, qos=10)
                    times = []
                    for i in range(60 if quick else 200):
                        element = "sand" if i % 2 else "water"
                        start = time.perf_counter()
                        reply = client.edit("/cellworld/spawn",
                                            box=[5.0, 5.0, 5.0, 5.95, 5.95, 5.95],
                                            element=element, mode="replace")
                        times.append(time.perf_counter() - start)
                        assert reply.successful, reply.reason
                    msg = client.wait_for(diag, where=lambda d: True, timeout=10)
                    values = {kv.key: kv.value for kv in msg.status[0].values}
                    client.stop_collecting(diag)
                rows.append(record(
                    "service", 128, scene, 2, ms=round(1e3 * statistics.median(times), 3),
                    ms_per_step=float(values["ms_per_step"]) if scene == "stepping" else None,
                    executor=executor,
                    what="spawn of a 1000-cell box, round trip from another process"))

        # memory of a 256^3 island, whole node, full cloud to a subscriber
        progress("resident memory of a 256^3 island node with its full cloud")
        clouds = client.collect("/cellworld/points", PointCloud2, qos=QoSProfile(depth=1),
                                raw=True)
        with NodeProcess({"scene": "island", "world_size": [256, 256, 256],
                          "points_rate_hz": 2.0}) as node:
            client.wait_for(clouds, timeout=120)
            time.sleep(4)
            rss = resident_kb(node.proc.pid)
        rows.append(record("memory", 256, "island", 2, mb=round(rss["VmHWM"] / 1024, 1),
                           rss_now_mb=round(rss["VmRSS"] / 1024, 1),
                           what="peak resident memory of the whole node, full cloud published"))
    rows.append(cloud_row())
    return rows


_SINK = """
import json, sys, time
from rclpy.qos import QoSProfile
from sensor_msgs.msg import PointCloud2
from cellworld_ros.client import Client
with Client("cloud_bench_sink") as sink:
    received = []
    sink.node.create_subscription(PointCloud2, "/cellworld/points", lambda m: received.append(time.time()),
                                  QoSProfile(depth=1), raw=True)
    print("ready", flush=True)
    sys.stdin.readline()
    time.sleep(1.0)
    print(json.dumps(received), flush=True)
"""


def _with_calls_at_100_hz(client, measure):
    """``measure()``'s result while another thread calls ``list_worlds`` 100 times a second."""
    from std_srvs.srv import Trigger
    stop = threading.Event()

    def calls() -> None:
        while not stop.is_set():
            client.call("/cellworld/list_worlds", Trigger)
            time.sleep(0.01)
    caller = threading.Thread(target=calls)
    caller.start()
    try:
        return measure()
    finally:
        stop.set()
        caller.join()


def cloud_row() -> dict:
    """A PointCloud2 of 1 M voxels, built and published to a subscriber in another process."""
    import rclpy
    from sensor_msgs.msg import PointCloud2

    from ..ros import messages, serialized
    from ..ros.node import LATCHED
    progress("PointCloud2 of 1M voxels, built and published")
    from ..ros.allocator import keep_large_buffers
    from ..ros.middleware import use_node_profile
    use_node_profile()  # as the node publishes (its cloud's topic name picks its writer profile)
    keep_large_buffers()  # and allocates
    table = load_element_table(config_dir() / "elements.yaml")
    world = World.fresh(np.full((128, 128, 64), table.id_of("stone"), np.uint8), table.size)
    sink = subprocess.Popen([sys.executable, "-c", _SINK], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    assert sink.stdout.readline().strip() == "ready"
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("cloud_bench", context=context)  # in a domain of its own
    publisher = node.create_publisher(PointCloud2, "/cellworld/points", LATCHED)
    deadline = time.time() + 10
    while publisher.get_subscription_count() == 0 and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    times, sent = [], []
    for _ in range(20):
        start = time.perf_counter()
        serialized.publish(publisher, messages.point_cloud(world, table, "world", 0.05))
        times.append(time.perf_counter() - start)
        sent.append(time.time())  # handed to DDS; the sink stamps its arrival on the same clock
        time.sleep(0.2)
    out, _ = sink.communicate("done\n", timeout=30)
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    received = json.loads(out.strip().splitlines()[-1])
    latencies = [1e3 * (r - t) for r, t in zip(received, sent)] if len(received) == 20 else []
    return record("cloud", 128, "full", 2, ms=round(1e3 * statistics.median(times), 2),
                  voxels=int(world.grid.size), delivered=f"{len(received)}/20",
                  receive_latency_ms=round(statistics.median(latencies), 2) if latencies else None,
                  what="grid to message handed to DDS (packed, serialized, published); "
                       "subscriber in another process, its receive latency beside it")


def _record_rows(quick: bool) -> list[dict]:
    from .bench_record import record_rows
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return record_rows(quick, record)


# -- cameras --------------------------------------------------------------------------------

CAMERA_FRAMES = 20


def _framing_camera(world):
    from ..render.camera import Camera, Intrinsics, Pose, framing
    k = Intrinsics(640, 480, 60.0)
    low = np.asarray(world.origin, np.float64)
    position, target = framing(low, low + np.array(world.shape) * world.voxel_size, k)
    return Camera(k, Pose.looking_at(position, target))


def camera_rows(size: int, table) -> list[dict]:
    """Each renderer alone, 640 x 480, rgb + depth + labels, 2 threads, on the settled island:
    ``rest`` (the same world every frame) and ``changing`` (a step between frames, not timed)."""
    from ..render.renderers import RENDERERS, make_renderer
    from ..render.scene import VoxelScene
    island = config_dir() / "scenes" / "island.yaml"
    progress(f"building the rest scene at {size}^3 for the cameras")
    settled = bench_scenes.rest(size, table, island, progress)
    camera = _framing_camera(settled.world)
    set_threads(2)
    rows = []
    for renderer in RENDERERS:
        for scene in ("rest", "changing"):
            progress(f"camera {renderer}, {scene} {size}^3, 640x480")
            sim = Simulation(settled.world.copy(), table)
            r = make_renderer(renderer)
            times, cpu, version = [], [], 0

            def frame(version: int):
                w = sim.world
                start, start_cpu = time.perf_counter(), time.process_time()
                out = r.render(VoxelScene(w.grid, w.origin, w.voxel_size, table.colors, version),
                               camera)
                times.append(time.perf_counter() - start)
                cpu.append(time.process_time() - start_cpu)
                return out
            frame(version)  # warm: the JIT, the coarse grid or the mesh
            times.clear()
            cpu.clear()
            for _ in range(CAMERA_FRAMES):
                if scene == "changing":
                    bench_scenes.sand_stream(sim)
                    sim.step()
                    version += 1
                out = frame(version)
            ms = 1e3 * statistics.median(times)
            rows.append(record("camera", size, scene, 2, renderer=renderer,
                               frames_per_s=round(1e3 / ms, 1), ms=round(ms, 2),
                               # CPU seconds of all threads a frame: on a shared machine the
                               # wall time suffers from other load, this much less
                               cpu_ms=round(1e3 * statistics.median(cpu), 2),
                               hit_fraction=round(float((out.labels != 0).mean()), 3),
                               what="renderer alone, 640x480 rgb+depth+labels, shading and "
                                    "shadows included" + (", a step between frames (not timed)"
                                                          if scene == "changing" else "")))
    return rows


def camera_node_rows() -> list[dict]:
    """The live node's camera rate (20 Hz camera, stepping the island at 20 Hz) and a 256^3
    node's resident memory with one camera rendering to a subscriber."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import Image

    from ..client import Client, NodeProcess
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rows = []
    with Client("cellworld_bench_camera") as client:
        progress("live node camera rate: camera at 20 Hz, stepping the island at 20 Hz")
        with NodeProcess({"scene": "island", "step_rate_hz": 20.0, "cameras.main.rate_hz": 20.0}):
            images = client.collect("/cellworld/camera/main/image_raw", Image)
            diagnostics = client.collect("/diagnostics", DiagnosticArray, qos=10)
            client.wait_for(images, count=5, timeout=60)
            start, first = time.perf_counter(), len(images)
            time.sleep(10.0)
            frames = (len(images) - first) / (time.perf_counter() - start)
            msg = diagnostics[-1]
            step_rate = float({kv.key: kv.value for kv in msg.status[0].values}["step_rate_hz"])
            client.stop_collecting(images)
        rows.append(record("camera", 128, "island_node", 2, renderer="traversal",
                           frames_per_s=round(frames, 1), steps_per_s=round(step_rate, 1),
                           what="live node: 640x480 camera at rate_hz 20 while stepping the "
                                "island at 20 Hz, frames received in another process"))
        progress("resident memory of a 256^3 island node with one camera")
        with NodeProcess({"scene": "island", "world_size": [256, 256, 256]}) as node:
            images = client.collect("/cellworld/camera/main/image_raw", Image)
            client.wait_for(images, count=5, timeout=180)
            time.sleep(3)
            rss = resident_kb(node.proc.pid)
        rows.append(record("memory", 256, "island_camera", 2, mb=round(rss["VmHWM"] / 1024, 1),
                           rss_now_mb=round(rss["VmRSS"] / 1024, 1),
                           what="peak resident memory of the whole node, one 640x480 camera "
                                "rendering to a subscriber while stepping"))
    return rows


def _live_view_rows(quick: bool) -> list[dict]:
    from .bench_live_view import live_view_rows  # imports rclpy: only for this group
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return live_view_rows(record, progress, quick)


# -- output ---------------------------------------------------------------------------------

#: The targets of docs/performance.md, by (bench, size, scene, threads).
TARGETS = {
    ("step", 128, "storm", 2): ">= 600 steps/s", ("step", 256, "storm", 2): ">= 100 steps/s",
    ("step", 256, "rest", 2): ">= 1000 steps/s", ("step", 512, "local_storm", 2): ">= 200 steps/s",
    ("camera", 128, "rest", 2): ">= 60 frames/s", ("camera", 128, "changing", 2): ">= 30 frames/s",
    ("cloud", 128, "full", 2): "<= 15 ms", ("startup", 128, "warm", 2): "<= 3000 ms",
    ("startup", 128, "cold", 2): "<= 30000 ms", ("memory", 256, "island", 2): "<= 700 MB",
    ("memory", 256, "island_camera", 2): "<= 800 MB", ("memory", 512, "island", 2): "<= 1500 MB",
    ("service", 128, "paused", 2): "<= 2 ms", ("service", 128, "stepping", 2): "<= step + 2 ms",
    ("service", 128, "island_100hz_load", 2): "<= 5 % slower",
    ("soak", 128, "island_4_editors", 2): "ratio >= 0.9, memory within 5 %",
    ("soak", 128, "island_cloud_subscriber", 2): "growth < 2 %",
    # the node's pace: a client must leave it; flat out, the views' CPU is CPU the steps lack
    **{("live_view", 128, f"island_step_rate_all_at_{pace}_hz", 2): "<= 5 % slower"
       for pace in (20, 200)},
    **{("live_view", 128, f"island_step_rate_{case}", 2): "report (flat out)"
       for case in ("all", "layout", "all_client_niced")},
}
#: Figure keys, in the order a row's main figure is picked; units as the table writes them.
FIGURES = {"steps_per_s": "steps/s", "frames_per_s": "frames/s", "ms": "ms", "mb": "MB",
           "dropped": "dropped"}
_NOT_EXTRA = {"bench", "size", "scene", "threads", "machine", "date", "group"}


def _host(row: dict) -> str:
    m = row["machine"]
    return f"{m['cores']} cores ({m['cpu']})"


def _measured_on(rows: list[dict]) -> str:
    """Where and when the rows were measured: each host with its dates, most rows first."""
    if not rows:
        return _host({"machine": machine()})
    dates: dict[str, set[str]] = {}
    for r in rows:
        dates.setdefault(_host(r), set()).add(r["date"])
    return "; ".join(f"{host}, {', '.join(sorted(dates[host]))}"
                     for host, _ in Counter(_host(r) for r in rows).most_common())


def table_markdown(rows: list[dict]) -> str:
    lines = [f"Measured by `./dev bench` on {_measured_on(rows)}; target from "
             f"[docs/performance.md](docs/performance.md) in brackets.", "",
             "| bench | size | scene | threads | figure | more |", "|---|---|---|---|---|---|"]
    for r in rows:
        key = next((k for k in FIGURES if r.get(k) is not None), None)
        figure = f"{r[key]} {FIGURES[key]}" if key else ""
        extra = []
        for name, value in r.items():
            if name in _NOT_EXTRA or name == key or value is None:
                continue
            if name.startswith("cell_updates"):
                value = f"{value / 1e6:.0f} M"
            elif isinstance(value, dict):  # block_paths: the share of blocks on each path
                value = ", ".join(f"{p} {100 * share:.0f} %" for p, share in value.items())
            extra.append(f"{name}: {value}")
        target = TARGETS.get((r["bench"], r["size"], r["scene"], r["threads"]))
        if r["bench"] == "camera" and r.get("renderer", "traversal") != "traversal":
            target = None  # the camera targets are the default renderer's
        figure += f" [{target}]" if target else ""
        lines.append(f"| {r['bench']} | {r['size']} | {r['scene']} | {r['threads']} | {figure} | "
                     f"{'; '.join(extra)} |")
    return "\n".join(lines)


def write_readme_table(rows: list[dict]) -> None:
    text = README.read_text() if README.is_file() else ""
    if TABLE_START not in text:
        return
    head, rest = text.split(TABLE_START, 1)
    _, tail = rest.split(TABLE_END, 1)
    README.write_text(f"{head}{TABLE_START}\n{table_markdown(rows)}\n{TABLE_END}{tail}")


#: The benchmark groups, in the order they run and their rows are kept.
GROUP_ORDER = ("step", "settled", "large", "startup", "node", "soak", "camera", "record",
               "live_view", "agents", "agents_node", "envs")


def main(argv: list[str] | None = None) -> int:
    from rclpy.utilities import remove_ros_args
    parser = argparse.ArgumentParser(prog="cellworld_bench", description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small sizes only (a smoke run)")
    parser.add_argument("--only", choices=GROUP_ORDER, action="append",
                        help="run only these groups (repeatable)")
    parser.add_argument("--output", type=Path, default=RESULTS)
    parser.add_argument("--no-readme", action="store_true", help="do not rewrite README's table")
    parser.add_argument("--table-only", action="store_true",
                        help="only rewrite README's table from the results file")
    args = parser.parse_args(remove_ros_args(argv if argv is not None else sys.argv)[1:])
    order = list(GROUP_ORDER)
    if args.table_only:
        write_readme_table(json.loads(args.output.read_text()))
        return 0
    groups = args.only or order
    table = load_element_table(config_dir() / "elements.yaml")
    rows: list[dict] = []
    runners = {"step": lambda: step_rows([64] if args.quick else [64, 128, 256], table),
               "settled": lambda: settled_rows(64 if args.quick else 256, table),
               "startup": lambda: startup_rows(args.quick), "node": lambda: node_rows(args.quick),
               "large": lambda: large_rows(args.quick, table, record, progress,
                                           None if args.quick else ROOT / "docs" / "cost_vs_activity.png"),
               "soak": lambda: soak_rows(args.quick),
               "record": lambda: _record_rows(args.quick),
               # the node rows first: after Open3D ran in this process, this process's
               # subscriptions received no images from the node (seen once, not understood)
               "camera": lambda: ([] if args.quick else camera_node_rows())
               + camera_rows(64 if args.quick else 128, table),
               "live_view": lambda: _live_view_rows(args.quick),
               "agents": lambda: agents_rows(args.quick, table, record, progress),
               "agents_node": lambda: agents_node_rows(args.quick, record, progress),
               "envs": lambda: envs_rows(args.quick, record, progress)}
    # a partial rerun keeps the other groups' rows; a full run keeps only those of groups that
    # fail in it (rows of groups this version no longer has are dropped, as before)
    earlier = [r for r in _read_results(args.output) if args.only or r.get("group") in order]
    done: list[str] = []
    failed: list[str] = []
    for group in order:
        if group not in groups:
            continue
        try:
            rows += [{**row, "group": group} for row in runners[group]()]
        except Exception:  # noqa: BLE001 - one group's failure must not lose the others' rows
            progress(f"group {group} failed; its earlier rows are kept:\n{traceback.format_exc()}")
            failed.append(group)
            continue
        done.append(group)
        # written after every group, so that a run that fails or is stopped later keeps what it
        # measured; the rows of groups not (yet) rerun stay as they were
        _write_results(args.output, _merged(earlier, rows, done, order))
    rows = _merged(earlier, rows, done, order)
    if done:
        progress(f"wrote {args.output}")
    if failed:  # the table is left as it was: it would mix in the failed groups' old rows
        progress(f"failed: {', '.join(failed)} (the README table is unchanged; rewrite it with "
                 "--table-only once they pass)")
        return 1
    if not args.no_readme and args.output == RESULTS:
        write_readme_table(rows)
    print(json.dumps(rows, indent=1))
    return 0


def _read_results(path: Path) -> list[dict]:
    """The rows of an earlier run, or none (with a warning) where the file cannot be read."""
    if not path.exists():
        return []
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        progress(f"ignoring {path}, which cannot be read ({exc}); its rows are not kept")
        return []


def _merged(earlier: list[dict], new: list[dict], done: list[str], order: list[str]) -> list[dict]:
    """The new rows of the groups ``done``, and the earlier rows of every other group."""
    kept = [r for r in earlier if r.get("group") not in done]

    def place(row: dict) -> int:  # rows of a group this version does not have go last
        group = row.get("group", "node")
        return order.index(group) if group in order else len(order)
    return sorted(kept + new, key=place)


def _write_results(path: Path, rows: list[dict]) -> None:
    """Write the results file atomically (a stopped run never leaves half a file)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.name + ".partial")
    partial.write_text(json.dumps(rows, indent=1) + "\n")
    os.replace(partial, path)


if __name__ == "__main__":
    sys.exit(main())

"""Benchmark rows of the live view (``cellworld_bench --only live_view``).

- frames: the live view serving the world to one and two Foxglove clients (the Node.js client
  of the tests), as the cloud and as the voxel grid, on the island and at 256^3: bytes per frame
  and the server's CPU per frame (process CPU while clients receive, less the same frames with
  none), run in this process on a node of its own with the node's own messages.
- latency: a 1 M-voxel cloud at 5 Hz, from publish to the client's receipt (median, worst),
  one and two clients.
- step: the live node's step rate with a client subscribed to every channel, against none.
"""

from __future__ import annotations

import json
import shutil
import statistics
import struct
import subprocess
import threading
import time

import numpy as np

from ..client import ROOT, Client, NodeProcess, free_port

JS = ROOT / "test" / "live_view" / "js"
FRAMES = 10
RATE_HZ = 5.0


def _js_ready() -> str:
    node = shutil.which("node")
    if not node or not shutil.which("npm"):
        msg = "the live_view benchmark needs Node.js and npm on PATH"
        raise RuntimeError(msg)
    if not (JS / "node_modules").is_dir():
        subprocess.run(["npm", "ci", "--no-audit", "--no-fund", "--loglevel=error"], cwd=JS,
                       check=True, capture_output=True)
    return node


class _Clients:
    """``count`` bench.js clients on ``topics``; ``finish()`` gives their figures."""

    def __init__(self, port: int, topics, count: int, niceness: int = 0) -> None:
        node = _js_ready()
        nice = ["nice", "-n", str(niceness)] if niceness else []
        self.procs = [subprocess.Popen([*nice, node, str(JS / "bench.js"),
                                        f"ws://127.0.0.1:{port}", json.dumps(topics)],
                                       stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
                      for _ in range(count)]
        for p in self.procs:
            assert json.loads(p.stdout.readline())["ready"]
        time.sleep(0.5)  # subscriptions settle (the latched frame arrives)

    def finish(self) -> list[dict]:
        return [json.loads(p.communicate("", timeout=60)[0].splitlines()[-1]) for p in self.procs]


def _in_process_view(size: int | None):
    """A node of its own with the island, its Outputs and a LiveView on a free port."""
    import rclpy
    from sensor_msgs.msg import PointCloud2

    from ..ros import parameters
    from ..ros.live_view import LiveView
    from ..ros.node import LATCHED
    from ..ros.outputs import Outputs
    from ..ros.served_world import ServedWorld

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("cellworld", context=context)
    values = {name: spec.default for name, spec in parameters.SPECS.items()}
    if size:
        values["world_size"] = [size] * 3
    served = ServedWorld(parameters.config_from_values(values))
    outputs = Outputs(node)
    outputs.add("points", PointCloud2, "~/points", LATCHED)
    port = free_port()
    view = LiveView.start(node, "127.0.0.1", port, world=served)
    view.mirror_outputs(outputs)
    stop = threading.Event()
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=lambda: [executor.spin_once(timeout_sec=0.05)
                                               for _ in iter(stop.is_set, True)])
    spinner.start()

    def close() -> None:
        stop.set()
        spinner.join(5)
        view.close()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return served, outputs, port, close


def _stamped(cloud: np.ndarray, nanoseconds: int) -> np.ndarray:
    """The serialized cloud with its header stamp set (a PointCloud2's stamp follows the
    encapsulation), still a buffer: it is published as the node publishes its clouds."""
    data = cloud.copy()
    struct.pack_into("<iI", data, 4, nanoseconds // 1_000_000_000, nanoseconds % 1_000_000_000)
    return data


def _publish_frames(outputs, cloud: np.ndarray, frames: int, wall_stamps: bool) -> float:
    """Publish ``frames`` clouds at RATE_HZ; the process CPU seconds it took."""
    start = time.process_time()
    for _ in range(frames):
        due = time.perf_counter() + 1.0 / RATE_HZ
        outputs.publish("points", _stamped(cloud, time.time_ns()) if wall_stamps else cloud)
        time.sleep(max(0.0, due - time.perf_counter()))
    time.sleep(0.5)  # the last frame leaves
    return time.process_time() - start


def frame_rows(record, progress, quick: bool) -> list[dict]:
    from ..ros import messages
    rows = []
    for size in ([None] if quick else [None, 256]):
        served, outputs, port, close = _in_process_view(size)
        try:
            world = served.state
            cells = max(world.shape)
            cloud = messages.point_cloud(world, served.table, "world", 0.05, "auto")
            idle_cpu = _publish_frames(outputs, cloud, FRAMES, False)
            for fmt, topic in (("cloud", "/cellworld/points"), ("voxel_grid", "/cellworld/voxel_grid")):
                for count in (1, 2):
                    progress(f"live view: {fmt} of the island at {list(world.shape)}, {count} client(s)")
                    clients = _Clients(port, [topic], count)
                    cpu = _publish_frames(outputs, cloud, FRAMES, False)
                    got = [c["topics"].get(topic, {"count": 0, "bytes": 0}) for c in clients.finish()]
                    frames = max(1, min(g["count"] for g in got))
                    rows.append(record(
                        "live_view", cells, f"island_{fmt}", 2, clients=count,
                        ms=round(1e3 * max(0.0, cpu - idle_cpu) / FRAMES, 2),
                        bytes_per_frame=round(sum(g["bytes"] for g in got) / max(1, sum(g["count"] for g in got))),
                        frames_received=f"{frames}/{FRAMES + 1}",
                        what=f"server CPU per frame (ms, over the same frames with no client), "
                             f"{fmt}, world {list(world.shape)}"))
        finally:
            close()
    return rows


def latency_rows(record, progress) -> list[dict]:
    import numpy as np

    from ..core import World
    from ..ros import messages
    served, outputs, port, close = _in_process_view(None)
    rows = []
    try:
        table = served.table
        full = World.fresh(np.full((128, 128, 64), table.id_of("stone"), np.uint8), table.size)
        cloud = messages.point_cloud(full, table, "world", 0.05, "all")  # 1 M voxels
        frames = 25
        idle_cpu = _publish_frames(outputs, cloud, frames, True)
        for count in (1, 2):
            progress(f"live view: latency of a 1 M-voxel cloud at {RATE_HZ:g} Hz, {count} client(s)")
            clients = _Clients(port, ["/cellworld/points"], count)
            cpu = _publish_frames(outputs, cloud, frames, True)
            latencies = [ms for c in clients.finish()
                         for ms in c["topics"]["/cellworld/points"]["latency_ms"][1:]]  # not the latched one
            rows.append(record("live_view", 128, "latency_1M", 2, clients=count,
                               ms=round(statistics.median(latencies), 2),
                               worst_ms=round(max(latencies), 2),
                               server_cpu_ms_per_frame=round(1e3 * max(0.0, cpu - idle_cpu) / frames, 2),
                               bytes_per_frame=len(cloud), frames_received=len(latencies),
                               what=f"1 M-voxel cloud at {RATE_HZ:g} Hz: publish to client "
                                    f"receipt (median; worst_ms)"))
    finally:
        close()
    return rows


#: What the shipped layout subscribes to (the voxel grid and the markers are hidden there).
LAYOUT_TOPICS = ["/cellworld/points", "/cellworld/camera_frames", "/diagnostics"]


#: The step-rate cases: (name, scene suffix, the client's topics, the client's niceness). A
#: client on the node's own two cores takes CPU from it whatever the node does; the niced one
#: stands for a viewer on another machine (it gets only what the node leaves).
STEP_CASES = (("every channel", "all", "*", 0),
              ("the layout's channels", "layout", None, 0),
              ("every channel, client at niceness 10", "all_client_niced", "*", 10))
#: Node paces of the paced rows (steps/s): the default, and ten times it. A client on every
#: channel there must leave the node its pace; flat out, its views share the cores with steps.
PACES_HZ = (20.0, 200.0)
FLAT_OUT_HZ = 5000.0


def step_rows(record, progress, rounds: int = 6) -> list[dict]:
    """The node's step rate with a client and without, in rounds, alternating (the machine is
    shared: one window says little); medians. Flat out with each of STEP_CASES, and at each of
    PACES_HZ with a client on every channel."""
    progress("live view: node step rate with a client (every channel; the layout's) and without")
    rows = []
    for pace, cases in ((FLAT_OUT_HZ, STEP_CASES),
                        *((pace, STEP_CASES[:1]) for pace in PACES_HZ)):
        rates = _step_rates(pace, cases, rounds)
        idle = statistics.median(rates["none"])
        for case, suffix, _, _ in cases:
            busy = statistics.median(rates[case])
            flat_out = pace == FLAT_OUT_HZ
            rows.append(record(
                "live_view", 128, "island_step_rate_" + suffix + (
                    "" if flat_out else f"_at_{pace:.0f}_hz"), 2,
                steps_per_s=round(busy, 1), without_client_steps_per_s=round(idle, 1),
                slowdown_percent=round(100 * (1 - busy / idle), 1),
                what=f"live node stepping {'as fast as it can' if flat_out else f'at {pace:.0f} Hz'}"
                     f": median of {len(rates[case])} 3 s windows with a Foxglove client "
                     f"(Node.js, on this machine) on {case} against {len(rates['none'])} "
                     f"without, alternating"))
    return rows


def _step_rates(pace: float, cases, rounds: int) -> dict[str, list[float]]:
    from diagnostic_msgs.msg import DiagnosticArray
    port = free_port()
    rates = {"none": [], **{case: [] for case, _, _, _ in cases}}
    with Client("cellworld_bench_live") as ros, NodeProcess(
            {"scene": "island", "step_rate_hz": pace, "live_view_port": port}):
        diag = ros.collect("/diagnostics", DiagnosticArray, qos=10)

        def window() -> list[float]:
            time.sleep(1.0)
            return [ros.step_rate(diag, 3.0)]
        for _ in range(rounds):
            rates["none"] += window()
            for case, _, topics, niceness in cases:
                clients = _Clients(port, topics or LAYOUT_TOPICS, 1, niceness)
                rates[case] += window()
                clients.finish()
    return rates


def live_view_rows(record, progress, quick: bool) -> list[dict]:
    return frame_rows(record, progress, quick) + latency_rows(record, progress) + \
        step_rows(record, progress)


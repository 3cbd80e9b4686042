"""``bench=agents_node``: the node stepping the island at 20 Hz with 8 agents, each driven at
20 Hz by a controller in another process and each with a 160x120 camera that process
subscribes to: the steps per second the node holds, the camera frames received per second per
agent, and the cmd_vel-to-odometry latency (median, worst).

The controller turns every agent left and right by turns (+-1 rad/s, a new sign every second,
the same command repeated at 20 Hz in between); the latency of a change is the time from its
first publish to the first odometry whose angular.z has the new sign (it includes the wait for
the next step, up to one step period).

The measured window starts once every kernel is in (the camera's compile on an empty cache
would share the cores with it) and the node steps at its pace. Beside the figures the row
gives the CPU the node and the controller used over that window (percent of one core) and the
load average at its start: on this 2-core host the controller takes about a quarter of a core,
not one of the two.

Run as part of ``cellworld_bench`` (the rows of :func:`agents_node_rows`), or alone:
``python -m cellworld_ros.tools.bench_agents_node [--quick]`` prints the row as JSON.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time

AGENTS = 8
CAMERA = (160, 120)
RATE_HZ = 20.0
TURN = 1.0  # rad/s


def node_parameters() -> dict:
    """The island with AGENTS agents dropped from high over its middle (they fall onto the
    terrain) and a mounted camera each."""
    params: dict = {"scene": "island", "step_rate_hz": RATE_HZ, "agents": [],
                    "cameras": [], "agent_cmd_timeout_s": 0.5}
    for i in range(AGENTS):
        name = f"a{i}"
        params["agents"].append(name)
        params[f"agents.{name}.position"] = [3.05 + 0.9 * i, 6.45 + 0.4 * (i % 2), 6.0]
        camera = f"eye{i}"
        params["cameras"].append(camera)
        params[f"cameras.{camera}.mount"] = name
        params[f"cameras.{camera}.width"], params[f"cameras.{camera}.height"] = CAMERA
    return params


def controller(seconds: float) -> None:
    """The controller process: drive every agent, watch its odometry and camera; prints one
    JSON line (latencies in ms, frames per agent)."""
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Image

    from ..client import LATCHED, Client
    names = [f"a{i}" for i in range(AGENTS)]
    with Client("bench_agents_controller") as client:
        node = client.node
        commands = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        publishers = {n: node.create_publisher(Twist, f"/cellworld/agents/{n}/cmd_vel",
                                               commands) for n in names}
        frames = {n: 0 for n in names}
        changed_at: dict[str, tuple[float, float] | None] = {n: None for n in names}
        latencies: list[float] = []

        def on_odom(name: str, msg) -> None:
            pending = changed_at[name]
            if pending is not None and msg.twist.twist.angular.z * pending[1] > 0:
                latencies.append(time.perf_counter() - pending[0])
                changed_at[name] = None

        def on_image(name: str, _msg) -> None:
            frames[name] += 1
        for i, n in enumerate(names):
            node.create_subscription(Odometry, f"/cellworld/agents/{n}/odom",
                                     lambda m, n=n: on_odom(n, m), 10)
            node.create_subscription(Image, f"/cellworld/camera/eye{i}/image_raw",
                                     lambda m, n=n: on_image(n, m), LATCHED)
        deadline = time.time() + 30
        while time.time() < deadline and any(
                p.get_subscription_count() == 0 for p in publishers.values()):
            time.sleep(0.05)
        time.sleep(1.0)
        for n in names:
            frames[n] = 0
        start = time.perf_counter()
        sign, flipped, tick = 1.0, start, 0
        while time.perf_counter() - start < seconds:
            now = time.perf_counter()
            if now - flipped >= 1.0:
                sign, flipped = -sign, now
                for n in names:
                    changed_at[n] = (now, sign)
            msg = Twist()
            msg.angular.z = sign * TURN
            for p in publishers.values():
                p.publish(msg)
            tick += 1
            time.sleep(max(0.0, start + tick / RATE_HZ - time.perf_counter()))
        elapsed = time.perf_counter() - start
    print(json.dumps({"latencies_ms": [1e3 * v for v in latencies],
                      "frames_per_s": {n: frames[n] / elapsed for n in names},
                      "seconds": elapsed}), flush=True)


def _cpu_s(pid: int) -> float | None:
    """CPU seconds (user + system) process ``pid`` has used so far (None: not Linux)."""
    try:
        fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()  # noqa: SIM115
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _percent(before: float | None, after: float | None, seconds: float) -> float | None:
    """CPU used over ``seconds``, in percent of one core."""
    if before is None or after is None:
        return None
    return round(100.0 * (after - before) / seconds, 1)


def _wait_for_log(node, line: str, timeout: float) -> None:
    deadline = time.time() + timeout
    while line not in node.output():
        if time.time() > deadline:
            msg = f"the node did not log {line!r} within {timeout:.0f} s:\n{node.output()}"
            raise RuntimeError(msg)
        time.sleep(0.1)


def agents_node_rows(quick: bool, record, progress) -> list[dict]:
    from diagnostic_msgs.msg import DiagnosticArray

    from ..client import Client, NodeProcess
    seconds = 10.0 if quick else 30.0
    progress(f"agents_node: island, {AGENTS} agents with a {CAMERA[0]}x{CAMERA[1]} camera "
             f"each, driven at {RATE_HZ:g} Hz for {seconds:.0f} s")
    with NodeProcess(node_parameters()) as node:
        with Client("bench_agents_watch") as client:
            diagnostics = client.collect("/diagnostics", DiagnosticArray, qos=10)
            # the steady state: every kernel in (on an empty cache the camera's and the
            # others' compile goes on for seconds after stepping starts, on the same cores) and
            # stepping at its pace
            _wait_for_log(node, "other kernels loaded", timeout=300)
            client.wait_for(diagnostics, timeout=300, where=lambda m: float(
                {kv.key: kv.value for kv in m.status[0].values}["step_rate_hz"]) > 10.0)
            drive = subprocess.Popen(
                [sys.executable, "-c", "from cellworld_ros.tools.bench_agents_node import "
                 f"controller; controller({seconds})"], stdout=subprocess.PIPE, text=True,
                env=os.environ.copy())
            time.sleep(3.0)  # the controller is up and subscribed
            load = os.getloadavg()[0]
            cpu = {"node": node.proc.pid, "controller": drive.pid}
            before, start = {k: _cpu_s(pid) for k, pid in cpu.items()}, time.perf_counter()
            steps_per_s = client.step_rate(diagnostics, seconds - 5.0)
            cpu = {k: _percent(before[k], _cpu_s(pid), time.perf_counter() - start)
                   for k, pid in cpu.items()}
            out, _ = drive.communicate(timeout=seconds + 120)
    result = json.loads(out.strip().splitlines()[-1])
    latencies = result["latencies_ms"]
    frames = list(result["frames_per_s"].values())
    return [record(
        "agents_node", 128, "island_8_agents_20hz", 2, steps_per_s=round(steps_per_s, 2),
        camera_frames_per_s_per_agent=round(statistics.mean(frames), 2),
        camera_frames_per_s_min=round(min(frames), 2),
        cmd_to_odom_ms_median=round(statistics.median(latencies), 1) if latencies else None,
        cmd_to_odom_ms_worst=round(max(latencies), 1) if latencies else None,
        command_changes=len(latencies),
        node_cpu_percent=cpu["node"], controller_cpu_percent=cpu["controller"],
        load_average=round(load, 2),
        what=f"node at {RATE_HZ:g} Hz (target >= 19.8 steps/s held), {AGENTS} agents driven at "
             f"{RATE_HZ:g} Hz from another process, a {CAMERA[0]}x{CAMERA[1]} camera each "
             f"subscribed; latency: a command change's first publish to the first odometry "
             f"showing it")]


def main(argv: list[str] | None = None) -> int:
    from .bench import record
    args = sys.argv[1:] if argv is None else argv
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    for row in agents_node_rows("--quick" in args, record,
                                lambda text: print(f"[bench] {text}", file=sys.stderr)):
        print(json.dumps(row))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""A second machine: the node in one network namespace, a controller in another, joined by a
veth pair (192.0.2.1/24 and 192.0.2.2/24, the documentation range), so that DDS has to cross a
network interface. Fast DDS is given a UDPv4-only profile in both (the namespaces share
/dev/shm: this rules its shared-memory transport out; with the node's own profile, shared memory
and UDP, Fast DDS 2.14 was seen to use the veth too, and with the two ends in different subnets
the controller reached nothing). The controller
spawns an agent, drives it, digs with it, and receives its odometry and its camera's image; the
veth's counters show that the bytes crossed it.

Needs root and iproute2 (CI has both); elsewhere it skips, saying why."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time

import pytest

from cellworld_ros.client import NODE_COMMAND, NodeProcess
from fastdds import UDP_ONLY

PID = os.getpid() % 100000
SIM, CONTROL = f"cw{PID}sim", f"cw{PID}ctl"  # the two "machines"
SIM_IF, CONTROL_IF = f"cw{PID}a", f"cw{PID}b"  # interface names: at most 15 characters
SIM_ADDRESS, CONTROL_ADDRESS = "192.0.2.1", "192.0.2.2"
CAMERA = (160, 120)

#: The controller, run in its own namespace: prints one JSON line of what it did and got.
CONTROLLER = r"""
import json, math, time
import yaml
from geometry_msgs.msg import Twist, Vector3
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Image
from std_msgs.msg import String
from cellworld_ros.client import Client

out = {}
with Client("remote_controller") as c:
    r = c.edit("/cellworld/spawn_agent", name="remote", position=[0.45, 0.85, 0.0], yaw=0.0)
    out["spawn"] = r.reason if r.successful else "refused: " + r.reason
    odom = c.collect("/cellworld/agents/remote/odom", Odometry, qos=10)
    images = c.collect("/cellworld/camera/remote_eye/image_raw", Image)
    states = c.collect("/cellworld/agents/remote/state", String)
    first = c.wait_for(odom, timeout=60)
    pub = c.publisher("/cellworld/agents/remote/cmd_vel", Twist, timeout=30.0)
    for _ in range(30):  # turn on the spot, 1.5 s at 20 Hz
        pub.publish(Twist(angular=Vector3(z=1.0)))
        time.sleep(0.05)
    for _ in range(3):
        pub.publish(Twist())
    q0 = first.pose.pose.orientation
    turned = c.wait_for(odom, timeout=30, where=lambda m: abs(
        math.remainder(2 * math.atan2(m.pose.pose.orientation.z, m.pose.pose.orientation.w)
                       - 2 * math.atan2(q0.z, q0.w), math.tau)) > 0.5)
    out["yaw"] = 2 * math.atan2(turned.pose.pose.orientation.z, turned.pose.pose.orientation.w)
    time.sleep(0.5)
    c.wait_for(states, timeout=30)
    state = yaml.safe_load(states[-1].data)  # the latest: after the turn
    lo = state["cells"][0]
    front = [lo[0] + state["front"][0], lo[1] + state["front"][1], lo[2]]
    r = c.edit("/cellworld/spawn", cells=front, element="sand")
    out["sand"] = r.reason
    r = c.edit("/cellworld/agents/remote/dig", target="front", count=1)
    out["dig"] = r.reason if r.successful else "refused: " + r.reason
    image = c.wait_for(images, timeout=60)
    out["image"] = [image.width, image.height, image.encoding, len(image.data)]
    out["received_bytes"] = sum(len(m.data) for m in images)
print(json.dumps(out), flush=True)
"""


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, timeout=30)


def _skip_reason() -> str | None:
    if os.geteuid() != 0:
        return "needs root for network namespaces (ip netns add); CI runs as root"
    if shutil.which("ip") is None:
        return "needs iproute2 (the ip command; ./dev setup installs it)"
    probe = f"cw{PID}probe"
    result = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True,
                            timeout=30)
    if result.returncode != 0:
        return f"ip netns add does not work here: {result.stderr.strip()}"
    subprocess.run(["ip", "netns", "delete", probe], capture_output=True, timeout=30)
    return None


def _rx_bytes(namespace: str, interface: str) -> int:
    shown = subprocess.run(["ip", "-n", namespace, "-s", "-j", "link", "show", interface],
                           check=True, capture_output=True, text=True, timeout=30).stdout
    return int(json.loads(shown)[0]["stats64"]["rx"]["bytes"])


@pytest.fixture
def two_machines(tmp_path):
    reason = _skip_reason()
    if reason:
        pytest.skip(reason)
    try:
        for namespace in (SIM, CONTROL):
            _ip("netns", "add", namespace)
        _ip("link", "add", SIM_IF, "type", "veth", "peer", "name", CONTROL_IF)
        for namespace, interface, address in ((SIM, SIM_IF, SIM_ADDRESS),
                                              (CONTROL, CONTROL_IF, CONTROL_ADDRESS)):
            _ip("link", "set", interface, "netns", namespace)
            _ip("-n", namespace, "addr", "add", f"{address}/24", "dev", interface)
            _ip("-n", namespace, "link", "set", interface, "up")
            _ip("-n", namespace, "link", "set", "lo", "up")
            # DDS discovery is multicast: it leaves by the veth, the only way out
            _ip("-n", namespace, "route", "add", "224.0.0.0/4", "dev", interface)
        profile = tmp_path / "udp_only.xml"
        profile.write_text(UDP_ONLY)
        env = {k: v for k, v in os.environ.items() if k not in ("ROS_LOCALHOST_ONLY",
                                                                "FASTDDS_DEFAULT_PROFILES_FILE")}
        env.update(ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET", FASTRTPS_DEFAULT_PROFILES_FILE=str(
            profile), ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", "0"))
        yield env
    finally:  # deleting a namespace deletes its end of the veth, and so the pair
        for namespace in (SIM, CONTROL):
            subprocess.run(["ip", "netns", "delete", namespace], capture_output=True, timeout=30)


def test_a_controller_on_another_machine_drives_digs_and_sees(two_machines):
    env = two_machines
    params = {"scene": "empty_box", "world_size": [16, 16, 12], "points_rate_hz": 2.0,
              "cameras": ["remote_eye"], "cameras.remote_eye.mount": "remote",
              "cameras.remote_eye.width": CAMERA[0], "cameras.remote_eye.height": CAMERA[1]}
    node = NodeProcess(params, command=["ip", "netns", "exec", SIM, *NODE_COMMAND], env=env)
    try:
        # a node still compiling its other kernels (a cold cache: minutes here) answers late
        deadline = time.time() + 600
        while "other kernels loaded" not in node.output() and time.time() < deadline:
            time.sleep(0.2)
        before = _rx_bytes(CONTROL, CONTROL_IF)
        result = subprocess.run(["ip", "netns", "exec", CONTROL, sys.executable, "-c", CONTROLLER],
                                capture_output=True, text=True, timeout=300, env=env)
        received = _rx_bytes(CONTROL, CONTROL_IF) - before
    finally:
        node.stop()
    assert result.returncode == 0, result.stdout + result.stderr + node.output()[-3000:]
    out = json.loads(result.stdout.strip().splitlines()[-1])
    assert out["spawn"].startswith("spawned 'remote' cells=4,8,0..4,8,1"), out
    assert abs(out["yaw"]) > 0.5, out
    assert out["sand"].startswith("changed=1"), out
    assert out["dig"].startswith("dug=1 placed=0 carried=1 sand=1"), out
    assert out["image"] == [CAMERA[0], CAMERA[1], "rgb8", CAMERA[0] * CAMERA[1] * 3], out
    # the images alone crossed the veth: nothing else joins the two namespaces
    assert received >= out["received_bytes"] > 0, (received, out)

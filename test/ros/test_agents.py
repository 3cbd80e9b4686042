"""Agents on ROS from a client in another process: spawn, drive by cmd_vel, odometry and state,
dig and place, remove, reset, a mounted camera, and every bad input refused or ignored with the
node running on and its ledger balanced (msg_conventions/agents.md)."""

from __future__ import annotations

import math
import time

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterEvent
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
from rclpy.parameter import Parameter
from std_msgs.msg import String
from std_srvs.srv import Trigger

from cellworld_ros.client import Client, NodeProcess, parameter_messages, reason_value
from cellworld_ros.ros.node import EDITS_QOS

VOXEL, PERIOD = 0.1, 0.05  # empty_box's cells; the default step period
TIMEOUT_S = 0.4  # agent_cmd_timeout_s where a test needs the timeout (5 s otherwise)


@pytest.fixture(scope="module")
def node(tmp_path_factory):
    # a paused 16 x 16 x 12 box with one agent from the parameters and a camera on it
    worlds = tmp_path_factory.mktemp("worlds")
    with NodeProcess({"scene": "empty_box", "world_size": [16, 16, 12], "start_paused": True,
                      "worlds_dir": str(worlds),
                      "agent_cmd_timeout_s": 5.0, "agents": ["walker"],
                      "agents.walker.position": [0.25, 0.25, 0.0],
                      "cameras": ["eye"], "cameras.eye.mount": "walker",
                      "cameras.eye.width": 32, "cameras.eye.height": 24}) as process:
        with Client("agents_warm_up") as client:  # the first step may load kernels
            request = SetParametersAtomically.Request(parameters=parameter_messages({"steps": 1}))
            client.call("/cellworld/step_simulation", SetParametersAtomically, request,
                        timeout=300)
        yield process


def set_timeout(client, seconds: float) -> None:
    reply = client.call("/cellworld/set_parameters", SetParameters, SetParameters.Request(
        parameters=[Parameter("agent_cmd_timeout_s", value=seconds).to_parameter_msg()]))
    assert reply.results[0].successful, reply.results[0].reason


def diagnostics(client) -> dict[str, str]:
    received = client.collect("/diagnostics", DiagnosticArray, qos=10)
    msg = client.next_message(received, timeout=5)
    client.stop_collecting(received)
    return {kv.key: kv.value for kv in msg.status[0].values}


def step(client, steps: int = 1) -> str:
    r = client.edit("/cellworld/step_simulation", steps=steps)
    assert r.successful, r.reason
    return r.reason


def latest_state(client, name: str, where=lambda d: True, timeout: float = 10.0) -> dict:
    received = client.collect(f"/cellworld/agents/{name}/state", String)
    deadline = time.time() + timeout
    try:
        while time.time() < deadline:
            if received and where(yaml.safe_load(received[-1].data)):
                return yaml.safe_load(received[-1].data)
            time.sleep(0.02)
    finally:
        client.stop_collecting(received)
    msg = f"no state of {name} as wanted in {timeout} s: {received[-1].data if received else None}"
    raise TimeoutError(msg)


def command_publisher(client, name: str):
    return client.publisher(f"/cellworld/agents/{name}/cmd_vel", Twist)


def twist(x=0.0, y=0.0, z=0.0, yaw_rate=0.0) -> Twist:
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.z = x, y, z, yaw_rate
    return msg


def command_edits(edits, name: str) -> list:
    return [e for e in edits if e.node == f"agents/{name}/cmd_vel"]


def outcome(event) -> dict:
    return {p.name: p.value.string_value if p.value.type == 4 else p.value.integer_value
            for p in event.changed_parameters}


def request(event) -> dict:
    return {p.name: p.value.bool_value if p.value.type == 1 else p.value.integer_value
            for p in event.new_parameters}


def graph(client) -> tuple[set, set]:
    node = client.node
    topics = {n for n, _ in node.get_publisher_names_and_types_by_node("cellworld", "/")}
    services = {n for n, _ in node.get_service_names_and_types_by_node("cellworld", "/")}
    return topics, services


def wait_graph(client, present: set, absent: set = frozenset(), timeout: float = 10.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        topics, services = graph(client)
        names = topics | services
        if present <= names and not absent & names:
            return
        time.sleep(0.1)
    topics, services = graph(client)
    assert present <= topics | services and not absent & (topics | services)


def test_spawn_drive_and_odometry_one_edit_per_command_change(node, client):
    edits = client.collect("/cellworld/edits", ParameterEvent, qos=EDITS_QOS)
    r = client.edit("/cellworld/spawn_agent", name="rover", position=[0.85, 0.85, 0.0],
                    yaw=0.0)
    assert r.successful, r.reason
    assert "cells=8,8,0..8,8,1" in r.reason
    spawn = client.wait_for(edits, where=lambda e: e.node == "spawn_agent")
    assert outcome(spawn)["state_hash"] == reason_value(r.reason, "state_hash")
    wait_graph(client, {"/cellworld/agents/rover/odom", "/cellworld/agents/rover/state",
                        "/cellworld/agents/rover/dig", "/cellworld/agents/rover/place"})
    state = latest_state(client, "rover")
    assert state["cells"] == [[8, 8, 0], [8, 8, 1]] and state["base_link"] == [0.85, 0.85, 0.0]

    odometry = client.collect("/cellworld/agents/rover/odom", Odometry, qos=10)
    publisher = command_publisher(client, "rover")
    # 1 m/s forward = 0.5 cells a step; the same command three times is one command edit
    for _ in range(3):
        publisher.publish(twist(x=1.0))
        time.sleep(0.02)
    step(client, 4)
    publisher.publish(twist(x=1.0))
    time.sleep(0.05)
    step(client, 2)
    changes = command_edits(edits, "rover")
    assert len(changes) == 1, [request(e) for e in changes]
    assert request(changes[0]) == {"forward": 32768, "lateral": 0, "turn": 0, "jump": False}
    assert outcome(changes[0])["cause"] == "cmd_vel"
    state = latest_state(client, "rover", lambda d: d["cells"][0][0] == 11)
    assert state["cells"] == [[11, 8, 0], [11, 8, 1]]  # 6 steps of half a cell
    last = client.wait_for(odometry, where=lambda m: abs(m.pose.pose.position.x - 1.15) < 1e-9)
    assert last.header.frame_id == "world" and last.child_frame_id == "rover/base_link"
    assert last.pose.pose.position.y == pytest.approx(0.85) and last.pose.pose.position.z == 0.0
    assert last.pose.pose.orientation.w == pytest.approx(1.0)
    # the last step moved one cell: 0.1 m in 0.05 s along the body's x
    assert last.twist.twist.linear.x == pytest.approx(2.0) and last.twist.twist.linear.y == 0.0
    assert list(last.pose.covariance) == [0.0] * 36

    # turning: odometry's yaw and angular.z follow (a quarter turn in 8 steps)
    rate = math.tau / 32 / PERIOD  # 1/32 turn a step: 2048 units of 1/65536 turn
    publisher.publish(twist(yaw_rate=rate))
    time.sleep(0.05)
    step(client, 8)
    state = latest_state(client, "rover", lambda d: d["yaw_fixed"] == 16384)
    assert state["front"] == [0, 1]
    turned = client.wait_for(odometry, where=lambda m: m.pose.pose.orientation.z > 0.7)
    assert turned.twist.twist.angular.z == pytest.approx(rate)
    assert len(command_edits(edits, "rover")) == 2

    # a silent controller: after agent_cmd_timeout_s the next step stops the agent
    set_timeout(client, TIMEOUT_S)
    time.sleep(TIMEOUT_S + 0.2)
    step(client, 3)
    stop = client.wait_for(edits, count=3, where=lambda e: e.node == "agents/rover/cmd_vel")[-1]
    assert outcome(stop)["cause"] == "timeout"
    assert request(stop) == {"forward": 0, "lateral": 0, "turn": 0, "jump": False}
    state = latest_state(client, "rover")
    step(client, 3)
    assert latest_state(client, "rover")["cells"] == state["cells"]
    assert len(command_edits(edits, "rover")) == 3
    set_timeout(client, 5.0)


def test_dig_and_place_keep_the_ledger(node, client):
    r = client.edit("/cellworld/spawn_agent", name="digger", position=[1.25, 0.25, 0.0])
    assert r.successful, r.reason
    # sand in front of it (+x), two cells high
    assert client.edit("/cellworld/spawn", cells=[13, 2, 0, 13, 2, 1], element="sand").successful
    r = client.edit("/cellworld/agents/digger/dig", target="front", count=5)
    assert r.successful, r.reason
    assert r.reason.startswith("dug=2 placed=0 carried=2 sand=2"), r.reason
    state = latest_state(client, "digger", lambda d: d["carried"])
    assert state["carried"] == {"sand": 2} and state["last_tool"]["dug"] == 2
    r = client.edit("/cellworld/agents/digger/place", target="front", count=1, element="sand")
    assert r.successful and r.reason.startswith("dug=0 placed=1 carried=1"), r.reason
    values = diagnostics(client)
    assert values["ledger_balanced"] == "True"
    assert values["ledger.sand.carried"] == "1" and values["ledger.sand.current"] == "1"
    assert values["agent.digger.carried.sand"] == "1"
    assert "digger" in values["agents"].split(", ")


BAD_SPAWNS = [
    ({"name": "bad", "position": [float("nan"), 0.5, 0.0]}, "finite"),
    ({"name": "bad", "position": [0.5, float("inf"), 0.0]}, "finite"),
    ({"name": "bad", "position": [0.55, 0.55, 0.0], "yaw": float("inf")}, "finite"),
    ({"name": "9lives", "position": [0.55, 0.55, 0.0]}, "not valid"),
    ({"name": "bad/name", "position": [0.55, 0.55, 0.0]}, "not valid"),
    ({"name": "walker", "position": [0.55, 0.55, 0.0]}, "exists"),
    # walker's body is there
    ({"name": "bad", "position": [0.25, 0.25, 0.0]}, "holds agent; every body cell must be vacuum"),
    ({"name": "bad", "position": [5.0, 5.0, 0.0]}, "outside"),
    ({"position": [0.55, 0.55, 0.0]}, "needs name"),
    ({"name": "bad"}, "needs position"),
    ({"name": "bad", "position": [0.55, 0.55]}, "3 numbers"),
]


def test_bad_requests_are_refused_with_the_reason(node, client):
    edits = client.collect("/cellworld/edits", ParameterEvent, qos=EDITS_QOS)
    client.wait_for(edits)
    time.sleep(0.5)  # the latched history
    before = len(edits)
    for params, reason in BAD_SPAWNS:
        r = client.edit("/cellworld/spawn_agent", **params)
        assert not r.successful and reason in r.reason, (params, r.reason)
    r = client.edit("/cellworld/remove_agent", name="nobody")
    assert not r.successful and "no agent named 'nobody'" in r.reason, r.reason
    dig = "/cellworld/agents/walker/dig"
    for params, reason in [({"target": "sideways"}, "unknown target 'sideways'"),
                           ({"count": 0}, "count"), ({"count": 10**9}, "count"),
                           ({"target": "front", "box": [0, 0, 0, 1, 1, 1]}, "not both"),
                           ({"stuff": 1}, "unknown parameter 'stuff'")]:
        r = client.edit(dig, **params)
        assert not r.successful and reason in r.reason, (params, r.reason)
    r = client.edit("/cellworld/agents/walker/place", element="lava")
    assert not r.successful and "carries no lava" in r.reason, r.reason
    time.sleep(0.3)
    assert len(edits) == before  # a refusal is no edit
    assert diagnostics(client)["ledger_balanced"] == "True"


def test_bad_commands_are_ignored_with_one_warning(node, client):
    publisher = command_publisher(client, "walker")
    start = latest_state(client, "walker")
    for bad in (twist(x=float("nan")), twist(yaw_rate=float("inf")), twist(y=-float("inf"))):
        publisher.publish(bad)
        time.sleep(0.05)
    step(client, 2)
    assert latest_state(client, "walker")["cells"] == start["cells"]
    log = node.output()
    assert log.count("cmd_vel with non-finite") == 1, log[-2000:]
    assert "agent 'walker'" in log
    assert diagnostics(client)["ledger_balanced"] == "True"


def test_a_spawn_and_a_removal_leave_the_other_agents_driving(node, client):
    edits = client.collect("/cellworld/edits", ParameterEvent, qos=EDITS_QOS)
    publisher = command_publisher(client, "walker")
    publisher.publish(twist(yaw_rate=math.tau / 64 / PERIOD))  # a turn: the body stays put
    time.sleep(0.05)
    step(client)
    client.wait_for(edits, where=lambda e: e.node == "agents/walker/cmd_vel"
                    and request(e)["turn"] == 1024)
    time.sleep(0.3)
    before = len(command_edits(edits, "walker"))
    assert client.edit("/cellworld/spawn_agent", name="passer",
                       position=[1.25, 1.25, 0.0]).successful
    step(client, 2)
    assert client.edit("/cellworld/remove_agent", name="passer").successful
    step(client, 2)
    time.sleep(0.3)
    assert len(command_edits(edits, "walker")) == before  # no stop in between
    assert latest_state(client, "walker", lambda d: d["yaw_fixed"] == 5 * 1024)
    for back in (twist(yaw_rate=-5 * math.tau / 64 / PERIOD), twist()):  # yaw 0 again
        publisher.publish(back)
        time.sleep(0.05)
        step(client)
    assert latest_state(client, "walker", lambda d: d["yaw_fixed"] == 0)


def test_mounted_camera_follows_its_agent_and_ignores_set_pose(node, client):
    poses = client.collect("/cellworld/camera/eye/pose", PoseStamped)
    first = client.wait_for(poses)
    publisher = command_publisher(client, "walker")
    publisher.publish(twist(y=2.0))  # one cell a step to the left (+y)
    time.sleep(0.05)
    step(client, 2)
    moved = client.wait_for(poses, where=lambda m: m.pose.position.y > first.pose.position.y
                            + 1.5 * VOXEL)
    assert moved.pose.position.x == pytest.approx(first.pose.position.x)
    setter = client.node.create_publisher(PoseStamped, "/cellworld/camera/eye/set_pose", 10)
    time.sleep(0.5)
    for _ in range(2):
        setter.publish(PoseStamped(header=moved.header, pose=first.pose))
        time.sleep(0.1)
    time.sleep(0.3)
    assert node.output().count("camera 'eye' is mounted on agent 'walker'") == 1
    assert poses[-1].pose.position.y == moved.pose.position.y


def test_remove_reset_and_the_agents_topics(node, client):
    assert client.edit("/cellworld/spawn_agent", name="temp",
                       position=[0.55, 1.25, 0.0]).successful
    wait_graph(client, {"/cellworld/agents/temp/dig"})
    r = client.edit("/cellworld/remove_agent", name="temp")
    assert r.successful and r.reason.startswith("dug=0 placed=0 carried=0"), r.reason
    wait_graph(client, set(), {"/cellworld/agents/temp/dig", "/cellworld/agents/temp/odom"})
    # reset: the parameters' agent at its initial pose, empty-handed; spawned ones go
    reset = client.call("/cellworld/reset_simulation", Trigger)
    assert reset.success, reset.message
    state = latest_state(client, "walker", lambda d: d["cells"][0] == [2, 2, 0])
    assert state["carried"] == {} and state["yaw"] == 0.0
    wait_graph(client, {"/cellworld/agents/walker/dig"},
               {"/cellworld/agents/rover/dig", "/cellworld/agents/digger/odom"})
    values = diagnostics(client)
    assert values["agents"] == "walker" and values["ledger_balanced"] == "True"
    # a snapshot holds its agents: loading it brings back exactly those, topics and all
    assert client.edit("/cellworld/save_world", name="with_walker").successful
    assert client.edit("/cellworld/spawn_agent", name="later",
                       position=[0.55, 1.25, 0.0]).successful
    assert client.edit("/cellworld/remove_agent", name="walker").successful
    wait_graph(client, {"/cellworld/agents/later/odom"}, {"/cellworld/agents/walker/odom"})
    r = client.edit("/cellworld/load_world", name="with_walker")
    assert r.successful, r.reason
    wait_graph(client, {"/cellworld/agents/walker/odom"}, {"/cellworld/agents/later/odom"})
    assert latest_state(client, "walker")["cells"][0] == [2, 2, 0]

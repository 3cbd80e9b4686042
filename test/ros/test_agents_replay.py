"""``cellworld replay`` of a recording in which agents drove, dug and placed: every state hash
reproduced offline; a command change dropped from the bag is caught (msg_conventions/agents.md,
"Edits")."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from geometry_msgs.msg import Twist
from rosgraph_msgs.msg import Clock

from cellworld_ros.client import Client, reason_value

from cli_helpers import STORE, Recording, cellworld, rewrite, rosbags_messages, start_node

EDITS = "/cellworld/edits"


#: An empty box with an agent of its own (the scene's agents come before the parameters').
SCENE = """description: an empty box with an agent standing in a corner (test)
size: [24, 24, 16]
voxel_size: 0.1
origin: [0.0, 0.0, 0.0]
seed: 0
fills: []
agents:
  - {name: rock, cell: [20, 20, 0], yaw: 1.5707963}
"""


@pytest.fixture(scope="module")
def node(tmp_path_factory):
    worlds = tmp_path_factory.mktemp("worlds")
    scene = worlds / "box_with_rock.yaml"
    scene.write_text(SCENE)
    with start_node(worlds, scene=str(scene), world_size=[24, 24, 16], start_paused=False,
                    agents=["scout"],
                    **{"agents.scout.position": [0.25, 0.25, 0.0]}) as process:
        yield process


def drive(publisher, seconds: float, x=0.0, y=0.0, z=0.0, yaw_rate=0.0) -> None:
    """A controller at 20 Hz: the same command every 50 ms."""
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.z = x, y, z, yaw_rate
    end = time.time() + seconds
    while time.time() < end:
        publisher.publish(msg)
        time.sleep(0.05)


def publisher_of(client, name: str):
    return client.publisher(f"/cellworld/agents/{name}/cmd_vel", Twist)


@pytest.fixture(scope="module")
def recorded(node, tmp_path_factory):
    """A bag of a running node: a parameter agent drives, a spawned one digs, places, drives,
    jumps and is removed; the controllers stop and time out."""
    bag = tmp_path_factory.mktemp("agents") / "drive"
    with Client("agents_replay_test") as client:
        # the first steps with an agent may load kernels (minutes on a cold cache): wait
        # until the node steps at its pace
        clock = client.collect("/clock", Clock, qos=10)
        client.wait_for(clock, where=lambda m: m.clock.sec >= 1, timeout=300)
        deadline = time.time() + 60
        publisher_of(client, "rock")  # the scene's agent is served too
        scout = publisher_of(client, "scout")
        recording = Recording(bag, "--quiet")
        try:
            r = client.edit("/cellworld/spawn_agent", name="digger", position=[1.05, 1.05, 0.0])
            assert r.successful, r.reason
            r = client.edit("/cellworld/spawn", cells=[11, 10, 0, 11, 10, 1], element="sand")
            assert r.successful, r.reason
            r = client.edit("/cellworld/agents/digger/dig", target="front", count=2)
            # (the node runs: the upper sand cell may have slid off the lower one by now)
            assert r.successful and int(reason_value(r.reason, "dug")) >= 1, r.reason
            drive(scout, 1.0, x=0.6, yaw_rate=0.8)
            drive(scout, 0.5, y=0.4)
            digger = publisher_of(client, "digger")
            drive(digger, 0.4, x=0.5)
            r = client.edit("/cellworld/agents/digger/place", target="front", count=1)
            assert r.successful and r.reason.startswith("dug=0 placed=1"), r.reason
            drive(digger, 0.3, z=1.0)
            time.sleep(0.8)  # both controllers silent: timeouts stop them
            r = client.edit("/cellworld/remove_agent", name="digger")
            assert r.successful, r.reason
            assert time.time() < deadline
            time.sleep(2.2)  # two more /diagnostics
            code, _, err = recording.stop()
        finally:  # a failed step above must not leave the recorder running
            if recording.proc.poll() is None:
                recording.proc.kill()
                recording.proc.wait()
        assert code == 0, err
    return bag


def edits_of(bag: Path) -> list:
    return [STORE.deserialize_cdr(d, "rcl_interfaces/msg/ParameterEvent")
            for d in rosbags_messages(bag)[EDITS]]


def _int(event, name: str) -> int:
    return next(p.value.integer_value for p in event.changed_parameters if p.name == name)


def test_replay_reproduces_every_hash_of_a_run_with_agents(recorded):
    events = edits_of(recorded)
    services = [e.node for e in events]
    # scout: two commands and a timeout stop; digger: forward, jump, stop, and a timeout stop
    # between the two where the place call took longer than the timeout on a busy host; the
    # 20 Hz repeats (50 messages) made no edits of their own
    for name in ("scout", "digger"):
        commands = [e for e in events if e.node == f"agents/{name}/cmd_vel"]
        assert 3 <= len(commands) <= 4, services
        last = {p.name: p.value.string_value for p in commands[-1].changed_parameters}
        assert last["cause"] == "timeout"
    for needed in ("spawn_agent", "agents/digger/dig", "agents/digger/place", "remove_agent"):
        assert needed in services
    result = cellworld("replay", str(recorded), timeout=300)  # may compile kernels
    assert result.returncode == 0, result.stdout + result.stderr
    assert "every hash identical" in result.stdout.splitlines()[-1]


def test_a_dropped_command_change_is_caught(recorded, tmp_path):
    events = edits_of(recorded)
    dropped = next(e for e in events if e.node == "agents/scout/cmd_vel")  # scout's first
    seq = _int(dropped, "seq")

    def drop(event):
        return None if _int(event, "seq") == seq else event
    rewrite(recorded, tmp_path / "gap", EDITS, drop)
    result = cellworld("replay", str(tmp_path / "gap"), timeout=300)
    assert result.returncode == 1, result.stdout
    assert f"expected edit seq {seq}, next recorded is seq {seq + 1}" in result.stderr

    # dropped and the later ones renumbered: the hashes catch it (the next edit or the next
    # /diagnostics after the step it acted on)
    def drop_and_renumber(event):
        number = _int(event, "seq")
        if number == seq:
            return None
        if number > seq:
            for p in event.changed_parameters:
                if p.name == "seq":
                    p.value.integer_value -= 1
        return event
    rewrite(recorded, tmp_path / "renumbered", EDITS, drop_and_renumber)
    result = cellworld("replay", str(tmp_path / "renumbered"), timeout=300)
    assert result.returncode == 1, result.stdout
    assert "state differs at step" in result.stderr, result.stderr

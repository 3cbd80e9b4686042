"""Recording and playback that need a node of their own (nothing else publishing)."""

from __future__ import annotations

import time

from rcl_interfaces.msg import ParameterEvent
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String

from cellworld_ros.client import Client
from cellworld_ros.ros.node import EDITS_QOS

from cli_helpers import STORE, Recording, cellworld, rosbags_messages, start_node

DEEP_LATCHED = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)


def test_all_1000_latched_edits_are_captured(tmp_path):
    with start_node(tmp_path / "worlds", max_edit_cells=10) as process, Client() as c:
        for n in range(1010):
            assert c.edit("/cellworld/spawn", cells=[n % 16, (n // 16) % 16, 15],
                          element="sand", mode="replace").successful
        bag = tmp_path / "latched"
        recording = Recording(bag, "--quiet", "~/edits")
        code, _, err = recording.stop()
        process.stop()
    assert code == 0, err
    edits = [STORE.deserialize_cdr(d, "rcl_interfaces/msg/ParameterEvent")
             for d in rosbags_messages(bag)["/cellworld/edits"]]
    seqs = [next(p.value.integer_value for p in e.changed_parameters if p.name == "seq")
            for e in edits]
    assert seqs == list(range(11, 1011))




def test_play_republishes_the_recording(tmp_path):
    bag = tmp_path / "toplay"
    with start_node(tmp_path / "worlds", start_paused=False, step_rate_hz=20.0,
                    points_rate_hz=2.0) as process, Client() as c:
        assert c.edit("/cellworld/spawn", box=[0.1, 0.1, 0.1, 0.5, 0.5, 0.5],
                      element="stone").successful
        recording = Recording(bag, "--quiet")
        time.sleep(1.5)
        code, _, err = recording.stop()
        assert code == 0, err
        process.stop()  # from here on only play publishes
    recorded = rosbags_messages(bag)
    assert len(recorded["/clock"]) > 10
    with Client("cellworld_play_listener") as listener:
        edits = listener.collect("/cellworld/edits", ParameterEvent, qos=EDITS_QOS, raw=True)
        infos = listener.collect("/cellworld/world_info", String, raw=True)
        clouds = listener.collect("/cellworld/points", PointCloud2, raw=True)
        clocks = listener.collect("/clock", Clock, qos=DEEP_LATCHED, raw=True)
        result = cellworld("play", str(bag), "--rate", "2", "--delay", "2")
        assert result.returncode == 0, result.stderr
        assert result.stdout.splitlines()[-1].startswith(
            f"played {sum(map(len, recorded.values()))} messages")
        listener.wait_for(clocks, where=lambda m: bytes(m) == recorded["/clock"][-1], timeout=10)
        listener.wait_for(clouds, where=lambda m: bytes(m) == recorded["/cellworld/points"][-1],
                          timeout=10)
    assert [bytes(m) for m in edits] == recorded["/cellworld/edits"]
    assert [bytes(m) for m in infos] == recorded["/cellworld/world_info"]
    # /clock is offered with depth 1 as recorded: a slow subscriber may miss one, never get
    # one out of order or one that was not recorded
    got = [bytes(m) for m in clocks]
    positions = [recorded["/clock"].index(m) for m in got]
    assert positions == sorted(positions) and got[-1] == recorded["/clock"][-1]


def test_a_namespaced_node_is_reached_with_node(tmp_path):
    from cellworld_ros.client import NODE_COMMAND, NodeProcess

    from cli_helpers import SMALL
    command = [*NODE_COMMAND, "--ros-args", "-r", "__ns:=/lab"]
    with NodeProcess({**SMALL, "worlds_dir": str(tmp_path / "worlds")}, command=command):
        info = cellworld("info", "--node", "/lab/cellworld")
        assert info.returncode == 0, info.stderr
        assert "node        /lab/cellworld" in info.stdout
        spawned = cellworld("spawn", "sand", "--box", "0", "0", "0", "0.3", "0.3", "0.3",
                            "--node", "lab/cellworld")
        assert spawned.returncode == 0, spawned.stderr
        picture = cellworld("picture", str(tmp_path / "lab.png"), "--node", "/lab/cellworld",
                            "--timeout", "30")
        assert picture.returncode == 0, picture.stderr
        assert (tmp_path / "lab.png").read_bytes()[:4] == b"\x89PNG"
        missing = cellworld("info", "--timeout", "2")  # /cellworld is not there
        assert missing.returncode == 1 and "no node /cellworld in reach" in missing.stderr
        bag = tmp_path / "lab"
        recording = Recording(bag, "--quiet", "--node", "/lab/cellworld")
        code, _, err = recording.stop()
    assert code == 0, err
    found = rosbags_messages(bag)
    assert {"/lab/cellworld/edits", "/lab/cellworld/world_info", "/clock"} <= set(found)
    meta = (bag / "metadata.yaml").read_text()
    assert "depth: 1000" in meta  # the contract's depth, under the node's own name
    assert len(found["/lab/cellworld/edits"]) == 1


def test_a_topic_the_node_starts_later_is_recorded_too(tmp_path):
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    with Client("late_starter") as publisher_node:
        first = publisher_node.node.create_publisher(String, "/late_starter/first", latched)
        first.publish(String(data="one"))
        bag = tmp_path / "late"
        recording = Recording(bag, "--quiet", "--node", "/late_starter")
        second = publisher_node.node.create_publisher(String, "/late_starter/second", latched)
        second.publish(String(data="two"))
        time.sleep(3.0)  # the recorder lists the node's topics again every second
        code, _, err = recording.stop()
    assert code == 0, err
    found = {topic: [STORE.deserialize_cdr(d, "std_msgs/msg/String").data for d in messages]
             for topic, messages in rosbags_messages(bag).items()}
    assert found == {"/late_starter/first": ["one"], "/late_starter/second": ["two"]}

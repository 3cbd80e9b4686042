"""Publishing a serialized message from a buffer: a subscriber gets exactly the bytes built."""

import dataclasses
import subprocess
import sys

import numpy as np
import pytest
import rclpy
from rclpy.serialization import deserialize_message, serialize_message
from builtin_interfaces.msg import Time
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

from cellworld_ros.core import World, load_element_table
from cellworld_ros.render import cloud
from cellworld_ros.ros import messages, serialized
from cellworld_ros.ros.node import LATCHED
from cellworld_ros.ros.paths import config_dir

# A subscriber in another process: prints each raw message it gets, in hex.
_SUBSCRIBER = """
import sys
from builtin_interfaces.msg import Time
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header
from cellworld_ros.client import Client
from cellworld_ros.ros.node import LATCHED
with Client("serialized_test_sink") as client:
    got = client.collect("/serialized_test/points", PointCloud2, LATCHED, raw=True)
    print("ready", flush=True)
    for _ in range(int(sys.argv[1])):
        data = client.next_message(got, timeout=30)
        got.remove(data)
        print(bytes(data).hex(), flush=True)
"""


@pytest.fixture
def publisher():
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("serialized_test", context=context)
    yield node.create_publisher(PointCloud2, "/serialized_test/points", LATCHED)
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def _island(step: int) -> World:
    table = load_element_table(config_dir() / "elements.yaml")
    grid = np.zeros((24, 20, 16), np.uint8)
    grid[:, :, :3] = table.id_of("stone")
    grid[5:9, 4:7, 3:5 + step] = table.id_of("sand")
    return dataclasses.replace(World.fresh(grid, table.size), step=step)


def _island_cloud(step: int) -> np.ndarray:
    return messages.point_cloud(_island(step), load_element_table(config_dir() / "elements.yaml"),
                                "world", 0.05)


def test_a_buffer_published_without_a_copy_arrives_whole_in_another_process(publisher,
                                                                           monkeypatch):
    assert serialized._rcl_publish_function() is not None  # rcl's own call is reachable
    original = publisher.publish
    through_rclpy = []
    monkeypatch.setattr(publisher, "publish", lambda m: (through_rclpy.append(m), original(m)))
    buffers = [_island_cloud(step) for step in range(3)]
    # the same bytes by every path: a numpy buffer (rcl, no copy), bytes (rclpy), a
    # non-contiguous view (falls back to rclpy with a copy)
    strided = np.zeros(2 * buffers[2].size, np.uint8)
    strided[::2] = buffers[2]
    messages_sent = [buffers[0], bytes(buffers[1]), strided[::2]]
    sink = subprocess.Popen([sys.executable, "-c", _SUBSCRIBER, str(len(messages_sent))],
                            stdout=subprocess.PIPE, text=True)
    try:
        assert sink.stdout.readline().strip() == "ready"
        for sent in messages_sent:
            serialized.publish(publisher, sent)
            received = bytes.fromhex(sink.stdout.readline().strip())
            # DDS pads a payload to 4 bytes; the message itself is what was sent
            assert received[:len(bytes(sent))] == bytes(sent)
            assert len(received) - len(bytes(sent)) < 4
        # only the bytes and the strided view went through rclpy: the buffer went to rcl
        assert [type(m) for m in through_rclpy] == [bytes, bytes]
    finally:
        sink.kill()
        sink.wait()


def test_the_built_cloud_is_the_message_rclpy_would_serialize():
    table = load_element_table(config_dir() / "elements.yaml")
    world = _island(2)
    msg = deserialize_message(bytes(_island_cloud(2)), PointCloud2)
    points, _ = cloud.point_buffer(world.grid, world.origin, world.voxel_size, table.colors)
    count = 24 * 20 * 3 + 4 * 3 * 4
    expected = PointCloud2(
        header=Header(stamp=Time(sec=0, nanosec=100_000_000), frame_id="world"),
        height=1, width=count, is_bigendian=False, point_step=20, row_step=20 * count,
        is_dense=True, data=points.tobytes(),
        fields=[PointField(name="x", offset=0, datatype=PointField.FLOAT32, count=1),
                PointField(name="y", offset=4, datatype=PointField.FLOAT32, count=1),
                PointField(name="z", offset=8, datatype=PointField.FLOAT32, count=1),
                PointField(name="rgb", offset=12, datatype=PointField.FLOAT32, count=1),
                PointField(name="element", offset=16, datatype=PointField.UINT8, count=1)])
    # field by field (the bytes differ only in CDR's alignment padding, which Fast CDR leaves
    # as it finds it)
    assert msg == expected
    # the points themselves, against the grid: every voxel in C order, at its centre, with its
    # element and zeroed padding
    decoded = cloud.decode_points(bytes(msg.data))
    i, j, k = np.nonzero(world.grid)
    assert (decoded["element"] == world.grid[i, j, k]).all()
    assert np.allclose(decoded["z"], (k + 0.5) * world.voxel_size)
    assert np.allclose(decoded["x"], (i + 0.5) * world.voxel_size)
    padding = np.frombuffer(bytes(msg.data), np.uint8).reshape(-1, cloud.POINT_STEP)[:, 17:]
    assert not padding.any()
    assert len(bytes(_island_cloud(2))) == len(serialize_message(expected))


def test_a_destroyed_publisher_refuses_a_buffer_with_an_error(publisher):
    buffer = _island_cloud(0)
    publisher.destroy()
    with pytest.raises(Exception, match="(?i)destr"):  # rclpy's InvalidHandle
        serialized.publish(publisher, buffer)

"""Publishing a serialized message from a buffer: a subscriber gets exactly the bytes built."""

import dataclasses
import subprocess
import sys

import numpy as np
import pytest
import rclpy
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2

from cellworld_ros.core import World, load_element_table
from cellworld_ros.render import cloud
from cellworld_ros.ros import messages, serialized
from cellworld_ros.ros.node import LATCHED
from cellworld_ros.ros.paths import config_dir

# A subscriber in another process: prints each raw message it gets, in hex.
_SUBSCRIBER = """
import sys
from sensor_msgs.msg import PointCloud2
from cellworld_ros.tools.harness import Client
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


def test_a_buffer_published_without_a_copy_arrives_whole_in_another_process(publisher):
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
    finally:
        sink.kill()
        sink.wait()


def test_the_built_cloud_is_the_message_rclpy_would_serialize():
    table = load_element_table(config_dir() / "elements.yaml")
    world = _island(2)
    msg = deserialize_message(bytes(_island_cloud(2)), PointCloud2)
    points = cloud.decode_points(bytes(msg.data))
    assert msg.width == len(points) == 24 * 20 * 3 + 4 * 3 * 4
    assert msg.row_step == msg.width * cloud.POINT_STEP == len(msg.data)
    assert msg.header.stamp.nanosec == 100_000_000 and msg.header.frame_id == "world"
    assert set(points["element"]) == {table.id_of("stone"), table.id_of("sand")}
    assert deserialize_message(serialize_message(msg), PointCloud2) == msg
    expected, _ = cloud.point_buffer(world.grid, world.origin, world.voxel_size, table.colors)
    assert bytes(msg.data) == expected.tobytes()


def test_a_destroyed_publisher_refuses_a_buffer_with_an_error(publisher):
    buffer = _island_cloud(0)
    publisher.destroy()
    with pytest.raises(Exception, match="(?i)destr"):
        serialized.publish(publisher, buffer)

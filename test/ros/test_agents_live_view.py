"""The live view puts an agent's frame (``<n>/base_link``, from its odometry) on its
FrameTransforms channel beside the cameras' optical frames, and takes client messages on an
agent's cmd_vel (a live view on a bare node, no cellworld node needed)."""

import pytest
import rclpy
from foxglove.messages import FrameTransform, Quaternion, Timestamp, Vector3
from nav_msgs.msg import Odometry
from std_msgs.msg import Header, String

from cellworld_ros.client import free_port
from cellworld_ros.ros import live_view
from cellworld_ros.ros.live_view import LiveView
from cellworld_ros.ros.messages import sim_time
from cellworld_ros.ros.outputs import Outputs


@pytest.fixture
def view():
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("cellworld", context=context)
    outputs = Outputs(node)
    view = LiveView.start(node, "127.0.0.1", free_port())
    view.mirror_outputs(outputs)
    yield view, outputs
    view.close()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def test_an_agents_odometry_is_its_frame(view):
    view, outputs = view
    outputs.add("agent.scout.odom", Odometry, "~/agents/scout/odom", 10)
    msg = Odometry(header=Header(stamp=sim_time(7, 0.05), frame_id="world"),
                   child_frame_id="scout/base_link")
    msg.pose.pose.position.x, msg.pose.pose.position.y = 4.05, 6.45
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = 0.6, 0.8
    outputs.publish("agent.scout.odom", msg)
    frame = view._frames["scout/base_link"]  # noqa: SLF001 - what a new client is sent
    expected = FrameTransform(
        timestamp=Timestamp(sec=0, nsec=350_000_000), parent_frame_id="world",
        child_frame_id="scout/base_link", translation=Vector3(x=4.05, y=6.45, z=0.0),
        rotation=Quaternion(x=0.0, y=0.0, z=0.6, w=0.8))
    assert frame.encode() == expected.encode()  # protobuf: the fields have no getters


def _odometry(x: float) -> Odometry:
    msg = Odometry(header=Header(stamp=sim_time(7, 0.05), frame_id="world"),
                   child_frame_id="scout/base_link")
    msg.pose.pose.position.x = x
    return msg


def test_a_removed_agents_frame_and_channels_go(view):
    view, outputs = view
    for what, msg_type in (("odom", Odometry), ("state", String)):
        outputs.add(f"agent.scout.{what}", msg_type, f"~/agents/scout/{what}", 10)
    outputs.add("agent.rover.odom", Odometry, "~/agents/rover/odom", 10)
    outputs.publish("agent.scout.odom", _odometry(1.0))
    outputs.publish("agent.scout.state", String(data="name: scout"))
    rover = _odometry(2.0)
    rover.child_frame_id = "rover/base_link"
    outputs.publish("agent.rover.odom", rover)
    assert set(view._frames) == {"scout/base_link", "rover/base_link"}  # noqa: SLF001
    for what in ("odom", "state"):  # as AgentPorts removes an agent
        outputs.remove(f"agent.scout.{what}")
    # a client that comes now is sent the frames left, not the removed agent's
    assert set(view._frames) == {"rover/base_link"}  # noqa: SLF001
    assert not [t for t in view._by_topic if "/agents/scout/" in t]  # noqa: SLF001
    # spawned again: its frame and channel come back with its first odometry
    outputs.add("agent.scout.odom", Odometry, "~/agents/scout/odom", 10)
    outputs.publish("agent.scout.odom", _odometry(3.0))
    assert set(view._frames) == {"scout/base_link", "rover/base_link"}  # noqa: SLF001
    assert "/cellworld/agents/scout/odom" in view._by_topic  # noqa: SLF001


def test_client_publishing_on_an_agents_cmd_vel_is_accepted():
    assert live_view._accepts_client_messages("/cellworld/agents/scout/cmd_vel")  # noqa: SLF001
    assert not live_view._accepts_client_messages("/cellworld/agents/scout/odom")  # noqa: SLF001

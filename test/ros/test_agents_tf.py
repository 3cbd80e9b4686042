"""``/tf`` of the agents where tf2_msgs can be imported (a full ROS install; the PyPI wheels have
none): each odometry message goes out as the transform from its frame to ``<n>/base_link``."""

import math
import time

import pytest
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry

from cellworld_ros.client import Client, NodeProcess
from cellworld_ros.core import AgentState
from cellworld_ros.ros.agents import odometry, tf_message_type, transform_of


def test_the_transform_is_the_odometry_pose():
    state = AgentState(name="a_7", cells=((3, 4, 5), (4, 5, 7)), size=(2, 2, 3), yaw=2.5,
                       yaw_fixed=26076, front=(-1, 0), carried={}, capacity=64, blocked=None,
                       moved=(-1, 0, 1), command=(0.1, 0.0, 0.0, False),
                       command_fixed=(6554, 0, 0, False), last_tool=None, supported=True)
    odom = odometry(state, state.yaw - 0.1, (-1.5, 2.0, 0.0), 0.1, 0.05, "world",
                    Time(sec=7, nanosec=50))
    tf = transform_of(odom)
    assert (tf.header.frame_id, tf.child_frame_id) == ("world", f"{state.name}/base_link")
    assert (tf.header.stamp.sec, tf.header.stamp.nanosec) == (7, 50)
    p, t = odom.pose.pose.position, tf.transform.translation
    assert (t.x, t.y, t.z) == (p.x, p.y, p.z)
    q, r = odom.pose.pose.orientation, tf.transform.rotation
    assert (r.x, r.y, r.z, r.w) == (q.x, q.y, q.z, q.w)
    assert math.isclose(r.z, math.sin(state.yaw / 2)) and math.isclose(r.w, math.cos(state.yaw / 2))


def test_a_subscriber_on_tf_gets_the_agents_frames():
    tf_message = tf_message_type()
    if tf_message is None:
        pytest.skip("tf2_msgs cannot be imported here (the PyPI wheels have none)")
    with Client("tf_listener") as client, NodeProcess(
            {"scene": "empty_box", "start_paused": False, "agents": ["scout"],
             "agents.scout.position": [0.25, 0.25, 0.0]}):
        transforms = client.collect("/tf", tf_message, qos=100)
        odom = client.wait_for(client.collect("/cellworld/agents/scout/odom", Odometry, qos=10))
        deadline = time.time() + 10
        while time.time() < deadline and not transforms:
            time.sleep(0.05)
        tf = transforms[0].transforms[0]
        assert (tf.header.frame_id, tf.child_frame_id) == ("world", "scout/base_link")
        assert tf.transform.translation.x == odom.pose.pose.position.x

"""The brush: points clicked in RViz or Foxglove (/clicked_point, here from a ROS client)."""

import time

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import ParameterEvent
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from sensor_msgs.msg import PointCloud2

from cellworld_ros.client import NodeProcess
from cellworld_ros.render.cloud import decode_points
from cellworld_ros.ros.node import EDITS_QOS

SAND = 2


@pytest.fixture(scope="module")
def node():
    with NodeProcess({"scene": "empty_box", "start_paused": True}) as process:
        yield process


def click(client, x, y, z, frame="world"):
    publisher = client.publisher("/clicked_point", PointStamped)
    msg = PointStamped()
    msg.header.frame_id = frame
    msg.point.x, msg.point.y, msg.point.z = float(x), float(y), float(z)
    publisher.publish(msg)


def set_parameter(client, name, value):
    request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    return client.call("/cellworld/set_parameters", SetParameters, request).results[0]


def warnings_about(node, text):
    return [line for line in node.output().splitlines() if "WARN" in line and text in line]


def sand_in(cloud):
    return int((decode_points(np.frombuffer(bytes(cloud.data), np.uint8))["element"] == SAND).sum())


def test_strokes_are_spawns_and_removes_in_edits_and_bad_points_one_warning(node, client):
    edits = client.collect("/cellworld/edits", ParameterEvent, qos=EDITS_QOS)
    clouds = client.collect("/cellworld/points", PointCloud2)
    click(client, 3.2, 3.2, 1.6)
    stroke = client.wait_for(edits)
    assert stroke.node == "spawn"
    request = {p.name: p.value for p in stroke.new_parameters}
    assert list(request["sphere"].double_array_value) == [3.2, 3.2, 1.6, 0.3]
    assert request["element"].string_value == "sand" and request["mode"].string_value == "fill"
    changed = {p.name: p.value.integer_value for p in stroke.changed_parameters}["changed"]
    assert changed > 0
    assert sand_in(client.wait_for(clouds, where=lambda c: sand_in(c) > 0)) == changed

    # outside the world (the empty box is 6.4 x 6.4 x 3.2 m) and in another frame: ignored
    click(client, 3.2, 3.2, 9.0)
    click(client, 3.2, 3.2, 1.6, frame="map")
    deadline = time.time() + 10
    while time.time() < deadline and not (warnings_about(node, "outside the world")
                                          and warnings_about(node, "in frame 'map'")):
        time.sleep(0.05)
    assert len(warnings_about(node, "outside the world")) == 1, node.output()
    assert len(warnings_about(node, "in frame 'map'")) == 1, node.output()
    assert "Traceback" not in node.output()

    # vacuum removes; the radius follows its parameter; an unknown element is refused
    assert set_parameter(client, "brush_element", "vacuum").successful
    assert set_parameter(client, "brush_radius", 0.5).successful
    refused = set_parameter(client, "brush_element", "unobtainium")
    assert not refused.successful and "brush_element must be one of" in refused.reason
    click(client, 3.2, 3.2, 1.6)
    removal = client.wait_for(edits, count=2)[1]
    assert removal.node == "remove"
    assert [(p.name, list(p.value.double_array_value)) for p in removal.new_parameters] == [
        ("sphere", [3.2, 3.2, 1.6, 0.5])]
    assert {p.name: p.value.integer_value for p in removal.changed_parameters}["changed"] == changed
    time.sleep(0.5)
    assert len(edits) == 2  # the ignored points made no edit
    assert sand_in(client.wait_for(clouds, where=lambda c: sand_in(c) == 0)) == 0

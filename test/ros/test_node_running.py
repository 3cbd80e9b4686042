"""The node stepping in its own process: clock, markers cap, service load, large clouds."""

import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from cellworld_ros.client import NodeProcess


def test_clock_advances_with_steps_and_markers_respect_the_cap(client):
    params = {"scene": "sand_stream", "markers_max_voxels": 100, "step_rate_hz": 50.0,
              "markers_rate_hz": 20.0}
    with NodeProcess(params) as node:
        markers = client.collect("/cellworld/markers", MarkerArray)
        clocks = client.collect("/clock", Clock)
        first = client.wait_for(markers)
        assert [m.action for m in first.markers] == [Marker.DELETEALL]
        client.wait_for(clocks, count=20)
        stamps = [c.clock.sec + c.clock.nanosec * 1e-9 for c in clocks]
        assert stamps == sorted(stamps) and stamps[-1] > stamps[0]
        steps = np.array(stamps) / 0.05  # simulation time is step * step_period_s
        assert np.allclose(steps, np.round(steps), atol=1e-6)
        reply = client.call("/cellworld/clear", Trigger)
        assert reply.success
        # the world is small enough again: markers resume (every element DELETE: it is empty)
        resumed = client.wait_for(markers, where=lambda m: m.markers[0].action != Marker.DELETEALL)
        assert {m.action for m in resumed.markers} == {Marker.DELETE}
        assert node.output().count("exceed markers_max_voxels=100") == 1


def test_services_answer_while_stepping_under_a_100_hz_client(client):
    with NodeProcess({"scene": "island", "step_rate_hz": 200.0}) as node:
        diag = client.collect("/diagnostics", DiagnosticArray, qos=10)
        client.wait_for(diag)
        step_before = int({kv.key: kv.value for kv in diag[-1].status[0].values}["step"])
        for _ in range(100):  # 200 calls at up to 100 Hz: every one answered
            reply = client.call("/cellworld/list_worlds", Trigger, timeout=5)
            assert reply.success
            refused = client.edit("/cellworld/step_simulation", steps=1)
            assert not refused.successful and "running" in refused.reason
            time.sleep(0.01)
        last = client.wait_for(diag, count=len(diag) + 1, timeout=10)[-1]  # one sent after
        values = {kv.key: kv.value for kv in last.status[0].values}
        assert int(values["step"]) > step_before + 100 and values["ledger_balanced"] == "True"
        assert node.proc.poll() is None


@pytest.fixture(scope="module")
def full_world_node(tmp_path_factory):
    """A world of 1,048,576 stone voxels, its whole cloud published: one node for both
    reliabilities (a subscriber changes nothing, and each test puts back the cell it pokes)."""
    scene = tmp_path_factory.mktemp("full_world") / "full.yaml"
    scene.write_text("size: [128, 128, 64]\nvoxel_size: 0.05\nseed: 1\nfills:\n"
                     "  - box: {element: stone, min: [0, 0, 0], max: [1, 1, 1]}\n")
    with NodeProcess({"scene": str(scene), "step_rate_hz": 10.0, "points_rate_hz": 5.0, "points_mode": "all",
                      "markers_max_voxels": 0}) as node:
        yield node


@pytest.mark.parametrize("reliability", [ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT])
def test_a_million_voxel_cloud_arrives_intact_in_another_process(full_world_node, client,
                                                                 reliability):
    qos = QoSProfile(depth=5, reliability=reliability)
    clouds = client.collect("/cellworld/points", PointCloud2, qos=qos, raw=True)
    # the stone settles at once; clouds are only sent on change, so poke the world
    for _ in range(4):
        client.edit("/cellworld/remove", cells=[0, 0, 63])
        client.edit("/cellworld/spawn", cells=[0, 0, 63], element="stone")
        time.sleep(0.4)
    raw = client.wait_for(clouds, timeout=30)
    cloud = deserialize_message(raw, PointCloud2)
    assert cloud.width >= 128 * 128 * 64 - 1
    assert len(cloud.data) == cloud.width * cloud.point_step
    assert full_world_node.proc.poll() is None



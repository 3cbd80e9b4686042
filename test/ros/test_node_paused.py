"""A paused node in its own process, seen by a subscriber in this one (interfaces.md)."""

import time

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.srv import SetParametersAtomically
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String
from std_srvs.srv import SetBool
from visualization_msgs.msg import Marker, MarkerArray

from cellworld_ros.client import ROOT, NodeProcess, reason_value
from cellworld_ros.core import Simulation, build_world, load_element_table, load_scene
from cellworld_ros.render.cloud import decode_points

SCENE = ROOT / "config" / "scenes" / "sand_stream.yaml"


@pytest.fixture(scope="module")
def table():
    return load_element_table(ROOT / "config" / "elements.yaml")


@pytest.fixture(scope="module")
def paused_node():
    with NodeProcess({"scene": "sand_stream", "start_paused": True}) as node:
        yield node


def expected_world(table, steps=0):
    sim = Simulation(build_world(load_scene(SCENE), table), table)
    sim.step(steps)
    return sim


def test_late_joiner_gets_world_info_and_the_exact_cloud(paused_node, client, table):
    time.sleep(1.0)  # join late: everything was published before we subscribed
    infos = client.collect("/cellworld/world_info", String)
    clouds = client.collect("/cellworld/points", PointCloud2)
    info = yaml.safe_load(client.wait_for(infos).data)
    assert info["world_size"] == [32, 32, 24] and info["frame_id"] == "world"
    assert [e["name"] for e in info["elements"]] == ["vacuum", "stone", "sand", "water", "lava",
                                                     "steam", "agent"]
    assert info["scene"]["name"] == "sand_stream" and "fills" in info["scene"]["text"]
    cloud = client.wait_for(clouds)
    assert cloud.header.frame_id == "world"
    assert [f.name for f in cloud.fields] == ["x", "y", "z", "rgb", "element"]
    points = decode_points(np.frombuffer(bytes(cloud.data), np.uint8))
    world = expected_world(table).world
    cells = np.argwhere(world.grid != 0)
    assert cloud.width == len(points) == len(cells)
    centres = world.origin + (cells + 0.5) * world.voxel_size
    got = np.stack([points["x"], points["y"], points["z"]], axis=1)
    order_got = np.lexsort(got.T[::-1])
    order_exp = np.lexsort(centres.T[::-1])
    assert np.allclose(got[order_got], centres[order_exp], atol=1e-6)
    elements = world.grid[tuple(cells.T)]
    assert np.array_equal(points["element"][order_got], elements[order_exp])
    colors = table.colors[points["element"]].astype(np.uint32)
    assert np.array_equal(points["rgb"], (colors[:, 0] << 16) | (colors[:, 1] << 8) | colors[:, 2])


def test_markers_one_cube_list_per_element(paused_node, client, table):
    markers = client.wait_for(client.collect("/cellworld/markers", MarkerArray))
    world = expected_world(table).world
    by_ns = {m.ns: m for m in markers.markers}
    assert set(by_ns) == {"stone", "sand", "water", "lava", "steam", "agent"}
    for element in table.elements[1:]:
        m = by_ns[element.name]
        count = int((world.grid == element.id).sum())
        if count == 0:
            assert m.action == Marker.DELETE
        else:
            assert (m.type, m.action, len(m.points)) == (Marker.CUBE_LIST, Marker.ADD, count)
            assert m.scale.x == pytest.approx(world.voxel_size)
            assert (round(m.color.r * 255), round(m.color.g * 255), round(m.color.b * 255)) == element.color
    assert by_ns["lava"].action == Marker.DELETE


def test_paused_node_steps_to_the_same_state_as_the_library(paused_node, client, table):
    clocks = client.collect("/clock", Clock)
    start = int(reason_value(client.edit("/cellworld/step_simulation", steps=1).reason, "step"))
    reply = client.edit("/cellworld/step_simulation", steps=37)
    assert reply.successful, reply.reason
    assert expected_world(table, start + 37).state_hash() == reason_value(reply.reason, "state_hash")
    client.wait_for(clocks, where=lambda c: c.clock.sec * 10**9 + c.clock.nanosec
                    >= int((start + 37) * 0.05 * 1e9) - 1000)
    stamps = [c.clock.sec * 10**9 + c.clock.nanosec for c in clocks]
    assert stamps == sorted(stamps), "/clock never goes back"


def test_step_simulation_is_refused_when_running_or_too_many(paused_node, client):
    too_many = client.edit("/cellworld/step_simulation", steps=1001)
    assert not too_many.successful and "max_steps_per_call=1000" in too_many.reason
    assert not client.edit("/cellworld/step_simulation", steps=0).successful
    assert client.call("/cellworld/set_paused", SetBool, SetBool.Request(data=False)).success
    try:
        running = client.edit("/cellworld/step_simulation", steps=1)
        assert not running.successful and "pause it first" in running.reason
    finally:
        client.call("/cellworld/set_paused", SetBool, SetBool.Request(data=True))


def test_diagnostics_report_ledger_and_hash(paused_node, client):
    diag = client.wait_for(client.collect("/diagnostics", DiagnosticArray, qos=10), timeout=10)
    values = {kv.key: kv.value for kv in diag.status[0].values}
    assert values["ledger_balanced"] == "True" and len(values["state_hash"]) == 32
    assert int(values["voxels.sand"]) > 0 and "ledger.sand.initial" in values
    for key in ("step", "step_rate_hz", "ms_per_step"):
        assert key in values


def test_parameters_have_descriptors(paused_node, client):
    from rcl_interfaces.srv import DescribeParameters
    reply = client.call("/cellworld/describe_parameters", DescribeParameters,
                        DescribeParameters.Request(names=["step_rate_hz", "scene", "seed"]))
    rate, scene, seed = reply.descriptors
    assert rate.floating_point_range and not rate.read_only
    assert scene.read_only and seed.read_only and seed.integer_range


def test_step_simulation_type_errors_name_the_parameter(paused_node, client):
    reply = client.edit("/cellworld/step_simulation", steps="ten")
    assert not reply.successful and "'steps' must be integer" in reply.reason
    reply = client.edit("/cellworld/step_simulation", stepz=3)
    assert not reply.successful and "unknown parameter 'stepz'" in reply.reason
    assert SetParametersAtomically  # the type every edit service takes

"""An independent Foxglove client (Node.js) drives the live node; a ROS client checks that the
node's own topics agree with what the client saw and did."""

import json

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import ParameterEvent
from rcl_interfaces.srv import GetParameters
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String

from cellworld_ros.client import NodeProcess, free_port
from cellworld_ros.render.cloud import decode_points
from cellworld_ros.ros.node import EDITS_QOS

SAND = 2
BOX = [1.0, 1.0, 1.0, 1.45, 1.45, 1.45]  # 5 x 5 x 5 cells of the empty box (0.1 m)
CLICK, CLICK_JSON = [3.0, 3.0, 1.0], [4.0, 4.0, 1.0]
SERVICES = {"spawn", "remove", "clear", "reset_simulation", "set_paused", "step_simulation",
            "save_world", "load_world", "list_worlds", "spawn_agent", "remove_agent"}


@pytest.fixture(scope="module", params=["single_threaded", "events"])
def live(request, tmp_path_factory):
    """The node on each of its executors (SDK work reaches both through a timer)."""
    port = free_port()
    with NodeProcess({"scene": "empty_box", "start_paused": True, "live_view_port": port,
                      "executor": request.param,
                      "worlds_dir": str(tmp_path_factory.mktemp("worlds"))}) as node:
        node.port = port
        yield node


@pytest.fixture(scope="module")
def seen(live, js):
    """What the Foxglove client saw and got back, running the whole scenario once."""
    plan = {"box": BOX, "sand": SAND, "expect_sand": 125, "click": CLICK,
            "click_json": CLICK_JSON, "frame": "world", "camera": "main"}
    return js.run("scenario.js", f"ws://127.0.0.1:{live.port}", json.dumps(plan), timeout=400)


def test_channels_are_the_node_topics_as_foxglove_bridge_names_them(seen):
    assert seen["protocol"] == "foxglove.sdk.v1"
    assert {"clientPublish", "parameters", "services", "time"} <= set(seen["capabilities"])
    channels = {c["topic"]: c for c in seen["channels"]}
    expected = {"/cellworld/points": "sensor_msgs/msg/PointCloud2",
                "/cellworld/markers": "visualization_msgs/msg/MarkerArray",
                "/cellworld/world_info": "std_msgs/msg/String",
                "/cellworld/edits": "rcl_interfaces/msg/ParameterEvent",
                "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray"}
    for topic, schema in expected.items():
        c = channels[topic]
        assert (c["encoding"], c["schemaEncoding"], c["schemaName"]) == ("cdr", "ros2msg", schema)
        assert all("/msg/" not in d for d in c["dependsOn"]), c["dependsOn"]
    assert "std_msgs/Header" in channels["/cellworld/points"]["dependsOn"]
    assert channels["/cellworld/voxel_grid"]["schemaName"] == "foxglove.VoxelGrid"
    assert channels["/cellworld/camera_frames"]["schemaName"] == "foxglove.FrameTransforms"
    assert "/clock" not in channels  # simulation time goes out as server time instead
    for suffix in ("image_raw", "depth/image_raw", "labels/image_raw"):  # the default camera
        assert channels[f"/cellworld/camera/main/{suffix}"]["schemaName"] == "sensor_msgs/msg/Image"
    assert channels["/cellworld/camera/main/pose"]["schemaName"] == "geometry_msgs/msg/PoseStamped"
    services = {s["name"]: s["type"] for s in seen["services"]}
    assert set(services) == {f"/cellworld/{name}" for name in SERVICES}
    assert services["/cellworld/spawn"] == "rcl_interfaces/srv/SetParametersAtomically"
    assert services["/cellworld/clear"] == "std_srvs/srv/Trigger"


def test_client_decodes_the_world_diagnostics_and_voxel_grid(seen, live, client):
    assert seen["cloud_before"]["count"] == 0 and seen["cloud_before"]["frame"] == "world"
    info = yaml.safe_load(seen["world_info"])
    ros_info = yaml.safe_load(client.wait_for(client.collect("/cellworld/world_info", String)).data)
    assert info == ros_info and info["world_size"] == [64, 64, 32]
    assert seen["diagnostics"]["ledger_balanced"] == "True"
    assert "state_hash" in seen["diagnostics"] and seen["diagnostics"]["paused"] == "True"
    voxels = seen["voxels_before"]
    assert (voxels["columns"], voxels["rows"], voxels["cells"]) == (64, 64, 64 * 64 * 32)
    assert voxels["fields"] == ["red", "green", "blue", "alpha"] and voxels["opaque"] == 0
    assert seen["server_time"] == "0"  # step 0 of a paused world


def test_client_decodes_the_camera_image_and_frame(seen, client):
    image = seen["image"]
    assert (image["width"], image["height"], image["encoding"]) == (640, 480, "rgb8")
    assert image["bytes"] == image["step"] * image["height"] == 640 * 480 * 3
    assert image["frame"] == "main_optical_frame" and image["lit"] and image["logTime"] == "0"
    pose = client.wait_for(client.collect("/cellworld/camera/main/pose", PoseStamped))
    [frame] = seen["frames"]
    assert (frame["parent"], frame["child"]) == ("world", "main_optical_frame")
    p = pose.pose.position
    assert frame["translation"] == pytest.approx({"x": p.x, "y": p.y, "z": p.z})


def test_spawn_through_foxglove_changes_the_world(seen):
    assert seen["spawn"]["successful"], seen["spawn"]
    assert seen["spawn"]["reason"].startswith("changed=125 skipped=0 clipped=0")
    assert not seen["spawn_refused"]["successful"]
    assert "unknown element 'unobtainium'" in seen["spawn_refused"]["reason"]
    assert seen["cloud_after_spawn"]["byElement"] == {str(SAND): 125}


def test_parameters_set_from_foxglove_reach_the_node(seen, client):
    assert seen["set_writable"] == [{"name": "/cellworld.markers_rate_hz", "type": "float64",
                                     "value": 3}]
    assert seen["set_read_only"] == [{"name": "/cellworld.seed", "value": -1}]  # unchanged
    assert any("seed is read-only" in s for s in seen["statuses"])
    got = {p["name"]: p["value"] for p in seen["get"]}
    assert got == {"/cellworld.markers_rate_hz": 3, "/cellworld.seed": -1,
                   "/cellworld.frame_id": "world"}
    reply = client.call("/cellworld/get_parameters", GetParameters,
                        GetParameters.Request(names=["markers_rate_hz", "seed"]))
    assert [v.double_value for v in reply.values[:1]] == [3.0]
    assert reply.values[1].integer_value == -1


def test_clicked_points_from_foxglove_are_brush_strokes_in_edits(seen, client):
    [refusal] = [s for s in seen["statuses"] if "clients may publish only on" in s]
    assert refusal.startswith("cellworld: /cellworld/points (cdr)")
    assert "/clicked_point" in refusal and "/cellworld/camera/main/set_pose" in refusal
    strokes = [e for e in seen["edits"] if e["request"] == ["sphere", "element", "mode"]]
    assert len(strokes) == 2 and all(e["node"] == "spawn" and e["changed"] > 0 for e in strokes)
    # the node's own ~/edits, read by ROS, holds the same strokes with their spheres
    edits = client.wait_for(client.collect("/cellworld/edits", ParameterEvent, qos=EDITS_QOS),
                            count=3)
    spheres = [next(p.value.double_array_value for p in e.new_parameters if p.name == "sphere")
               for e in edits if e.node == "spawn" and len(e.new_parameters) == 3]
    assert [list(s) for s in spheres] == [CLICK + [0.3], CLICK_JSON + [0.3]]
    assert {p.name: p.value.string_value for p in edits[1].new_parameters[1:]} == {
        "element": "sand", "mode": "fill"}


def test_the_node_topics_agree_with_what_the_client_saw(seen, client):
    sand = seen["cloud_last"]["byElement"][str(SAND)]
    assert sand == 125 + sum(e["changed"] for e in seen["edits"][1:])
    cloud = client.wait_for(client.collect("/cellworld/points", PointCloud2))
    points = decode_points(np.frombuffer(bytes(cloud.data), np.uint8))
    assert int((points["element"] == SAND).sum()) == sand
    diag = client.wait_for(client.collect("/diagnostics", DiagnosticArray, qos=10))
    assert {kv.key: kv.value for kv in diag.status[0].values}["voxels.sand"] == str(sand)
    stamp = cloud.header.stamp
    assert int(seen["cloud_last"]["logTime"]) == stamp.sec * 10**9 + stamp.nanosec
    topics = set(seen["received_topics"])
    assert {"/cellworld/points", "/cellworld/markers", "/cellworld/world_info",
            "/cellworld/edits", "/diagnostics", "/cellworld/voxel_grid",
            "/cellworld/camera_frames", "/cellworld/camera/main/image_raw",
            "/cellworld/camera/main/pose"} <= topics

"""The node's cameras as a subscriber in another process sees them (interfaces.md, cameras)."""

import math
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image

from cellworld_ros.client import ROOT, Client, NodeProcess
from cellworld_ros.core import build_world, load_element_table, load_scene
from cellworld_ros.render.camera import Camera, Intrinsics, Pose
from cellworld_ros.render.renderers import make_renderer
from cellworld_ros.render.scene import VoxelScene

STONE = 1
EYE = "/cellworld/camera/eye"
SMALL_EYE = {"cameras": ["eye"], "cameras.eye.width": 64, "cameras.eye.height": 48,
             "cameras.eye.fov_deg": 60.0, "cameras.eye.position": [2.5, 0.3, 1.4],
             "cameras.eye.look_at": [0.8, 0.8, 0.6]}
BOX = {"scene": "empty_box", "world_size": [16, 16, 16], "start_paused": True}


def rotation(q) -> np.ndarray:
    """Rotation matrix of a quaternion (x, y, z, w), written out here (not the package's)."""
    x, y, z, w = np.asarray(q) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def as_array(msg: Image) -> np.ndarray:
    dtype = {"rgb8": np.uint8, "mono8": np.uint8, "32FC1": "<f4"}[msg.encoding]
    channels = 3 if msg.encoding == "rgb8" else 1
    assert msg.step == msg.width * channels * np.dtype(dtype).itemsize
    assert len(msg.data) == msg.step * msg.height
    array = np.frombuffer(bytes(msg.data), dtype).reshape(msg.height, msg.width, channels)
    return array[..., 0] if channels == 1 else array


def predict(info: CameraInfo, pose: PoseStamped, lo, hi):
    """(u, v, depth) of the voxel [lo, hi] from CameraInfo and pose alone: the pixel its centre
    projects to, and where that pixel's ray enters the voxel (depth along the optical axis)."""
    k = np.array(info.k).reshape(3, 3)
    p = pose.pose.position
    q = pose.pose.orientation
    position, r = np.array([p.x, p.y, p.z]), rotation([q.x, q.y, q.z, q.w])
    optical = r.T @ ((np.asarray(lo) + hi) / 2 - position)
    u = int(round(k[0, 0] * optical[0] / optical[2] + k[0, 2]))
    v = int(round(k[1, 1] * optical[1] / optical[2] + k[1, 2]))
    ray = r @ np.array([(u - k[0, 2]) / k[0, 0], (v - k[1, 2]) / k[1, 1], 1.0])
    with np.errstate(divide="ignore"):
        t = np.stack([(np.asarray(lo) - position) / ray, (np.asarray(hi) - position) / ray])
    return u, v, float(np.max(np.min(t, axis=0)))


class Streams:
    """Every camera topic of one camera, collected."""

    def __init__(self, client: Client, base: str, images=("image_raw", "depth/image_raw",
                                                         "labels/image_raw")):
        self.client = client
        self.lists = {name: client.collect(f"{base}/{name}", Image) for name in images}
        for name in ("camera_info", "depth/camera_info", "labels/camera_info"):
            self.lists[name] = client.collect(f"{base}/{name}", CameraInfo)
        self.lists["pose"] = client.collect(f"{base}/pose", PoseStamped)

    def clear(self):
        for received in self.lists.values():
            del received[:]

    def latest(self, name, where=lambda m: True, timeout=30.0):
        self.client.wait_for(self.lists[name], where=where, timeout=timeout)
        return [m for m in self.lists[name] if where(m)][-1]

    def stop(self):
        for received in self.lists.values():
            self.client.stop_collecting(received)


def spawn_cell(client, cell, element="stone"):
    reply = client.edit("/cellworld/spawn", cells=[int(c) for c in cell], element=element)
    assert reply.successful, reply.reason


def test_a_voxel_shows_where_camera_info_and_pose_predict_also_after_set_pose(client):
    with NodeProcess({**BOX, **SMALL_EYE}):
        streams = Streams(client, EYE)
        cell = np.array([9, 6, 5])
        spawn_cell(client, cell)
        lo, hi = cell * 0.1, (cell + 1) * 0.1
        publisher = client.node.create_publisher(PoseStamped, f"{EYE}/set_pose", 10)
        for move in (None, [0.2, 1.5, 1.5], [0.95, 0.65, 1.55]):
            if move is not None:  # the camera moves: an agent mounts its eyes elsewhere
                streams.clear()
                target = Pose.looking_at(move, (lo + hi) / 2 + [0.01, 0.02, 0.0])
                msg = PoseStamped()
                msg.header.frame_id = "world"
                msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = move
                o = msg.pose.orientation
                o.x, o.y, o.z, o.w = target.orientation
                deadline = time.time() + 10
                while publisher.get_subscription_count() == 0 and time.time() < deadline:
                    time.sleep(0.05)
                publisher.publish(msg)
            labels = streams.latest("labels/image_raw",
                                    where=lambda m: STONE in bytes(m.data))
            time.sleep(0.5)  # the rest of that frame
            info, pose = streams.latest("labels/camera_info"), streams.latest("pose")
            depth = as_array(streams.latest("depth/image_raw"))
            assert labels.header.stamp == info.header.stamp == pose.header.stamp
            if move is not None:
                assert [pose.pose.position.x, pose.pose.position.y, pose.pose.position.z] == move
            assert (info.width, info.height) == (labels.width, labels.height) == (64, 48)
            assert info.distortion_model == "plumb_bob" and not any(info.d)
            assert list(info.p) == [*info.k[0:3], 0.0, *info.k[3:6], 0.0, *info.k[6:9], 0.0]
            assert labels.header.frame_id == info.header.frame_id == "eye_optical_frame"
            u, v, expected = predict(info, pose, lo, hi)
            image = as_array(labels)
            assert image[v, u] == STONE, (u, v, np.argwhere(image == STONE).mean(axis=0))
            assert depth[v, u] == pytest.approx(expected, rel=1e-4)
            assert np.isinf(depth[image == 0]).all() and (image != 0).sum() < image.size / 4


def test_full_size_images_of_all_three_streams_arrive_intact(client):
    table = load_element_table(ROOT / "config" / "elements.yaml")
    with NodeProcess({"scene": "island", "start_paused": True}):
        streams = Streams(client, "/cellworld/camera/main")
        got = {name: streams.latest(name) for name in ("image_raw", "depth/image_raw",
                                                       "labels/image_raw")}
        pose = streams.latest("pose").pose
    for name, encoding in (("image_raw", "rgb8"), ("depth/image_raw", "32FC1"),
                           ("labels/image_raw", "mono8")):
        msg = got[name]
        assert (msg.width, msg.height, msg.encoding, msg.is_bigendian) == (640, 480, encoding, 0)
        assert msg.header.frame_id == "main_optical_frame"
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (0, 0)
    # the very images this process renders of the same world from the published pose
    world = build_world(load_scene(ROOT / "config" / "scenes" / "island.yaml"), table)
    p, q = pose.position, pose.orientation
    camera = Camera(Intrinsics(640, 480, 60.0), Pose.of([p.x, p.y, p.z], [q.x, q.y, q.z, q.w]))
    frame = make_renderer("traversal").render(
        VoxelScene(world.grid, world.origin, world.voxel_size, table.colors), camera)
    assert np.array_equal(as_array(got["image_raw"]), frame.rgb)
    assert np.array_equal(as_array(got["depth/image_raw"]), frame.depth)
    assert np.array_equal(as_array(got["labels/image_raw"]), frame.labels)
    assert 0.2 < (frame.labels != 0).mean() < 0.9, "the default camera frames the island"


def image_count(client, diagnostics, topic=f"{EYE}/image_raw") -> int:
    """The node's own count of messages published on ``topic``, from a fresh /diagnostics."""
    count = len(diagnostics) + 1
    client.wait_for(diagnostics, count=count, timeout=10)
    msg = diagnostics[count - 1]
    return int({kv.key: kv.value for kv in msg.status[0].values}[f"published.{topic}"])


def test_nothing_renders_while_nobody_watches_an_image(client):
    with NodeProcess({"scene": "sand_stream", "step_rate_hz": 50.0, **SMALL_EYE,
                      "cameras.eye.position": [0.8, -0.6, 1.0]}):
        diagnostics = client.collect("/diagnostics", DiagnosticArray, qos=10)
        # the pose and the camera infos are no images: watching them renders nothing
        poses = client.collect(f"{EYE}/pose", PoseStamped)
        infos = client.collect(f"{EYE}/camera_info", CameraInfo)
        client.wait_for(poses)
        image_count(client, diagnostics)
        assert image_count(client, diagnostics) == 0
        assert not infos
        depth = client.collect(f"{EYE}/depth/image_raw", Image)
        client.wait_for(depth, count=3)
        client.stop_collecting(depth)
        time.sleep(1.0)
        stopped = image_count(client, diagnostics)
        assert stopped >= 3
        image_count(client, diagnostics)
        assert image_count(client, diagnostics) == stopped, "renders stop with the last watcher"


def test_a_late_joiner_gets_the_last_frames_then_a_fresh_one_if_the_world_changed(client):
    with NodeProcess({**BOX, **SMALL_EYE}):
        spawn_cell(client, [9, 6, 5])
        first = Streams(client, EYE)
        seen = first.latest("labels/image_raw", where=lambda m: STONE in bytes(m.data))
        time.sleep(0.5)
        first.stop()
        diagnostics = client.collect("/diagnostics", DiagnosticArray, qos=10)
        before = image_count(client, diagnostics)
        with Client("cellworld_late_joiner") as late:
            streams = Streams(late, EYE)
            for name in ("image_raw", "depth/image_raw", "labels/image_raw", "camera_info",
                         "depth/camera_info", "labels/camera_info", "pose"):
                late.wait_for(streams.lists[name], timeout=5)
            assert bytes(streams.lists["labels/image_raw"][0].data) == bytes(seen.data)
            streams.stop()
        time.sleep(1.0)
        # the world changes while nobody watches: nothing renders
        spawn_cell(client, [3, 12, 2], "lava")
        image_count(client, diagnostics)
        assert image_count(client, diagnostics) == before
        with Client("cellworld_later_joiner") as later:
            streams = Streams(later, EYE)
            # (the latched old frame, unless the fresh one already replaced it in the
            # publisher's history of one), then the changed world within a period or so
            fresh = streams.latest("labels/image_raw", where=lambda m: 4 in bytes(m.data),
                                   timeout=10)
            assert bytes(fresh.data) != bytes(seen.data)


def send_pose(publisher, position, orientation, frame="world"):
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = position
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = orientation
    publisher.publish(msg)


def set_params(client, **values):
    request = SetParameters.Request(parameters=[
        Parameter(name.replace("__", "."), value=v).to_parameter_msg() for name, v in values.items()])
    return client.call("/cellworld/set_parameters", SetParameters, request).results[0]


def get_params(client, *names):
    reply = client.call("/cellworld/get_parameters", GetParameters,
                        GetParameters.Request(names=list(names)))
    return [parameter_value_to_python(v) for v in reply.values]


def test_bad_poses_are_ignored_with_one_warning_and_a_non_unit_quaternion_is_normalised(client):
    with NodeProcess({**BOX, **SMALL_EYE}) as node:
        poses = client.collect(f"{EYE}/pose", PoseStamped)
        start = client.wait_for(poses).pose
        publisher = client.node.create_publisher(PoseStamped, f"{EYE}/set_pose", 10)
        deadline = time.time() + 10
        while publisher.get_subscription_count() == 0 and time.time() < deadline:
            time.sleep(0.05)
        send_pose(publisher, [0.5, math.nan, 1.0], [0, 0, 0, 1])
        send_pose(publisher, [0.5, 0.5, 1.0], [0, 0, 0, 0])
        send_pose(publisher, [0.5, 0.5, 1.0], [0, 0, 0, 1], frame="map")
        time.sleep(1.5)
        assert len(poses) == 1 and poses[0].pose == start, "the camera did not move"
        warnings = [line for line in node.output().splitlines() if "set_pose" in line]
        assert len(warnings) == 1 and "WARN" in warnings[0], warnings
        send_pose(publisher, [0.5, 0.5, 1.0], [0, 0, 0, 2.0])
        moved = client.wait_for(poses, count=2)[-1].pose
        assert (moved.orientation.x, moved.orientation.y, moved.orientation.z,
                moved.orientation.w) == (0, 0, 0, 1.0)
        assert moved.position.z == 1.0
        send_pose(publisher, [0.5, 0.5, 1.0], [0, 0, 0, math.inf])
        time.sleep(1.0)
        warnings = [line for line in node.output().splitlines() if "set_pose" in line]
        assert len(warnings) == 2, "a good pose re-arms the warning"


FIELDS = ("width", "height", "fov_deg", "position", "look_at", "orientation", "renderer")


def test_bad_intrinsics_and_settings_are_refused_and_leave_the_camera_as_it_was(client):
    with NodeProcess({**BOX, **SMALL_EYE}):
        names = [f"cameras.eye.{f}" for f in FIELDS]
        before = get_params(client, *names)
        for values, reason in (({"cameras__eye__width": 0}, ""),
                               ({"cameras__eye__fov_deg": 200.0}, ""),
                               ({"cameras__eye__renderer": "povray"}, "traversal, open3d"),
                               ({"cameras__eye__position": [1.0, 2.0]}, "3 numbers"),
                               ({"cameras__eye__position": [1.0, 2.0, math.nan]}, "finite"),
                               ({"cameras__eye__look_at": [2.5, 0.3, 1.4]}, "no direction"),
                               ({"cameras__eye__orientation": [0.0, 0.0, 0.0, 1.0]}, "not both")):
            result = set_params(client, **values)
            assert not result.successful, values
            assert reason in result.reason, result.reason
        assert get_params(client, *names) == before
        # a valid change: new intrinsics, and a quaternion instead of the look-at in one call
        request = SetParametersAtomically.Request(parameters=[
            Parameter("cameras.eye.width", value=40).to_parameter_msg(),
            Parameter("cameras.eye.orientation", value=[1.0, 0.0, 0.0, 0.0]).to_parameter_msg(),
            Parameter("cameras.eye.look_at", Parameter.Type.DOUBLE_ARRAY, []).to_parameter_msg()])
        reply = client.call("/cellworld/set_parameters_atomically", SetParametersAtomically,
                            request)
        assert reply.result.successful, reply.result.reason
        streams = Streams(client, EYE)
        info = streams.latest("camera_info")
        image = streams.latest("image_raw")
        assert (info.width, image.width, image.height) == (40, 40, 48)
        assert streams.latest("pose").pose.orientation.x == 1.0, "looking straight down"


@pytest.mark.parametrize("params, message", [
    ({"cameras.eye.orientation": [0.0, 0.0, 0.0, 1.0]}, "not both"),
    ({"cameras.eye.widht": 64}, "unknown parameter"),
    ({"cameras.other.width": 64}, "unknown parameter"),
    ({"cameras.eye.renderer": "povray"}, "traversal, open3d"),
])
def test_a_bad_camera_configuration_stops_the_node_with_one_clear_message(params, message):
    with pytest.raises(RuntimeError, match="exited with 2") as failure:
        NodeProcess({**BOX, **SMALL_EYE, **params}, ready_timeout=60)
    assert message in str(failure.value) and "Traceback" not in str(failure.value)


def test_no_cameras_and_a_best_effort_override(client):
    with NodeProcess({**BOX, "cameras": []}):
        time.sleep(1.5)
        topics = [name for name, _ in client.node.get_topic_names_and_types()]
        assert not [t for t in topics if "/camera/" in t]
    override = f"qos_overrides.{EYE}/image_raw.publisher.reliability"
    with NodeProcess({**BOX, **SMALL_EYE, override: "best_effort"}):
        deadline, infos = time.time() + 10, []
        while not infos and time.time() < deadline:
            infos = client.node.get_publishers_info_by_topic(f"{EYE}/image_raw")
            time.sleep(0.1)
        assert infos and infos[0].qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
        depth = client.node.get_publishers_info_by_topic(f"{EYE}/depth/image_raw")
        assert depth[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE


def test_cellworld_picture_saves_what_a_camera_sees(tmp_path):
    picture = Path(sys.executable).parent / "cellworld_picture"
    with NodeProcess({**BOX, **SMALL_EYE}):
        for extra in ([], ["--depth"]):
            out = tmp_path / f"eye{len(extra)}.png"
            done = subprocess.run([str(picture), "--camera", "eye", *extra, str(out)],
                                  capture_output=True, text=True, timeout=60)
            assert done.returncode == 0, done.stderr
            data = out.read_bytes()
            assert data[:8] == b"\x89PNG\r\n\x1a\n"
            assert struct.unpack(">II", data[16:24]) == (64, 48)
        missing = subprocess.run([str(picture), "--camera", "nosuch", "--timeout", "5",
                                  str(tmp_path / "x.png")], capture_output=True, text=True,
                                 timeout=60)
        assert missing.returncode == 1 and "nosuch" in missing.stderr

"""The channel registry on a node of its own (the shape a camera gives: an image and a pose,
latched, and a set_pose topic): the node's outputs mirrored with one call, a camera added after
it on its first message, its pose also as a camera frame, and client messages delivered on the
executor's thread."""

import json
import threading
import time

import pytest
import rclpy
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import ParameterEvent
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import Image
from std_msgs.msg import Header

from cellworld_ros.client import free_port
from cellworld_ros.ros import live_view
from cellworld_ros.ros.live_view import BACKLOG, LiveView
from cellworld_ros.ros.messages import sim_time
from cellworld_ros.ros.node import EDITS_QOS, LATCHED
from cellworld_ros.ros.outputs import Outputs


@pytest.fixture
def camera_node():
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("cellworld", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    received = []

    def set_pose(msg):
        received.append((msg, threading.current_thread()))
    node.create_subscription(PoseStamped, "~/camera/front/set_pose", set_pose, 10)
    outputs = Outputs(node)
    port = free_port()
    view = LiveView.start(node, "127.0.0.1", port)
    view.mirror_outputs(outputs)  # the one call
    # the camera comes after it, as cameras added at run time would
    outputs.add("pose", PoseStamped, "~/camera/front/pose", LATCHED)
    outputs.add("image", Image, "~/camera/front/image_raw", LATCHED)
    stop = threading.Event()
    spinner = threading.Thread(target=lambda: [executor.spin_once(timeout_sec=0.05)
                                               for _ in iter(stop.is_set, True)])
    spinner.start()
    yield outputs, port, received, spinner, view
    stop.set()
    spinner.join(5)
    view.close()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def test_camera_topics_and_frames_reach_a_late_client_and_set_pose_runs_on_the_executor(
        camera_node, js):
    outputs, port, received, executor_thread, _ = camera_node
    stamp = sim_time(42, 0.05)
    pose = PoseStamped(header=Header(stamp=stamp, frame_id="world"))
    pose.pose.position.x, pose.pose.position.z = 1.5, 2.0
    pose.pose.orientation.w = 1.0
    outputs.publish("pose", pose)
    outputs.publish("image", Image(header=Header(stamp=stamp, frame_id="front_optical_frame"),
                            height=2, width=3, encoding="rgb8", step=9, data=bytes(range(18))))
    plan = {"subscribe": {"/cellworld/camera/front/pose": 1,
                          "/cellworld/camera/front/image_raw": 1,
                          "/cellworld/camera_frames": 1},
            "publish": [{"topic": "/cellworld/camera/front/set_pose",
                         "schemaName": "geometry_msgs/msg/PoseStamped",
                         "message": {"header": {"frame_id": "world"},
                                     "pose": {"position": {"x": 4, "y": 5, "z": 6},
                                              "orientation": {"w": 1}}}}]}
    seen = js.run("probe.js", f"ws://127.0.0.1:{port}", json.dumps(plan))["received"]
    stamp_ns = 42 * 50_000_000
    image = seen["/cellworld/camera/front/image_raw"][0]
    assert image["logTime"] == stamp_ns
    assert (image["message"]["width"], image["message"]["height"]) == (3, 2)
    assert image["message"]["encoding"] == "rgb8" and image["message"]["data"] == {"bytes": 18}
    assert seen["/cellworld/camera/front/pose"][0]["message"]["pose"]["position"]["x"] == 1.5
    frame = seen["/cellworld/camera_frames"][0]["message"]["transforms"][0]
    assert (frame["parentFrameId"], frame["childFrameId"]) == ("world", "front_optical_frame")
    assert frame["translation"] == {"x": 1.5, "y": 0, "z": 2}
    assert frame["rotation"] == {"x": 0, "y": 0, "z": 0, "w": 1}
    for _ in range(100):
        if received:
            break
        threading.Event().wait(0.05)
    msg, thread = received[0]
    assert (msg.pose.position.x, msg.pose.position.y, msg.pose.position.z) == (4.0, 5.0, 6.0)
    assert thread is executor_thread  # handed to the executor, not run on the SDK's thread


def test_nothing_is_serialized_for_a_channel_nobody_subscribes(camera_node, js, monkeypatch):
    outputs, port, _, _, _ = camera_node
    serialized = []
    original = live_view.serialize_message
    monkeypatch.setattr(live_view, "serialize_message",
                        lambda msg: serialized.append(type(msg).__name__) or original(msg))
    image = Image(header=Header(stamp=sim_time(1, 0.05)), height=1, width=1, encoding="mono8",
                  step=1, data=b"\x07")
    for _ in range(20):
        outputs.publish("image", image)
    assert serialized == []  # no client: the live view did nothing with them
    plan = {"subscribe": {"/cellworld/camera/front/image_raw": 1}}
    seen = js.run("probe.js", f"ws://127.0.0.1:{port}", json.dumps(plan))["received"]
    assert seen["/cellworld/camera/front/image_raw"][0]["message"]["data"] == {"bytes": 1}
    assert serialized == ["Image"]  # the latched one, for the new subscriber


def test_a_client_that_fell_behind_gets_the_latched_message_it_lost(camera_node, js):
    """The SDK drops a slow client's oldest message when its backlog is full; the last pose of a
    quiet (paused) world must still reach it."""
    outputs, port, _, _, _ = camera_node

    def pose(x: float) -> PoseStamped:
        msg = PoseStamped(header=Header(stamp=sim_time(1, 0.05), frame_id="world"))
        msg.pose.position.x, msg.pose.orientation.w = x, 1.0
        return msg

    side = 1448  # 2 MB images: a few of them fill the socket's buffers, then the backlog
    image = Image(header=Header(stamp=sim_time(1, 0.05)), height=side, width=side,
                  encoding="mono8", step=side, data=bytes(side * side))
    outputs.publish("pose", pose(1.0))
    outputs.publish("image", image)
    client = js.start("lossy.js", f"ws://127.0.0.1:{port}", "/cellworld/camera/front/pose",
                      "/cellworld/camera/front/image_raw")
    try:
        assert client.stdout.readline(), client.stderr.read()  # it stopped reading
        for _ in range(12):
            outputs.publish("image", image)
        time.sleep(0.5)  # the socket's buffers are full: what follows waits in the backlog
        outputs.publish("pose", pose(2.0))
        for _ in range(2 * BACKLOG):  # and pushes the pose out of it
            outputs.publish("image", image)
        out, err = client.communicate("4\n", timeout=60)  # read on for 4 s
    finally:
        client.kill()
    assert client.returncode == 0, err
    poses = json.loads(out.strip().splitlines()[-1])["poses"]
    assert poses and poses[-1] == 2.0, poses


def test_only_state_topics_go_out_again(camera_node):
    """A repeated pose or image is the same state; a repeated ~/edits message would read as
    another edit."""
    outputs, _, _, _, view = camera_node
    outputs.add("edits", ParameterEvent, "~/edits", EDITS_QOS)
    outputs.publish("edits", ParameterEvent(node="spawn"))
    outputs.publish("pose", PoseStamped())
    resent = {m.channel.topic(): m.resent for m in view._mirrors.values()}
    assert resent == {"/cellworld/camera/front/pose": True, "/cellworld/edits": False}

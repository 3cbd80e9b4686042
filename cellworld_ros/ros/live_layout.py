"""The Foxglove layout shipped with the live view (``config/foxglove_layout.json``).

Built with the SDK's ``foxglove.layouts``: a 3D panel with the world (the cloud as cubes, the
voxel grid and the markers one click away), the camera frames and the brush (its "publish
point" tool sends ``/clicked_point``); the default camera's image; the diagnostics; a spawn
button and the node's parameters; the default agent's camera, a Teleop panel on its ``cmd_vel``
and its state. ``cellworld_layout`` rewrites the file; a test rebuilds it
and compares.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import foxglove.layouts as fl

from .paths import config_dir

FILE = "foxglove_layout.json"
#: The camera the layout shows (the node's default camera).
CAMERA = "main"
#: The agent the layout drives and watches, and the camera riding on it (config/cellworld.yaml).
AGENT, AGENT_CAMERA = "scout", "scout_eye"
#: Teleop messages a second while a button is held: well within the node's 0.5 s
#: agent_cmd_timeout_s, so the agent does not stop between two.
TELEOP_RATE_HZ = 10.0
#: What the spawn button sends: a ball of sand above the island's summit.
SPAWN_REQUEST = {"parameters": [
    {"name": "sphere", "value": {"type": 8, "double_array_value": [6.4, 6.4, 5.5, 0.4]}},
    {"name": "element", "value": {"type": 4, "string_value": "sand"}}]}


def build(node: str = "/cellworld", frame_id: str = "world", camera: str = CAMERA,
          voxel_size: float = 0.1) -> fl.Layout:
    three_d = fl.ThreeDeePanel(title="world", config=fl.ThreeDeeConfig(
        follow_tf=frame_id,
        camera_state=fl.ThreeDeeCameraState(distance=22.0, phi=55.0, theta_offset=30.0,
                                            target_offset=(6.4, 6.4, 1.5), perspective=True),
        topics={
            f"{node}/points": fl.BaseRendererPointCloudTopicSettings(
                visible=True, point_shape="cube", cube_size=voxel_size, color_mode="rgb",
                color_field="rgb"),
            f"{node}/voxel_grid": fl.BaseRendererVoxelGridTopicSettings(
                visible=False, color_mode="rgba-fields"),
            f"{node}/markers": fl.BaseRendererRosMarkerTopicSettings(visible=False),
            f"{node}/camera_frames": fl.BaseRendererBaseSettings(visible=True),
        },
        publish=fl.ThreeDeePublishSettings(type="point", point_topic="/clicked_point")))
    image = fl.ImagePanel(title=f"camera {camera}", config=fl.ImageConfig(
        image_mode=fl.ImageModeConfig(image_topic=f"{node}/camera/{camera}/image_raw",
                                      calibration_topic=f"{node}/camera/{camera}/camera_info")))
    diagnostics = fl.DiagnosticsSummaryPanel(title="diagnostics", config=fl.DiagnosticsSummaryConfig(
        topic_to_render="/diagnostics"))
    spawn = fl.ServiceCallPanel(title="spawn", config=fl.ServiceCallConfig(
        service_name=f"{node}/spawn", request_payload=json.dumps(SPAWN_REQUEST, indent=2),
        button_text="spawn sand", editing_mode=True, layout="vertical"))
    agent = f"{node}/agents/{AGENT}"
    teleop = fl.TeleopPanel(title=f"drive {AGENT}", config=fl.TeleopConfig(
        topic=f"{agent}/cmd_vel", publish_rate=TELEOP_RATE_HZ, auto_send_stop_on_release=True,
        up_button=fl.TeleopButton(field="linear-x", value=0.5),
        down_button=fl.TeleopButton(field="linear-x", value=-0.5),
        left_button=fl.TeleopButton(field="angular-z", value=1.0),
        right_button=fl.TeleopButton(field="angular-z", value=-1.0)))
    eye = fl.ImagePanel(title=f"camera {AGENT_CAMERA}", config=fl.ImageConfig(
        image_mode=fl.ImageModeConfig(
            image_topic=f"{node}/camera/{AGENT_CAMERA}/image_raw",
            calibration_topic=f"{node}/camera/{AGENT_CAMERA}/camera_info")))
    state = fl.RawMessagesPanel(title=f"{AGENT} state", config=fl.RawMessagesConfig(
        topic_path=f"{agent}/state.data"))
    side = fl.SplitContainer(direction="column", items=[
        fl.SplitItem(proportion=2, content=image),
        fl.SplitItem(proportion=1, content=diagnostics),
        fl.SplitItem(proportion=2, content=fl.TabContainer(tabs=[
            fl.TabItem(title="spawn", content=spawn),
            fl.TabItem(title="parameters", content=fl.ParametersPanel())])),
        fl.SplitItem(proportion=2, content=fl.SplitContainer(direction="row", items=[
            fl.SplitItem(proportion=1, content=eye),
            fl.SplitItem(proportion=1, content=fl.TabContainer(tabs=[
                fl.TabItem(title=f"drive {AGENT}", content=teleop),
                fl.TabItem(title="state", content=state)]))])),
    ])
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=3, content=three_d), fl.SplitItem(proportion=2, content=side)]))


def layout_json(layout: fl.Layout) -> str:
    """The layout as the committed file holds it (indented, for readable diffs)."""
    return json.dumps(json.loads(layout.to_json()), indent=1) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="cellworld_layout", description=__doc__.splitlines()[0])
    parser.add_argument("output", nargs="?", type=Path, default=config_dir() / FILE)
    args = parser.parse_args(argv)
    args.output.write_text(layout_json(build()))
    print(args.output)
    return 0


if __name__ == "__main__":
    sys.exit(main())

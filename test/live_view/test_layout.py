"""The Foxglove layout in config/ is what foxglove.layouts builds from live_layout.py."""

import json

import yaml

from cellworld_ros.ros import live_layout, live_view
from cellworld_ros.ros.parameters import SPECS
from cellworld_ros.ros.paths import config_dir


def test_committed_layout_is_rebuilt_exactly():
    committed = (config_dir() / live_layout.FILE).read_text()
    assert committed == live_layout.layout_json(live_layout.build()), (
        "config/foxglove_layout.json is stale: run python -m cellworld_ros.ros.live_layout")


def test_layout_shows_the_channels_the_live_view_serves():
    layout = json.loads((config_dir() / live_layout.FILE).read_text())
    three_d = layout["content"]["items"][0]["content"]
    topics = three_d["config"]["topics"]
    assert topics["/cellworld/points"]["visible"] is True  # the default world view
    assert topics["/cellworld/voxel_grid"]["visible"] is False  # one click away
    assert {"/cellworld" + live_view.VOXEL_TOPIC[1:],
            "/cellworld" + live_view.FRAMES_TOPIC[1:]} <= set(topics)
    assert three_d["config"]["publish"] == {"type": "point", "pointTopic": "/clicked_point"}
    text = json.dumps(layout)
    for name in ("/cellworld/spawn", "/diagnostics", "/cellworld/camera/main/image_raw"):
        assert name in text



def _panels(item) -> list[dict]:
    """Every panel of a layout's content tree."""
    if isinstance(item, dict):
        if item.get("type") == "panel":
            return [item]
        return [p for value in item.values() for p in _panels(value)]
    if isinstance(item, list):
        return [p for value in item for p in _panels(value)]
    return []


def test_layout_drives_and_watches_the_default_agent():
    """A Teleop panel on the default configuration's agent, the camera on it, its state; the
    live view takes the Teleop panel's messages."""
    config = yaml.safe_load((config_dir() / "cellworld.yaml").read_text())
    params = next(iter(config.values()))["ros__parameters"]
    agent, camera = live_layout.AGENT, live_layout.AGENT_CAMERA
    assert agent in params["agents"] and params[f"cameras.{camera}.mount"] == agent
    panels = _panels(json.loads((config_dir() / live_layout.FILE).read_text())["content"])
    by_type = {}
    for panel in panels:
        by_type.setdefault(panel["panelType"], []).append(panel.get("config", {}))
    [teleop] = by_type["Teleop"]
    assert teleop["topic"] == f"/cellworld/agents/{agent}/cmd_vel"
    # repeated faster than the node's command timeout, which would stop the agent between two
    assert teleop["publishRate"] > 1.0 / SPECS["agent_cmd_timeout_s"].default
    assert teleop["upButton"] == {"field": "linear-x", "value": 0.5}
    assert teleop["leftButton"]["field"] == "angular-z" and teleop["leftButton"]["value"] > 0
    assert teleop["autoSendStopOnRelease"] is True
    images = {c["imageMode"]["imageTopic"] for c in by_type["Image"]}
    assert images == {"/cellworld/camera/main/image_raw",
                      f"/cellworld/camera/{camera}/image_raw"}
    assert [c["topicPath"] for c in by_type["RawMessages"]] == [
        f"/cellworld/agents/{agent}/state.data"]
    assert live_view._accepts_client_messages(teleop["topic"])
    assert not live_view._accepts_client_messages(f"/cellworld/agents/{agent}/odom")

"""The Foxglove layout in config/ is what foxglove.layouts builds from live_layout.py."""

import json

from cellworld_ros.ros import live_layout, live_view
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

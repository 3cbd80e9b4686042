"""The node's Fast DDS profile: the one in config/, or its variant for discovery on this host."""

from pathlib import Path

import pytest

from cellworld_ros.ros import middleware
from cellworld_ros.ros.paths import config_dir

PROFILE = config_dir() / middleware.FASTDDS_PROFILE


def _participant_transports(text: str) -> str:
    return text[text.index("<userTransports>"):text.index("</userTransports>")]


@pytest.mark.parametrize("environ, local", [
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}, True),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "localhost", "ROS_LOCALHOST_ONLY": "0"}, True),
    ({"ROS_LOCALHOST_ONLY": "1"}, True),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_LOCALHOST_ONLY": "1"}, False),
    ({}, False),
])
def test_the_node_profile_follows_the_discovery_range(environ, local, tmp_path, monkeypatch):
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # the variant is written there
    middleware.tempfile.tempdir = None  # read TMPDIR again
    try:
        middleware.use_node_profile(environ)
    finally:
        middleware.tempfile.tempdir = None
    chosen = Path(environ["FASTRTPS_DEFAULT_PROFILES_FILE"])
    assert environ["RMW_FASTRTPS_USE_QOS_FROM_XML"] == "1"
    if not local:
        assert chosen == PROFILE
        return
    # on this host only, rmw_fastrtps brings a loopback UDP transport of its own: the profile's
    # UDP would stand beside it, and a subscriber up before the node found it seconds later
    assert chosen.parent.parent == tmp_path
    original, variant = PROFILE.read_text(), chosen.read_text()
    assert "cellworld_udp" in _participant_transports(original)
    assert "cellworld_udp" not in _participant_transports(variant)
    assert "cellworld_shm" in _participant_transports(variant)
    assert variant == original.replace(middleware._OWN_UDP, "")


def test_a_profile_named_by_the_environment_is_kept():
    environ = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
               "FASTDDS_DEFAULT_PROFILES_FILE": "/elsewhere/mine.xml"}
    middleware.use_node_profile(environ)
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in environ


def test_an_unwritable_temporary_folder_keeps_the_profile(tmp_path, monkeypatch):
    blocked = tmp_path / "file"
    blocked.write_text("")  # a file where the folder would go: nothing can be written under it
    monkeypatch.setattr(middleware.tempfile, "gettempdir", lambda: str(blocked))
    assert middleware.localhost_profile(PROFILE) == PROFILE

"""The node's Fast DDS profile: the one in config/, or its variant for discovery on this host."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from cellworld_ros.client import NodeProcess
from cellworld_ros.ros import middleware
from cellworld_ros.ros.paths import config_dir
from fastdds import UDP_ONLY

PROFILE = config_dir() / middleware.FASTDDS_PROFILE


def _participant_transports(text: str) -> str:
    return text[text.index("<userTransports>"):text.index("</userTransports>")]


@pytest.fixture
def private(tmp_path, monkeypatch):
    """A folder of the user's own for the variant (XDG_RUNTIME_DIR, as a login session has)."""
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path))
    return tmp_path / "cellworld_ros"


@pytest.mark.parametrize("environ, local", [
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}, True),
    ({"ROS_LOCALHOST_ONLY": "1", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}, True),  # rcl's order
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "nonsense"}, True),  # rcl: an unknown range is LOCALHOST
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_STATIC_PEERS": "192.0.2.7"}, False),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_LOCALHOST_ONLY": "0"}, False),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}, False),
    ({}, False),
])
def test_the_node_profile_follows_the_discovery_range(environ, local, private):
    middleware.use_node_profile(environ)
    chosen = Path(environ["FASTRTPS_DEFAULT_PROFILES_FILE"])
    assert environ["RMW_FASTRTPS_USE_QOS_FROM_XML"] == "1"
    if not local:
        assert chosen == PROFILE
        return
    # on this host only, the profile's own UDP transport beside what rmw_fastrtps sets up made a
    # subscriber that was up before the node find it seconds later
    assert chosen.parent == private
    assert oct(private.stat().st_mode & 0o777) == "0o700"
    original, variant = PROFILE.read_text(), chosen.read_text()
    assert middleware.OWN_UDP in _participant_transports(original)
    assert middleware.OWN_UDP not in _participant_transports(variant)
    assert "cellworld_shm" in _participant_transports(variant)
    # everything else is kept: the writers' profiles, the discovery settings
    for kept in ("/cellworld/points", "ASYNCHRONOUS", "<count>20</count>", "104857600"):
        assert kept in variant


def test_a_profile_named_by_the_environment_is_kept():
    environ = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
               "FASTDDS_DEFAULT_PROFILES_FILE": "/elsewhere/mine.xml"}
    middleware.use_node_profile(environ)
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in environ


def test_the_profile_itself_where_no_variant_can_be_made(tmp_path, monkeypatch):
    blocked = tmp_path / "file"
    blocked.write_text("")  # a file where the folder would go
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(blocked))
    assert middleware.localhost_profile(PROFILE) == PROFILE
    shared = tmp_path / "shared"
    (shared / "cellworld_ros").mkdir(parents=True, mode=0o777)
    os.chmod(shared / "cellworld_ros", 0o777)  # writable by others: not trusted
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(shared))
    assert middleware.localhost_profile(PROFILE) == PROFILE
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path))
    assert middleware.localhost_profile(tmp_path / "missing.xml") == tmp_path / "missing.xml"
    edited = tmp_path / "edited.xml"
    edited.write_text(PROFILE.read_text().replace(middleware.OWN_UDP, "their_udp"))
    assert middleware.localhost_profile(edited) == edited  # no transport of ours to take out


#: A subscriber whose participant has UDP alone (no shared memory): prints the first cloud's
#: width once it has one.
_UDP_SUBSCRIBER = textwrap.dedent("""
    from sensor_msgs.msg import PointCloud2
    from cellworld_ros.client import Client
    with Client("udp_only_subscriber") as client:
        clouds = client.collect("/cellworld/points", PointCloud2)
        client.wait_for(clouds, timeout=120)
        print(clouds[0].width, flush=True)
""")
def test_a_subscriber_with_udp_alone_gets_the_cloud_on_this_host(tmp_path, private):
    profile = tmp_path / "udp_only.xml"
    profile.write_text(UDP_ONLY)
    local = {k: v for k, v in os.environ.items() if k not in (
        "ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS", "FASTRTPS_DEFAULT_PROFILES_FILE",
        "FASTDDS_DEFAULT_PROFILES_FILE")}
    local["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    with NodeProcess({"scene": "sandbox"}, env=local,
                     wait_for_kernel=False):
        out = subprocess.run([sys.executable, "-c", _UDP_SUBSCRIBER], capture_output=True,
                             text=True, timeout=180,
                             env={**local, "FASTRTPS_DEFAULT_PROFILES_FILE": str(profile)})
    assert out.returncode == 0, out.stderr[-2000:]
    assert int(out.stdout.split()[-1]) > 0


@pytest.mark.parametrize("named", [None, "/somewhere/own_profile.xml"])
def test_a_client_process_takes_the_node_profile_and_leaves_the_environment_as_it_was(
        monkeypatch, private, named):
    # the package's own clients speak through the node's transports (found at once), and the
    # processes they start later (a node) get the environment they would have had
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    for name in ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE",
                 "RMW_FASTRTPS_USE_QOS_FROM_XML"):
        monkeypatch.delenv(name, raising=False)
    if named:
        monkeypatch.setenv("FASTRTPS_DEFAULT_PROFILES_FILE", named)
    with middleware.node_profile_for_this_process():
        inside = Path(os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"])
        assert inside == Path(named) if named else inside.parent == private
        assert "RMW_FASTRTPS_USE_QOS_FROM_XML" not in os.environ  # rmw's QoS for its endpoints
    assert os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE") == named
    assert "RMW_FASTRTPS_USE_QOS_FROM_XML" not in os.environ

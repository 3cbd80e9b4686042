"""The node's Fast DDS settings, set in the environment before rclpy starts."""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import MutableMapping
from pathlib import Path

from .paths import config_dir

#: The node's Fast DDS profile, in the config folder (its comments say what it sets and why).
FASTDDS_PROFILE = "fastdds_large_messages.xml"
_PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
#: The profile's own UDP transport, in its participant's list of transports.
_OWN_UDP = "        <transport_id>cellworld_udp</transport_id>\n"


def localhost_only(environ: MutableMapping[str, str] = os.environ) -> bool:
    """Whether ROS 2 discovery is kept to this host (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST,
    or the older ROS_LOCALHOST_ONLY=1 where the range is not set)."""
    given = environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "")
    if given:
        return given.upper() == "LOCALHOST"
    return environ.get("ROS_LOCALHOST_ONLY", "") == "1"


def localhost_profile(profile: Path) -> Path:
    """``profile`` without its own UDP transport, written once into the temporary folder.

    With discovery kept to this host, rmw_fastrtps adds a UDP transport of its own, bound to
    the loopback interface; beside the profile's, a participant that started before the node
    (a subscriber waiting for it) reached the node only at its next periodic announcement,
    every 3 s: a warm start took 3.7 s to the first ~/points instead of 1.6-2.1 s. The profile
    itself where it has no such line, or the variant cannot be written."""
    text = profile.read_text()
    if _OWN_UDP not in text:
        return profile
    variant = text.replace(_OWN_UDP, "")
    digest = hashlib.blake2b(variant.encode(), digest_size=8).hexdigest()
    target = Path(tempfile.gettempdir()) / f"cellworld_ros-{os.getuid()}" / (
        f"{profile.stem}_localhost_{digest}.xml")
    if target.exists():
        return target
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        partial = target.with_name(f"{target.name}.{os.getpid()}")
        partial.write_text(variant)
        os.replace(partial, target)  # whole or not at all: another node may read it now
    except OSError:
        return profile
    return target


def use_node_profile(environ: MutableMapping[str, str] = os.environ) -> None:
    """Point Fast DDS at the node's profile (its variant for discovery on this host only:
    :func:`localhost_profile`), and let the profile's publication modes and history memory
    policies apply, unless the environment names a profile file of its own. Raises
    DataNotFoundError where the config folder cannot be found."""
    if any(name in environ for name in _PROFILE_VARIABLES):
        return
    profile = config_dir() / FASTDDS_PROFILE
    if localhost_only(environ):
        profile = localhost_profile(profile)
    environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(profile)
    environ.setdefault("RMW_FASTRTPS_USE_QOS_FROM_XML", "1")

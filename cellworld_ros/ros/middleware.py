"""The node's Fast DDS settings, set in the environment before rclpy starts."""

from __future__ import annotations

import os
from collections.abc import MutableMapping

from .paths import config_dir

#: The node's Fast DDS profile, in the config folder (its comments say what it sets and why).
FASTDDS_PROFILE = "fastdds_large_messages.xml"
_PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def use_node_profile(environ: MutableMapping[str, str] = os.environ) -> None:
    """Point Fast DDS at the node's profile, and let the profile's publication modes and history
    memory policies apply, unless the environment names a profile file of its own. Raises
    DataNotFoundError where the config folder cannot be found."""
    if any(name in environ for name in _PROFILE_VARIABLES):
        return
    environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(config_dir() / FASTDDS_PROFILE)
    environ.setdefault("RMW_FASTRTPS_USE_QOS_FROM_XML", "1")

"""The node's Fast DDS settings, set in the environment before rclpy starts."""

from __future__ import annotations

import hashlib
import os
import stat
import tempfile
import xml.etree.ElementTree as ElementTree
from collections.abc import Iterator, MutableMapping
from contextlib import contextmanager
from pathlib import Path

from .paths import config_dir

#: The node's Fast DDS profile, in the config folder (its comments say what it sets and why).
FASTDDS_PROFILE = "fastdds_large_messages.xml"
_PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
#: The profile's own UDP transport, by its transport_id.
OWN_UDP = "cellworld_udp"
_NAMESPACE = "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"


def localhost_only(environ: MutableMapping[str, str] = os.environ) -> bool:
    """Whether rcl keeps discovery to this host, decided as Jazzy's rcl decides it:
    ROS_LOCALHOST_ONLY=1 first, then ROS_AUTOMATIC_DISCOVERY_RANGE, where an unset or empty
    value, SUBNET, SYSTEM_DEFAULT and OFF are not this host only, and LOCALHOST or a value
    rcl does not know are."""
    if environ.get("ROS_LOCALHOST_ONLY", "") == "1":
        return True
    return environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "") not in (
        "", "SUBNET", "SYSTEM_DEFAULT", "OFF")


def without_own_udp(text: str) -> str | None:
    """The profile ``text`` with OWN_UDP taken out of its participants' transports, or None
    where it has none there (or is not XML)."""
    ElementTree.register_namespace("", _NAMESPACE)
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError:
        return None
    taken = False
    for transports in root.iter(f"{{{_NAMESPACE}}}userTransports"):
        for entry in list(transports):
            named = (entry.text or "").strip()
            if entry.tag == f"{{{_NAMESPACE}}}transport_id" and named == OWN_UDP:
                transports.remove(entry)
                taken = True
    if not taken:
        return None
    return ElementTree.tostring(root, encoding="unicode", xml_declaration=True) + "\n"


def _private_folder() -> Path | None:
    """A folder of this user's alone for the profile's variant ($XDG_RUNTIME_DIR, else the
    user's cache folder), made if missing; None where there is none we own."""
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    base = Path(runtime) if runtime else Path(
        os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    folder = base / "cellworld_ros"
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        info = folder.lstat()
    except OSError:
        return None
    if not stat.S_ISDIR(info.st_mode) or info.st_uid != os.getuid() or info.st_mode & 0o022:
        return None  # a link, another user's or writable by others: not ours to trust
    return folder


def localhost_profile(profile: Path) -> Path:
    """``profile`` without its own UDP transport (OWN_UDP), written once into a folder of the
    user's own; the profile itself where it has no such transport or the variant cannot be
    written.

    With discovery kept to this host, a subscriber that was up before the node (the bench's, a
    user's ``ros2 topic echo``) matched the node's writers, with the profile's own UDP
    transport beside what rmw_fastrtps sets up for this host, only at its next periodic
    announcement, 3 s after it started: a warm start took 3.6-3.7 s to the first ~/points in
    every start measured. Without it, more than half of the starts take 1.7-2.7 s. The node still
    speaks UDP on this host, through what rmw_fastrtps sets up for it (a subscriber with UDP
    alone receives its cloud: test_middleware; with discovery over the subnet the same variant
    gets that subscriber nothing, so it is used on this host only)."""
    try:
        variant = without_own_udp(profile.read_text())
    except OSError:
        return profile
    folder = _private_folder()
    if variant is None or folder is None:
        return profile
    digest = hashlib.blake2b(variant.encode(), digest_size=8).hexdigest()
    target = folder / f"{profile.stem}_localhost_{digest}.xml"
    if target.is_file():
        return target
    try:
        handle, partial = tempfile.mkstemp(dir=folder, prefix=target.name, suffix=".partial")
        with os.fdopen(handle, "w") as out:
            out.write(variant)
        os.replace(partial, target)  # whole or not at all: another node may read it now
    except OSError:
        return profile
    return target


def use_node_profile(environ: MutableMapping[str, str] = os.environ) -> None:
    """Point Fast DDS at the node's profile (its variant where discovery is kept to this host
    and no static peers are named: :func:`localhost_profile`), and let the profile's
    publication modes and history memory policies apply, unless the environment names a
    profile file of its own. Raises DataNotFoundError where the config folder cannot be
    found."""
    if any(name in environ for name in _PROFILE_VARIABLES):
        return
    profile = config_dir() / FASTDDS_PROFILE
    if localhost_only(environ) and not environ.get("ROS_STATIC_PEERS"):
        profile = localhost_profile(profile)
    environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(profile)
    environ.setdefault("RMW_FASTRTPS_USE_QOS_FROM_XML", "1")


@contextmanager
def node_profile_for_this_process() -> Iterator[None]:
    """Within the block, the node's profile file (:func:`use_node_profile`) but rmw_fastrtps'
    own QoS for the endpoints (with the profile's, nine of the ROS tests' service calls went
    unanswered); the environment as it was after it. For a client of the node (this
    package's own, the ``cellworld`` commands), whose first Fast DDS participant, made within
    the block, reads the profile once for the whole process, while the processes it starts
    later get the environment they would have had.

    The same transports on both sides find each other at once: a subscriber on rmw_fastrtps'
    own settings, up less than a second before the node, matched its writers in about half
    the starts only at its own next periodic announcement, 3 s after it started (warm starts
    to the first ~/points took 3.6-3.7 s, against 1.2-1.5 s with the node's profile on both
    sides)."""
    names = (*_PROFILE_VARIABLES, "RMW_FASTRTPS_USE_QOS_FROM_XML")
    before = {name: os.environ.get(name) for name in names}
    try:
        use_node_profile()
        if before["RMW_FASTRTPS_USE_QOS_FROM_XML"] is None:
            os.environ.pop("RMW_FASTRTPS_USE_QOS_FROM_XML", None)
        yield
    finally:
        for name, value in before.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value

"""ROS 2 messages as the Foxglove WebSocket protocol carries them: schemas, log times, JSON.

Plain functions for the live view (:mod:`live_view`): the ``ros2msg`` text of a message or
service type (dependencies written ``MSG: std_msgs/Header``, as foxglove_bridge and rosbag2
write them), the header stamp of a message as nanoseconds, and a message built from the JSON a
client publishes.
"""

from __future__ import annotations

import struct
import sys
from functools import lru_cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from .serialized import is_serialized


def type_name(msg_type) -> str:
    """``sensor_msgs/msg/PointCloud2`` for the class ``sensor_msgs.msg.PointCloud2`` (a service
    request or response class gives ``pkg/srv/Name_Request`` / ``_Response``)."""
    package, kind = msg_type.__module__.split(".")[:2]
    return f"{package}/{kind}/{msg_type.__name__}"


@lru_cache(maxsize=None)
def _typestore():
    return get_typestore(Stores.ROS2_JAZZY)


def _share_dirs() -> list[Path]:
    """Where the interface files of the installed ROS packages lie."""
    import os
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return [Path(p) / "share" for p in prefixes + [sys.prefix]]


@lru_cache(maxsize=None)
def ros2msg_schema(name: str) -> str:
    """The ``ros2msg`` schema of a message type (``pkg/msg/Name``) or of a service's request or
    response (``pkg/srv/Name_Request``): the definition, then each dependency after a line of
    ``=`` and ``MSG: pkg/Name``."""
    store = _typestore()
    if name not in store.types and "/srv/" in name:
        package, _, rest = name.split("/")
        service, part = rest.rsplit("_", 1)
        for share in _share_dirs():
            path = share / package / "srv" / f"{service}.srv"
            if path.is_file():
                lines = path.read_text().splitlines()
                cut = next(i for i, line in enumerate(lines) if line.strip() == "---")
                text = "\n".join(lines[:cut] if part == "Request" else lines[cut + 1:])
                if not text.strip():
                    return ""
                # parsed as a message of the package, so that relative field types resolve
                as_message = f"{package}/msg/{rest}"
                store = get_typestore(Stores.ROS2_JAZZY)  # a fresh store: registering mutates
                store.register(get_types_from_msg(text, as_message))
                return store.generate_msgdef(as_message, ros_version=2)[0]
        else:
            msg = f"no interface file for {name} (looked in {', '.join(map(str, _share_dirs()))})"
            raise LookupError(msg)
    text, _ = store.generate_msgdef(name, ros_version=2)
    return text


def stamp_ns(msg, serialized_type=None) -> int | None:
    """The header stamp of a message, in nanoseconds, or None where it has none.

    ``msg`` may be serialized CDR bytes of ``serialized_type``: a message whose first field is
    a header has its stamp right after the 4-byte encapsulation header; a MarkerArray has its
    first marker's header after the array's length.
    """
    if is_serialized(msg):
        fields = getattr(serialized_type, "get_fields_and_field_types", dict)()
        first = next(iter(fields.items()), (None, None))
        if first == ("header", "std_msgs/Header"):
            at = 4
        elif first == ("markers", "sequence<visualization_msgs/Marker>"):
            if len(msg) < 16 or struct.unpack_from("<I", msg, 4)[0] == 0:
                return None
            at = 8
        else:
            return None
        sec, nanosec = struct.unpack_from("<iI", msg, at)
        return sec * 1_000_000_000 + nanosec
    for path in ("header.stamp", "stamp", "clock"):
        value = msg
        for part in path.split("."):
            value = getattr(value, part, None)
        if value is not None and hasattr(value, "nanosec"):
            return value.sec * 1_000_000_000 + value.nanosec
    markers = getattr(msg, "markers", None)
    return stamp_ns(markers[0]) if markers else None


def from_json(msg_type, document):
    """A message of ``msg_type`` with the fields of a JSON object (nested objects for nested
    messages; fields not given keep their defaults). Raises ValueError naming a bad field."""
    if not isinstance(document, dict):
        msg = f"{type_name(msg_type)}: expected a JSON object, got {type(document).__name__}"
        raise ValueError(msg)
    message = msg_type()
    fields = msg_type.get_fields_and_field_types()
    for key, value in document.items():
        if key not in fields:
            msg = f"{type_name(msg_type)} has no field {key!r}; fields: {', '.join(fields)}"
            raise ValueError(msg)
        current = getattr(message, key)
        if hasattr(current, "get_fields_and_field_types"):
            value = from_json(type(current), value)
        elif isinstance(current, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        try:
            setattr(message, key, value)
        except (TypeError, ValueError, AssertionError) as exc:
            msg = f"{type_name(msg_type)}.{key}: {exc}"
            raise ValueError(msg) from None
    return message

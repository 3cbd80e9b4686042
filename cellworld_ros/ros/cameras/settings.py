"""A camera's settings from its parameters, checked as a whole.

The parameters ``cameras.<name>.<field>`` (see ``parameters.CAMERA_FIELDS``) give one
:class:`CameraSettings`. A change at run time is checked by building the settings the change
would give: if that fails, the change is refused with the reason and nothing changes.
"""

from __future__ import annotations

import array
from dataclasses import dataclass

from ...render.camera import Camera, CameraError, Intrinsics, Pose
from ...render.renderers import RENDERERS
from ..parameters import CAMERA_FIELDS, camera_parameter


@dataclass(frozen=True)
class CameraSettings:
    name: str
    intrinsics: Intrinsics
    pose: Pose  # as the parameters place it (set_pose may move the camera from there)
    rate_hz: float
    renderer: str
    mount: str = ""  # the agent it rides on ('' = none)
    #: its pose in the agent's body frame: (position xyz, quaternion xyzw), None = the eyes'
    mount_offset: tuple | None = None

    def camera(self, pose: Pose | None = None) -> Camera:
        return Camera(self.intrinsics, pose or self.pose)


def _unset(value) -> bool:
    return value is None or (isinstance(value, (list, tuple, array.array)) and len(value) == 0)


def _vector(name: str, field: str, value, count: int) -> list[float]:
    """A list of ``count`` numbers (rclpy hands arrays over as lists or array.array)."""
    items = list(value) if isinstance(value, (list, tuple, array.array)) else None
    if (items is None or len(items) != count
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in items)):
        shown = items if items is not None else value
        msg = f"{camera_parameter(name, field)} must be {count} numbers, got {shown!r}"
        raise CameraError(msg)
    return [float(v) for v in items]


#: Fields a camera's values may lack (their defaults: not mounted).
OPTIONAL_FIELDS = ("mount", "mount_offset")


def settings_from_values(name: str, values: dict) -> CameraSettings:
    """The settings of camera ``name`` from its field values; CameraError names the parameter
    that is wrong and what is allowed."""
    missing = sorted(set(CAMERA_FIELDS) - set(values) - set(OPTIONAL_FIELDS))
    if missing:
        msg = f"camera {name!r} lacks {', '.join(missing)}"
        raise CameraError(msg)
    where = f"camera {name!r}"
    try:
        intrinsics = Intrinsics(values["width"], values["height"], float(values["fov_deg"]))
    except CameraError as exc:
        raise CameraError(f"{where}: {exc}") from None
    if values["renderer"] not in RENDERERS:
        msg = (f"{camera_parameter(name, 'renderer')} must be one of {', '.join(RENDERERS)}, "
               f"got {values['renderer']!r}")
        raise CameraError(msg)
    rate = float(values["rate_hz"])
    if not 0.0 < rate <= 1000.0:
        msg = f"{camera_parameter(name, 'rate_hz')} must be in (0, 1000], got {rate}"
        raise CameraError(msg)
    position = _vector(name, "position", values["position"], 3)
    orientation, look_at = values["orientation"], values["look_at"]
    if not _unset(orientation) and not _unset(look_at):
        msg = (f"{where}: set {camera_parameter(name, 'orientation')} or "
               f"{camera_parameter(name, 'look_at')}, not both (unset one in the same call, "
               f"or give the other as [])")
        raise CameraError(msg)
    try:
        if not _unset(orientation):
            pose = Pose.of(position, _vector(name, "orientation", orientation, 4))
        elif not _unset(look_at):
            pose = Pose.looking_at(position, _vector(name, "look_at", look_at, 3))
        else:
            msg = (f"{where} needs {camera_parameter(name, 'orientation')} [x, y, z, w] or "
                   f"{camera_parameter(name, 'look_at')} [x, y, z]")
            raise CameraError(msg)
    except CameraError as exc:
        text = str(exc)
        raise CameraError(text if text.startswith(where) else f"{where}: {text}") from None
    mount = values.get("mount") or ""
    offset = values.get("mount_offset")
    if _unset(offset):
        offset = None
    else:
        items = list(offset) if isinstance(offset, (list, tuple, array.array)) else [offset]
        count = 7 if len(items) == 7 else 3
        numbers = _vector(name, "mount_offset", items, count)
        try:
            rotation = Pose.of(numbers[:3], numbers[3:] if count == 7 else [0, 0, 0, 1])
        except CameraError as exc:
            raise CameraError(f"{camera_parameter(name, 'mount_offset')}: {exc}") from None
        offset = (tuple(numbers[:3]), tuple(float(q) for q in rotation.orientation))
    if offset is not None and not mount:
        msg = (f"{camera_parameter(name, 'mount_offset')} needs "
               f"{camera_parameter(name, 'mount')} (the agent the camera rides on)")
        raise CameraError(msg)
    return CameraSettings(name, intrinsics, pose, rate, values["renderer"], mount, offset)


def split_camera_parameter(full: str) -> tuple[str, str] | None:
    """``cameras.<name>.<field>`` as (name, field); None for any other name."""
    parts = full.split(".")
    if len(parts) == 3 and parts[0] == "cameras" and parts[2] in CAMERA_FIELDS:
        return parts[1], parts[2]
    return None


def changed_settings(values: dict[str, dict], changes: dict[str, object]
                     ) -> dict[str, tuple[dict, CameraSettings]]:
    """The new (values, settings) of every camera that ``changes`` (full parameter name to
    value) touches; CameraError (nothing applied) if any would be invalid."""
    touched: dict[str, dict] = {}
    for full, value in changes.items():
        parsed = split_camera_parameter(full)
        if parsed is None or parsed[0] not in values:
            continue
        name, field = parsed
        touched.setdefault(name, dict(values[name]))[field] = value
    return {name: (new, settings_from_values(name, new)) for name, new in touched.items()}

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


def settings_from_values(name: str, values: dict) -> CameraSettings:
    """The settings of camera ``name`` from its field values; CameraError names the parameter
    that is wrong and what is allowed."""
    missing = sorted(set(CAMERA_FIELDS) - set(values))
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
    return CameraSettings(name, intrinsics, pose, rate, values["renderer"])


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

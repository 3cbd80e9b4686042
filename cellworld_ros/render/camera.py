"""A pinhole camera: intrinsics, pose and the ray of every pixel (numpy only).

Conventions (as image_geometry and REP-103/105):

- pixel centres sit at integer (u, v); the ray of pixel (u, v) passes through K^-1 [u, v, 1];
  fx = fy = (width / 2) / tan(fov / 2) with ``fov`` horizontal, cx = (width - 1) / 2,
  cy = (height - 1) / 2;
- the optical frame has z forward, x right, y down; a pose is the optical frame's position and
  orientation (quaternion x, y, z, w) in the world frame;
- a look-at pose uses world +z as up; looking straight along +-z (where +z gives no up), image
  up is world +y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


class CameraError(ValueError):
    """A camera setting that cannot be used (the message names it and what is allowed)."""


#: Below this |forward x up| a look-at direction counts as straight along +-z.
_PARALLEL = 1e-9


@dataclass(frozen=True)
class Intrinsics:
    width: int
    height: int
    fov_deg: float

    def __post_init__(self) -> None:
        if not (isinstance(self.width, int) and isinstance(self.height, int)
                and self.width >= 1 and self.height >= 1):
            msg = f"image size must be whole numbers >= 1, got {self.width} x {self.height}"
            raise CameraError(msg)
        if not (math.isfinite(self.fov_deg) and 0.0 < self.fov_deg < 180.0):
            msg = f"fov_deg must be between 0 and 180 (exclusive), got {self.fov_deg}"
            raise CameraError(msg)

    @property
    def f(self) -> float:
        return (self.width / 2.0) / math.tan(math.radians(self.fov_deg) / 2.0)

    @property
    def cx(self) -> float:
        return (self.width - 1) / 2.0

    @property
    def cy(self) -> float:
        return (self.height - 1) / 2.0

    def K(self) -> np.ndarray:
        return np.array([[self.f, 0.0, self.cx], [0.0, self.f, self.cy], [0.0, 0.0, 1.0]])

    def P(self) -> np.ndarray:
        return np.hstack([self.K(), np.zeros((3, 1))])


def _finite(values, count: int, what: str) -> np.ndarray:
    try:
        array = np.asarray(values, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        msg = f"{what} must be {count} numbers, got {values!r}"
        raise CameraError(msg) from None
    if array.size != count or not np.isfinite(array).all():
        msg = f"{what} must be {count} finite numbers, got {list(np.asarray(values).ravel())}"
        raise CameraError(msg)
    return array


def normalised_quaternion(q) -> np.ndarray:
    """``q`` (x, y, z, w) scaled to unit length; CameraError for NaN, inf or a zero quaternion."""
    q = _finite(q, 4, "orientation (x, y, z, w)")
    norm = float(np.linalg.norm(q))
    if norm < 1e-12:
        msg = "orientation (x, y, z, w) must not be the zero quaternion"
        raise CameraError(msg)
    return q / norm


def rotation_from_quaternion(q) -> np.ndarray:
    """The 3 x 3 rotation (columns: the optical x, y, z axes in the world) of unit ``q``."""
    x, y, z, w = normalised_quaternion(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def quaternion_from_rotation(r: np.ndarray) -> np.ndarray:
    """The unit quaternion (x, y, z, w, with w >= 0) of a rotation matrix."""
    m = np.asarray(r, dtype=np.float64)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
    elif m[0, 0] >= m[1, 1] and m[0, 0] >= m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] >= m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4, (m[1, 0] - m[0, 1]) / s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def look_at_rotation(position, target) -> np.ndarray:
    """The optical frame at ``position`` looking at ``target`` (+z up; along +-z, +y up)."""
    position = _finite(position, 3, "position")
    target = _finite(target, 3, "look_at")
    forward = target - position
    length = float(np.linalg.norm(forward))
    if length < 1e-12:
        msg = f"look_at {list(target)} is the camera's position: it gives no direction"
        raise CameraError(msg)
    z = forward / length
    right = np.cross(z, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < _PARALLEL:
        y = np.array([0.0, -1.0, 0.0])  # image up (-y optical) is world +y
        x = np.cross(y, z)
    else:
        x = right / np.linalg.norm(right)
        y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)


@dataclass(frozen=True)
class Pose:
    """The optical frame in the world: ``position`` (metres), ``orientation`` (unit x y z w)."""

    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]

    @classmethod
    def of(cls, position, orientation) -> Pose:
        p = _finite(position, 3, "position")
        return cls(tuple(float(v) for v in p),
                   tuple(float(v) for v in normalised_quaternion(orientation)))

    @classmethod
    def looking_at(cls, position, target) -> Pose:
        return cls.of(position, quaternion_from_rotation(look_at_rotation(position, target)))

    def rotation(self) -> np.ndarray:
        return rotation_from_quaternion(self.orientation)


@dataclass(frozen=True)
class Camera:
    """What a renderer needs: intrinsics and pose."""

    intrinsics: Intrinsics
    pose: Pose

    def ray_directions(self) -> np.ndarray:
        """H x W x 3 world directions of the pixels' rays, scaled so that the optical z
        component is 1: a hit at ray parameter t lies t metres along the optical axis."""
        k = self.intrinsics
        u = (np.arange(k.width) - k.cx) / k.f
        v = (np.arange(k.height) - k.cy) / k.f
        optical = np.stack(np.broadcast_arrays(u[None, :], v[:, None], 1.0), axis=-1)
        return optical @ self.pose.rotation().T

    def project(self, point) -> tuple[float, float, float]:
        """(u, v, depth) of a world point; depth along the optical axis (<= 0: behind)."""
        p = self.pose.rotation().T @ (_finite(point, 3, "point") - np.array(self.pose.position))
        k = self.intrinsics
        return (k.f * p[0] / p[2] + k.cx, k.f * p[1] / p[2] + k.cy, float(p[2]))


#: The default view of a world: from above its (+x, +y) corner, as the isometric picture.
FRAMING_DIRECTION = np.array([1.0, 1.0, 0.9])
FRAMING_TARGET_HEIGHT = 0.15  # of the box's height: where the view is aimed


def framing(low, high, intrinsics: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """(position, look_at) of a camera that frames the box from ``low`` to ``high``: it looks
    at a point above the floor's centre, from above the (+x, +y) corner, far enough that the
    box's floor fits the image width."""
    low, high = np.asarray(low, np.float64), np.asarray(high, np.float64)
    size = high - low
    target = np.array([*(low[:2] + size[:2] / 2), low[2] + FRAMING_TARGET_HEIGHT * size[2]])
    half_width = 0.5 * float(np.hypot(size[0], size[1]))
    distance = half_width / math.tan(math.radians(intrinsics.fov_deg) / 2) * 1.4
    direction = FRAMING_DIRECTION / np.linalg.norm(FRAMING_DIRECTION)
    return target + distance * direction, target

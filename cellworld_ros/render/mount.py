"""Cameras mounted on agents: a camera's pose from its agent's pose (numpy only).

By default the optical centre sits just outside the middle of the top cell's front face, so
the body never fills the view, and looks along the agent's yaw, level. An offset is a pose in
the body frame ``<agent>/base_link`` (origin at the centre of the body's bottom face, x along
yaw, y left, z up): its position places the optical centre, and its orientation turns the
level, forward-looking camera (for example a pitch down).
"""

from __future__ import annotations

import math

import numpy as np

from .camera import Pose, normalised_quaternion, quaternion_from_rotation, rotation_from_quaternion

#: How far in front of the face the default optical centre sits, in cells: outside the body,
#: well inside the next cell.
FACE_CLEARANCE = 0.01
#: The optical frame (x right, y down, z forward) of a level camera looking along body +x,
#: in the body frame (x forward, y left, z up).
_LEVEL_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def base_link(lo_cell, size, yaw: float, voxel_size: float, origin) -> tuple[np.ndarray, np.ndarray]:
    """The body frame: its origin (metres, the centre of the bottom face) and rotation."""
    lo = np.asarray(lo_cell, np.float64)
    size = np.asarray(size, np.float64)
    centre = np.asarray(origin, np.float64) + voxel_size * np.array(
        [lo[0] + size[0] / 2, lo[1] + size[1] / 2, lo[2]])
    c, s = math.cos(yaw), math.sin(yaw)
    return centre, np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def default_offset(size, front: tuple[int, int], yaw: float) -> np.ndarray:
    """The default optical centre in the body frame (metres per cell = 1): the middle of the
    top cell's front face (the face on the axis nearest yaw), just outside it."""
    half = np.array([size[0] / 2, size[1] / 2])
    out = np.array(front, np.float64) * (half + FACE_CLEARANCE)  # in world axes
    c, s = math.cos(yaw), math.sin(yaw)
    body_xy = np.array([c * out[0] + s * out[1], -s * out[0] + c * out[1]])  # into body axes
    return np.array([body_xy[0], body_xy[1], size[2] - 0.5])


def mounted_pose(state, voxel_size: float, origin, offset_position=None,
                 offset_orientation=None) -> Pose:
    """The optical frame of a camera on the agent ``state`` (an ``AgentState``):
    ``offset_position`` (metres, body frame) replaces the default mount point, and
    ``offset_orientation`` (x, y, z, w in the body frame) turns the level, forward camera."""
    centre, body = base_link(state.cells[0], state.size, state.yaw, voxel_size, origin)
    if offset_position is None:
        offset = default_offset(state.size, state.front, state.yaw) * voxel_size
    else:
        offset = np.asarray(offset_position, np.float64).reshape(3)
    turn = np.eye(3) if offset_orientation is None else rotation_from_quaternion(
        normalised_quaternion(offset_orientation))
    rotation = body @ turn @ _LEVEL_OPTICAL
    return Pose.of(centre + body @ offset, quaternion_from_rotation(rotation))

"""Cameras mounted on agents: a camera's pose from its agent's pose.

By default the optical centre sits just outside the middle of the top cell's front face, so
the body never fills the view, and looks along the agent's yaw, level. An offset is a pose in
the body frame ``<agent>/base_link`` (origin at the centre of the body's bottom face, x along
yaw, y left, z up): its position places the optical centre, and its orientation turns the
level, forward-looking camera (for example a pitch down).

What a pose takes from the heading (the body frame's turn of the offset, the orientation) is
kept per heading, size and offset: a body's heading takes few values (an environment turns it
by quarters), and the cached values are the very numbers the full computation gives, so a
cached pose is bit for bit the computed one. :func:`mounted_poses` gives the poses of many
agents straight from their integer rows (``core.kernels.agents`` columns).
"""

from __future__ import annotations

import math

import numpy as np

from ..core.agents import yaw_from_fixed
from ..core.kernels import agents as kernel
from .camera import (Pose, _finite, normalised_quaternion, quaternion_from_rotation,
                     rotation_from_quaternion)

#: How far in front of the face the default optical centre sits, in cells: outside the body,
#: well inside the next cell.
FACE_CLEARANCE = 0.01
#: The optical frame (x right, y down, z forward) of a level camera looking along body +x,
#: in the body frame (x forward, y left, z up).
_LEVEL_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
#: The face a body looks out of, per ``front_quadrant`` (as ``AgentState.front``).
_FRONTS = ((1, 0), (0, 1), (-1, 0), (0, -1))


def default_offset(size, front: tuple[int, int], yaw: float) -> np.ndarray:
    """The default optical centre in the body frame (metres per cell = 1): the middle of the
    top cell's front face (the face on the axis nearest yaw), just outside it."""
    half = np.array([size[0] / 2, size[1] / 2])
    out = np.array(front, np.float64) * (half + FACE_CLEARANCE)  # in world axes
    c, s = math.cos(yaw), math.sin(yaw)
    body_xy = np.array([c * out[0] + s * out[1], -s * out[0] + c * out[1]])  # into body axes
    return np.array([body_xy[0], body_xy[1], size[2] - 0.5])


def _centre(lo_cell, size, voxel_size: float, origin) -> np.ndarray:
    """The centre of the body's bottom face, metres (rows of cells: any leading shape)."""
    lo = np.asarray(lo_cell, np.float64)
    size = np.asarray(size, np.float64)
    return np.asarray(origin, np.float64) + voxel_size * np.stack(
        [lo[..., 0] + size[..., 0] / 2, lo[..., 1] + size[..., 1] / 2, lo[..., 2]], axis=-1)


def base_link(lo_cell, size, yaw: float, voxel_size: float, origin) -> tuple[np.ndarray, np.ndarray]:
    """The body frame: its origin (metres, the centre of the bottom face) and rotation."""
    c, s = math.cos(yaw), math.sin(yaw)
    return (_centre(lo_cell, size, voxel_size, origin),
            np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]))


#: (yaw, size, front, voxel size, offsets) -> (the offset turned into the world, the pose's
#: orientation, its rotation matrix); see the module's doc.
_MOUNTS: dict = {}
_MOUNTS_KEPT = 4096
#: (fixed-point yaw, w, d, h, voxel size) of an agent's row -> (the turned offset as floats,
#: the rotation matrix, and it in cells) of _mount: :func:`mounted_poses`' lookup, one per row
_ROW_MOUNTS: dict = {}


def _mount(yaw: float, size, front, voxel_size: float, offset_position, offset_orientation
           ) -> tuple[np.ndarray, tuple[float, float, float, float], np.ndarray]:
    key = (yaw, tuple(size), tuple(front), voxel_size,
           None if offset_position is None else tuple(np.ravel(offset_position)),
           None if offset_orientation is None else tuple(np.ravel(offset_orientation)))
    made = _MOUNTS.get(key)
    if made is None:
        c, s = math.cos(yaw), math.sin(yaw)
        body = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        if offset_position is None:
            offset = default_offset(size, front, yaw) * voxel_size
        else:
            offset = np.asarray(offset_position, np.float64).reshape(3)
        turn = np.eye(3) if offset_orientation is None else rotation_from_quaternion(
            normalised_quaternion(offset_orientation))
        rotation = body @ turn @ _LEVEL_OPTICAL
        pose = Pose.of(np.zeros(3), quaternion_from_rotation(rotation))
        if len(_MOUNTS) >= _MOUNTS_KEPT:
            _MOUNTS.clear()
        made = _MOUNTS[key] = (body @ offset, pose.orientation, pose.rotation())
    return made


def mounted_pose(state, voxel_size: float, origin, offset_position=None,
                 offset_orientation=None) -> Pose:
    """The optical frame of a camera on the agent ``state`` (an ``AgentState``):
    ``offset_position`` (metres, body frame) replaces the default mount point, and
    ``offset_orientation`` (x, y, z, w in the body frame) turns the level, forward camera."""
    turned, orientation, _ = _mount(state.yaw, state.size, state.front, float(voxel_size),
                                    offset_position, offset_orientation)
    # _centre's arithmetic on Python floats (the same IEEE operations, without numpy's
    # per-call cost): origin + voxel * (lo + size / 2), then the turned offset
    (x, y, z), (w, d, _) = state.cells[0], state.size
    ox, oy, oz = (float(v) for v in origin)
    position = (ox + voxel_size * (x + w / 2) + float(turned[0]),
                oy + voxel_size * (y + d / 2) + float(turned[1]),
                oz + voxel_size * z + float(turned[2]))
    if not all(math.isfinite(v) for v in position):
        _finite(position, 3, "position")  # raises, naming the values
    return Pose(tuple(float(v) for v in position), orientation)


def mounted_poses(rows: np.ndarray, voxel_size: float, origin, in_cells: bool = False
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The default-mount cameras of many agents from their rows (B x ``COLUMNS`` int64, as
    ``core.kernels.agents`` lays them out): positions (B x 3, metres) and rotations (B x 3 x 3,
    the optical axes' world directions as columns), bit for bit those of
    :func:`mounted_pose` of each agent's state and its ``Pose.rotation()``. With
    ``in_cells``: the same cameras in the grid's cells, bit for bit what
    :func:`~.traversal.cameras_in_cells` makes of them (what the renderer's ``render_cells``
    takes)."""
    rows = np.asarray(rows)
    if rows.ndim != 2 or rows.shape[1] != kernel.COLUMNS:
        msg = f"rows must be B x {kernel.COLUMNS} agent rows, got shape {rows.shape}"
        raise ValueError(msg)
    voxel = float(voxel_size)
    ox, oy, oz = (float(v) for v in origin)
    positions, rotations = [], []
    # plain Python over the rows as lists (a NumPy index per value costs more than the
    # arithmetic), the mount looked up by the row's own integers: a camera env computes this
    # every step its agent moves, the vector for every world
    for x, y, z, w, d, h, fixed in rows[:, kernel.X:kernel.YAW + 1].tolist():
        key = (fixed, w, d, h, voxel)
        mount = _ROW_MOUNTS.get(key)
        if mount is None:
            front = _FRONTS[kernel.front_quadrant(fixed)]
            turned, _, rotation = _mount(yaw_from_fixed(fixed), (w, d, h), front, voxel, None,
                                         None)
            if len(_ROW_MOUNTS) >= _MOUNTS_KEPT:
                _ROW_MOUNTS.clear()
            mount = _ROW_MOUNTS[key] = (tuple(turned.tolist()), rotation, rotation / voxel)
        (tx, ty, tz), rotation, rotation_in_cells = mount
        # _centre's arithmetic on Python floats, as mounted_pose does (the same IEEE
        # operations without numpy's cost per call), then the turned offset
        px, py, pz = (ox + voxel * (x + w / 2) + tx, oy + voxel * (y + d / 2) + ty,
                      oz + voxel * z + tz)
        if in_cells:  # cameras_in_cells' arithmetic, on the same floats
            positions.append(((px - ox) / voxel, (py - oy) / voxel, (pz - oz) / voxel))
            rotations.append(rotation_in_cells)
        else:
            positions.append((px, py, pz))
            rotations.append(rotation)
    return (np.array(positions, np.float64).reshape(-1, 3),
            np.array(rotations, np.float64).reshape(-1, 3, 3))

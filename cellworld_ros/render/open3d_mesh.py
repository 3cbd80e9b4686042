"""The reference renderer: Open3D's RaycastingScene cast on a mesh of the exposed voxel faces.

A face is exposed where a non-vacuum cell borders vacuum or the world's boundary. The mesh is
built in numpy (two triangles a face, each knowing its element and normal) and rebuilt, with
Open3D's acceleration structure, whenever the world's version changes: that rebuild is this
renderer's cost. A face's shadow is one Open3D occlusion test from the face's centre toward
the light (as the traversal does it).
"""

from __future__ import annotations

import numpy as np
import open3d as o3d

from .camera import Camera
from .scene import Frame, VoxelScene, camera_cell
from .shading import LIGHT, SHADOW_OFFSET, shade

# Corners (in cell units, relative to the cell's low corner) of the face on each side, wound
# so that the quad is (c0, c1, c2, c3); one row per (axis, side).
_CORNERS = {
    (0, 1): [(1, 0, 0), (1, 1, 0), (1, 1, 1), (1, 0, 1)],
    (0, -1): [(0, 0, 0), (0, 0, 1), (0, 1, 1), (0, 1, 0)],
    (1, 1): [(0, 1, 0), (0, 1, 1), (1, 1, 1), (1, 1, 0)],
    (1, -1): [(0, 0, 0), (1, 0, 0), (1, 0, 1), (0, 0, 1)],
    (2, 1): [(0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)],
    (2, -1): [(0, 0, 0), (0, 1, 0), (1, 1, 0), (1, 0, 0)],
}


def exposed_faces(grid: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every exposed face: low corners of their cells (N x 3 int), element ids (N), normal
    codes (N, +-1..3 for +-x, +-y, +-z), grouped by side."""
    padded = np.pad(grid != 0, 1)
    inner = padded[1:-1, 1:-1, 1:-1]
    cells, ids, normals = [], [], []
    for (axis, side) in _CORNERS:
        index = [slice(1, -1)] * 3
        index[axis] = slice(2, None) if side > 0 else slice(0, -2)
        shifted = padded[tuple(index)]  # the neighbour on that side
        where = np.nonzero(inner & ~shifted)
        cells.append(np.stack(where, axis=1))
        ids.append(grid[where])
        normals.append(np.full(len(where[0]), side * (axis + 1), np.int8))
    return np.concatenate(cells), np.concatenate(ids), np.concatenate(normals)


def face_mesh(scene: VoxelScene):
    """Vertices (float32, metres), triangles (uint32; triangles 2f and 2f + 1 make face f), and
    per face its cell, element and normal code."""
    cells, ids, normals = exposed_faces(scene.grid)
    corners = np.zeros((len(cells), 4, 3), np.float64)
    start = 0
    for (axis, side), quad in _CORNERS.items():
        count = int((normals == side * (axis + 1)).sum())
        corners[start:start + count] = cells[start:start + count, None, :] + np.array(quad)
        start += count
    vertices = (np.asarray(scene.origin) + corners.reshape(-1, 3) * scene.voxel_size)
    base = 4 * np.arange(len(cells), dtype=np.uint32)[:, None]
    triangles = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]], axis=1).reshape(-1, 3)
    return vertices.astype(np.float32), triangles.astype(np.uint32), cells, ids, normals


class Open3DRenderer:
    """Open3D RaycastingScene on the face mesh of the last world version seen."""

    name = "open3d"

    def __init__(self) -> None:
        self._version: object = None
        self._scene = None
        self._cells = self._ids = self._normals = None

    def _prepare(self, scene: VoxelScene) -> None:
        key = (scene.version, scene.grid.shape)
        if self._scene is not None and scene.version is not None and key == self._version:
            return
        vertices, triangles, self._cells, self._ids, self._normals = face_mesh(scene)
        self._scene = o3d.t.geometry.RaycastingScene()
        if len(triangles):
            self._scene.add_triangles(o3d.core.Tensor(vertices), o3d.core.Tensor(triangles))
        self._version = key

    def render(self, scene: VoxelScene, camera: Camera) -> Frame:
        self._prepare(scene)
        k = camera.intrinsics
        shape = (k.height, k.width)
        inside = camera_cell(scene, camera)
        if inside is not None and scene.grid[inside] != 0:  # buried: the matter fills the view
            labels = np.full(shape, scene.grid[inside], np.uint8)
            zeros = np.zeros(shape, np.int8)
            return Frame(shade(labels, zeros, zeros, scene.colors),
                         np.zeros(shape, np.float32), labels)
        labels = np.zeros(shape, np.uint8)
        depth = np.full(shape, np.inf, np.float32)
        normals = np.zeros(shape, np.int8)
        lit = np.zeros(shape, bool)
        if len(self._ids):
            directions = camera.ray_directions()
            origin = np.broadcast_to(np.asarray(camera.pose.position), directions.shape)
            rays = np.concatenate([origin, directions], axis=-1).astype(np.float32)
            hit = self._scene.cast_rays(o3d.core.Tensor(rays))
            t = hit["t_hit"].numpy()
            found = np.isfinite(t)
            face = hit["primitive_ids"].numpy()[found] // 2
            labels[found] = self._ids[face]
            depth[found] = t[found]
            normals[found] = self._normals[face]
            lit[found] = self._lit_faces(scene, face)
        return Frame(shade(labels, normals, lit, scene.colors), depth, labels)

    def _lit_faces(self, scene: VoxelScene, faces: np.ndarray) -> np.ndarray:
        """Whether each face sees the light: one occlusion test per distinct face, from just
        off its centre."""
        unique, back = np.unique(faces, return_inverse=True)
        codes = self._normals[unique].astype(np.int64)
        out = np.zeros((len(unique), 3))
        out[np.arange(len(unique)), np.abs(codes) - 1] = np.sign(codes) * (0.5 + SHADOW_OFFSET)
        centres = (np.asarray(scene.origin)
                   + (self._cells[unique] + 0.5 + out) * scene.voxel_size)
        rays = np.concatenate([centres, np.broadcast_to(LIGHT, centres.shape)], axis=1)
        blocked = self._scene.test_occlusions(o3d.core.Tensor(rays.astype(np.float32))).numpy()
        return ~blocked[back]

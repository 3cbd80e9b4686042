"""The renderers behind one interface: a voxel scene and a camera in, a frame out.

``make_renderer(name)`` gives one of ``RENDERERS``. A renderer object keeps what it derived from
the last world version it saw (a coarse grid, a mesh), so rendering the same version again is
cheaper; it is not thread-safe: use one per thread.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .camera import Camera

#: The default renderer first.
RENDERERS = ("traversal", "open3d")


@dataclass(frozen=True)
class VoxelScene:
    """The world as a renderer sees it. ``version`` names the grid's content: the same
    version must mean the same grid (None: never reuse what was derived from it)."""

    grid: np.ndarray
    origin: tuple[float, float, float]
    voxel_size: float
    colors: np.ndarray
    version: object = None


@dataclass(frozen=True)
class Frame:
    """rgb (H x W x 3 uint8), depth (H x W float32, metres along the optical axis, +inf: no
    hit, 0: the camera is inside matter) and labels (H x W uint8 element ids, 0: nothing)."""

    rgb: np.ndarray
    depth: np.ndarray
    labels: np.ndarray


class Renderer(Protocol):
    name: str

    def render(self, scene: VoxelScene, camera: Camera) -> Frame: ...


def make_renderer(name: str) -> Renderer:
    if name == "traversal":
        from .traversal import TraversalRenderer
        return TraversalRenderer()
    if name == "open3d":
        from .open3d_mesh import Open3DRenderer
        return Open3DRenderer()
    msg = f"unknown renderer {name!r}; allowed: {', '.join(RENDERERS)}"
    raise ValueError(msg)


def camera_cell(scene: VoxelScene, camera: Camera) -> tuple[int, int, int] | None:
    """The cell holding the camera (a point on a face belongs to the cell on its upper
    side), or None outside the box."""
    cell = np.floor((np.asarray(camera.pose.position) - np.asarray(scene.origin))
                    / scene.voxel_size).astype(np.int64)
    if (cell < 0).any() or (cell >= np.array(scene.grid.shape)).any():
        return None
    return tuple(int(c) for c in cell)


class RendererPool:
    """One renderer of each kind, made on first use (so Open3D is imported only when a camera
    asks for it). Like the renderers, for one thread."""

    def __init__(self) -> None:
        self._made: dict[str, Renderer] = {}

    def get(self, name: str) -> Renderer:
        if name not in self._made:
            self._made[name] = make_renderer(name)
        return self._made[name]

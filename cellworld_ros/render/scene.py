"""What every renderer takes and gives: a voxel scene in, a frame out.

These types live apart from the factory (``renderers.make_renderer``), which imports the
renderers: a renderer imports this module, never the factory, so no render module imports
another that imports it back. (A voxel scene here is the world as a renderer sees it, not one
of the scene files of ``config/scenes/``.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import Camera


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


def camera_cell(scene: VoxelScene, camera: Camera) -> tuple[int, int, int] | None:
    """The cell holding the camera (a point on a face belongs to the cell on its upper
    side), or None outside the box."""
    cell = np.floor((np.asarray(camera.pose.position) - np.asarray(scene.origin))
                    / scene.voxel_size).astype(np.int64)
    if (cell < 0).any() or (cell >= np.array(scene.grid.shape)).any():
        return None
    return tuple(int(c) for c in cell)

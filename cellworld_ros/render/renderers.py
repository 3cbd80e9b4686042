"""The renderers behind one interface: a voxel scene and a camera in, a frame out.

``make_renderer(name)`` gives one of ``RENDERERS``. A renderer object keeps what it derived from
the last world version it saw (a coarse grid, a mesh), so rendering the same version again is
cheaper; it is not thread-safe: use one per thread. What a renderer takes and gives
(``VoxelScene``, ``Frame``) is in :mod:`.scene`, which the renderers import instead of this
module.
"""

from __future__ import annotations

from typing import Protocol

from .camera import Camera
from .scene import Frame, VoxelScene

#: The default renderer first.
RENDERERS = ("traversal", "open3d")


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


class RendererPool:
    """One renderer of each kind, made on first use (so Open3D is imported only when a camera
    asks for it). Like the renderers, for one thread."""

    def __init__(self) -> None:
        self._made: dict[str, Renderer] = {}

    def get(self, name: str) -> Renderer:
        if name not in self._made:
            self._made[name] = make_renderer(name)
        return self._made[name]

"""When a camera renders: someone watches one of its images, and what it would show changed
(the world, its pose or its intrinsics) since its last frame; at most at its rate (the node
ticks each camera at ``rate_hz``), one frame at a time.

A camera nobody watches never renders; its last frame stays latched for a late joiner, and
because a tick checks for watchers every period, a joiner of a changed world gets a new frame
within one period.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ...render.camera import Pose
from .poses import OneWarning
from .settings import CameraSettings


@dataclass
class CameraState:
    settings: CameraSettings
    values: dict  # the parameter values the settings came from
    pose: Pose  # where it is now: its parameters' pose, or the last set_pose
    revision: int = 0  # bumped by every change of pose or settings
    shown: tuple | None = field(default=None)  # (world version, revision) of the last frame
    frames: int = 0
    bad_poses: OneWarning = field(default_factory=OneWarning)

    def move(self, pose: Pose) -> None:
        self.pose = pose
        self.revision += 1

    def reconfigure(self, values: dict, settings: CameraSettings) -> None:
        """New parameters: the camera is placed as they say (a set_pose is forgotten)."""
        self.values, self.settings, self.pose = values, settings, settings.pose
        self.revision += 1

    def due(self, world_version: int, watched: bool) -> bool:
        return watched and self.shown != (world_version, self.revision)

    def rendering(self, world_version: int) -> None:
        """A frame of this world version and revision is on its way."""
        self.shown = (world_version, self.revision)
        self.frames += 1

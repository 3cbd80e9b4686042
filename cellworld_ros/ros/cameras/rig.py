"""The node's cameras as one object: their states, run-time changes of their parameters,
``set_pose``, and the view thread's job that renders and publishes their frames. The node wires
topics, timers and the view thread to it.

Frames are asked for one by one (each camera's tick, at its rate) and rendered in batches: one
job renders every frame asked for by then from ONE copy of the world, so that the copy and what
the renderer derives from a world version (its skip field over the whole grid, the shadows) are
paid once per version rather than once per camera. Frames asked for while a batch renders go
into the next batch of the same job.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np
from geometry_msgs.msg import PoseStamped

from ...core import World
from ...render.camera import CameraError, Intrinsics, framing
from ...render.renderers import RendererPool
from ...render.scene import VoxelScene
from .. import parameters
from ..parameters import ConfigError
from . import messages
from .poses import pose_from_message
from .schedule import CameraState
from .settings import changed_settings, settings_from_values, split_camera_parameter

#: ``publish(output key, message)``
Publish = Callable[[str, object], None]
#: ``failed(camera, exception)``: a frame of that camera could not be rendered or published
Failed = Callable[[str, Exception], None]


def output_key(name: str, key: str) -> str:
    """The node's output key of a camera's stream (``key``: see messages.IMAGES, INFOS)."""
    return f"camera.{name}.{key}"


def _changes(params) -> dict[str, object]:
    """The ``cameras.<name>.<field>`` parameters among ``params``, by name."""
    return {p.name: p.value for p in params if split_camera_parameter(p.name)}


class CameraRig:
    def __init__(self, states: dict[str, CameraState]) -> None:
        self.states = states
        self._renderers = RendererPool()  # used on the view thread only
        # frames asked for and not yet rendered: (camera, settings, pose, frame id) as they
        # were when asked; and whether a job is queued or running to render them
        self._asked: list[tuple[str, object, object, str]] = []
        self._busy = False
        self._lock = threading.Lock()  # asked on the executor, rendered on the view thread

    @classmethod
    def declare(cls, node, world: World) -> CameraRig:
        """Declare the cameras' parameters on ``node`` (each by default framing ``world``);
        ConfigError names a camera that cannot be used."""
        low = np.asarray(world.origin, np.float64)
        position, target = framing(low, low + np.array(world.shape) * world.voxel_size,
                                   Intrinsics(640, 480, 60.0))
        values = parameters.declare_cameras(node, {"position": position.tolist(),
                                                   "look_at": target.tolist()})
        states = {}
        for name, v in values.items():
            try:
                settings = settings_from_values(name, v)
            except CameraError as exc:
                raise ConfigError(str(exc)) from None
            states[name] = CameraState(settings, v, settings.pose)
        return cls(states)

    @property
    def names(self) -> list[str]:
        return list(self.states)

    def _values(self) -> dict[str, dict]:
        return {name: state.values for name, state in self.states.items()}

    # -- parameters ----------------------------------------------------------------------
    def refusal(self, params) -> str | None:
        """Why the parameter change ``params`` must be refused (None: it may go ahead)."""
        try:
            changed_settings(self._values(), _changes(params))
        except CameraError as exc:
            return str(exc)
        return None

    def apply(self, params) -> list[tuple[str, bool]]:
        """Apply an accepted change: (camera, whether its rate changed) for each one touched."""
        out = []
        for name, (values, settings) in changed_settings(self._values(),
                                                         _changes(params)).items():
            rate = self.states[name].settings.rate_hz
            self.states[name].reconfigure(values, settings)
            out.append((name, settings.rate_hz != rate))
        return out

    # -- poses ---------------------------------------------------------------------------
    def set_pose(self, name: str, msg: PoseStamped, frame_id: str) -> tuple[bool, str | None]:
        """Move camera ``name`` to the pose of ``msg``: (moved, a warning to log or None)."""
        state = self.states[name]
        if state.settings.mount:
            warn = state.bad_poses.should_warn()  # one warning: a mount stays mounted
            return False, (f"camera {name!r} is mounted on agent {state.settings.mount!r}: "
                           f"set_pose ignored (further ones silently)") if warn else None
        try:
            pose = pose_from_message(msg, frame_id)
        except CameraError as exc:
            warn = state.bad_poses.should_warn()
            return False, (f"camera {name!r}: {exc} (further bad poses are ignored silently "
                           f"until a good one)") if warn else None
        state.bad_poses.good()
        state.move(pose)
        return True, None

    def follow(self, agent: str, state, voxel_size: float, origin) -> list[str]:
        """Move the cameras mounted on ``agent`` (an AgentState) to its eyes: the names of
        those whose pose changed."""
        from ...render.mount import mounted_pose
        moved = []
        for name, camera in self.states.items():
            if camera.settings.mount != agent:
                continue
            pose = mounted_pose(state, voxel_size, origin, camera.settings.mount_offset)
            if pose != camera.pose:
                camera.move(pose)
                moved.append(name)
        return moved

    def pose_message(self, name: str, frame_id: str, stamp) -> PoseStamped:
        return messages.pose_stamped(self.states[name].pose, frame_id, stamp)

    # -- frames --------------------------------------------------------------------------
    def due(self, name: str, world_version: int, watched: bool) -> bool:
        return self.states[name].due(world_version, watched)

    def forget_frames(self) -> None:
        """Every camera renders again when next due (after its faults were cleared)."""
        for state in self.states.values():
            state.shown = None

    def waiting(self, name: str) -> bool:
        """Whether a frame of camera ``name`` is asked for and not rendered yet."""
        with self._lock:
            return any(asked[0] == name for asked in self._asked)

    def ask(self, name: str, version: int, frame_id: str) -> bool:
        """Ask for a frame of camera ``name`` as it is now (its pose and settings), to show the
        world of ``version`` or later; from now on ``version`` counts as shown (a later world
        is shown again: a frame too many, never one too few). True: no job is queued or running
        to render it, the caller must start :meth:`frames_job` on the view thread."""
        state = self.states[name]
        state.rendering(version)
        with self._lock:
            self._asked.append((name, state.settings, state.pose, frame_id))
            start, self._busy = not self._busy, True
        return start

    def frames_job(self, scene: Callable[[], tuple[VoxelScene, object]], publish: Publish,
                   failed: Failed) -> Callable[[], None]:
        """The view thread's job: render and publish every frame asked for, a batch at a time,
        until none is left. ``scene()`` gives the world to show (a copy taken then) and its
        stamp: one call per batch, whose frames all carry that stamp. A frame that fails is
        ``failed`` and the others go on."""
        def job() -> None:
            try:
                while True:
                    with self._lock:
                        batch, self._asked = self._asked, []
                        if not batch:
                            self._busy = False
                            return
                    self._render_batch(batch, scene, publish, failed)
            except BaseException:
                with self._lock:  # never stuck busy: the next ask starts a job again
                    self._busy = False
                raise
        return job

    def _render_batch(self, batch, scene, publish: Publish, failed: Failed) -> None:
        try:
            world, stamp = scene()
        except Exception as exc:  # noqa: BLE001 - each camera's fault is its own
            for name, *_ in batch:
                failed(name, exc)
            return
        for name, settings, pose, frame_id in batch:
            try:
                frame = self._renderers.get(settings.renderer).render(world,
                                                                      settings.camera(pose))
                for key, msg in messages.frame_messages(name, frame, settings.intrinsics, pose,
                                                        frame_id, stamp).items():
                    publish(output_key(name, key), msg)
            except Exception as exc:  # noqa: BLE001 - a camera's fault stops that camera
                failed(name, exc)

"""``~/camera/<name>/set_pose``: a PoseStamped in, a pose or the reason it is ignored out.

A topic has no reply, so a bad pose is ignored with a warning in the log: one warning for a
run of bad poses (an agent publishing a bad pose at 100 Hz would flood the log otherwise); the
next warning comes after a good pose.
"""

from __future__ import annotations

from ...render.camera import CameraError, Pose


def pose_from_message(msg, frame_id: str) -> Pose:
    """The pose of a geometry_msgs/PoseStamped in the world frame ``frame_id``; CameraError for
    another frame, a non-finite number or a zero quaternion. A non-unit quaternion is
    normalised."""
    if msg.header.frame_id != frame_id:
        msg_text = (f"set_pose in frame {msg.header.frame_id!r} ignored: poses are in the "
                    f"world frame {frame_id!r} (header.frame_id)")
        raise CameraError(msg_text)
    p, q = msg.pose.position, msg.pose.orientation
    try:
        return Pose.of([p.x, p.y, p.z], [q.x, q.y, q.z, q.w])
    except CameraError as exc:
        raise CameraError(f"set_pose ignored: {exc}") from None


class OneWarning:
    """Says whether a bad pose should be logged: only the first of a run of bad ones."""

    def __init__(self) -> None:
        self._warned = False

    def should_warn(self) -> bool:
        first = not self._warned
        self._warned = True
        return first

    def good(self) -> None:
        self._warned = False

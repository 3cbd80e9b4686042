"""The messages of one camera frame: three images, their CameraInfo, the camera's pose.

Image data is assigned as ``bytes`` (``ndarray.tobytes()``): rclpy converts an ndarray or a
memoryview element by element, which takes about a second for a 640 x 480 image.
"""

from __future__ import annotations

import sys

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose as PoseMsg, PoseStamped, Quaternion
from sensor_msgs.msg import CameraInfo, Image, RegionOfInterest
from std_msgs.msg import Header

from ...render.camera import Intrinsics, Pose
from ...render.scene import Frame

#: (key, topic suffix) of each image stream, with its encoding and bytes per pixel.
IMAGES = (("image", "image_raw", "rgb8", 3), ("depth", "depth/image_raw", "32FC1", 4),
          ("labels", "labels/image_raw", "mono8", 1))
#: (key, topic suffix) of each CameraInfo.
INFOS = (("info", "camera_info"), ("depth_info", "depth/camera_info"),
         ("labels_info", "labels/camera_info"))


def optical_frame(name: str) -> str:
    return f"{name}_optical_frame"


def image(array: np.ndarray, encoding: str, header: Header) -> Image:
    height, width = array.shape[:2]
    data = np.ascontiguousarray(array)
    return Image(header=header, height=height, width=width, encoding=encoding,
                 is_bigendian=int(sys.byteorder == "big"),
                 step=width * (data.itemsize * (data.shape[2] if data.ndim == 3 else 1)),
                 data=data.tobytes())


def camera_info(k: Intrinsics, header: Header) -> CameraInfo:
    """plumb_bob with zero distortion, R = I, P = [K | 0]: exactly what the renderer did."""
    return CameraInfo(header=header, height=k.height, width=k.width,
                      distortion_model="plumb_bob", d=[0.0] * 5,
                      k=k.K().ravel().tolist(), r=np.eye(3).ravel().tolist(),
                      p=k.P().ravel().tolist(), binning_x=0, binning_y=0,
                      roi=RegionOfInterest())


def pose_stamped(pose: Pose, frame_id: str, stamp: Time) -> PoseStamped:
    (x, y, z), (qx, qy, qz, qw) = pose.position, pose.orientation
    return PoseStamped(header=Header(stamp=stamp, frame_id=frame_id),
                       pose=PoseMsg(position=Point(x=x, y=y, z=z),
                                    orientation=Quaternion(x=qx, y=qy, z=qz, w=qw)))


def frame_messages(name: str, frame: Frame, k: Intrinsics, pose: Pose, world_frame: str,
                   stamp: Time) -> dict[str, object]:
    """Every message of one frame, by key (see IMAGES, INFOS, and ``pose``)."""
    header = Header(stamp=stamp, frame_id=optical_frame(name))
    arrays = {"image": frame.rgb, "depth": frame.depth, "labels": frame.labels}
    out: dict[str, object] = {key: image(arrays[key], encoding, header)
                              for key, _, encoding, _ in IMAGES}
    info = camera_info(k, header)
    out.update({key: info for key, _ in INFOS})
    out["pose"] = pose_stamped(pose, world_frame, stamp)
    return out

"""Take a picture of the running node's world: ``cellworld_picture out.png``.

Without ``--camera``: subscribes to ``/cellworld/world_info`` and ``/cellworld/points``
(latched; ``--node`` names another node), draws the cloud as isometric voxels and writes a PNG. With ``--camera NAME``: saves
what that camera of the node sees (``~/camera/NAME/image_raw``; ``--depth``: its depth image,
colour-mapped, near bright, far dark, nothing black).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import yaml
from rclpy.utilities import remove_ros_args
from sensor_msgs.msg import Image, PointCloud2
from std_msgs.msg import String

from ..client import Client
from ..render.cloud import decode_points
from ..render.colormap import colour_depth
from ..render.isometric import isometric, write_png


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="cellworld_picture", description=__doc__.splitlines()[0])
    parser.add_argument("output", type=Path)
    parser.add_argument("--after-steps", type=int, default=0,
                        help="wait for a cloud of at least this step")
    parser.add_argument("--timeout", type=float, default=60.0)
    parser.add_argument("--camera", metavar="NAME", help="save what this camera of the node sees")
    parser.add_argument("--depth", action="store_true",
                        help="with --camera: its depth image, colour-mapped")
    parser.add_argument("--node", default="/cellworld", metavar="NAME",
                        help="the node's full name, for a renamed or namespaced node "
                             "(default /cellworld)")
    args = parser.parse_args(remove_ros_args(argv if argv is not None else sys.argv)[1:])
    args.node = "/" + args.node.strip().strip("/")
    if args.node == "/":
        parser.error("--node needs a node name, such as /cellworld")
    if args.depth and not args.camera:
        parser.error("--depth needs --camera NAME")
    if args.camera:
        return camera_picture(args)
    with Client("cellworld_picture") as client:
        infos = client.collect(f"{args.node}/world_info", String)
        clouds = client.collect(f"{args.node}/points", PointCloud2)
        info = yaml.safe_load(client.wait_for(infos, timeout=args.timeout).data)
        period = info["step_period_s"]
        cloud = client.wait_for(clouds, timeout=args.timeout, where=lambda c: (
            c.header.stamp.sec + c.header.stamp.nanosec * 1e-9) >= args.after_steps * period - 1e-6)
        time.sleep(0.1)
    points = decode_points(np.frombuffer(bytes(cloud.data), np.uint8))
    size, origin = info["voxel_size"], np.array(info["origin"])
    xyz = np.stack([points["x"], points["y"], points["z"]], axis=1)
    cells = np.floor((xyz - origin) / size).astype(np.int64)
    rgb = np.stack([(points["rgb"] >> 16) & 255, (points["rgb"] >> 8) & 255, points["rgb"] & 255],
                   axis=1).astype(np.uint8)
    write_png(args.output, isometric(cells, rgb, tuple(info["world_size"])))
    print(f"wrote {args.output}: {len(points)} voxels at step "
          f"{round((cloud.header.stamp.sec + cloud.header.stamp.nanosec * 1e-9) / period)}")
    return 0


def _seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def camera_picture(args) -> int:
    """Save a camera's latest colour (or depth) image; waiting for ``--after-steps``."""
    topic = f"{args.node}/camera/{args.camera}/{'depth/' if args.depth else ''}image_raw"
    with Client("cellworld_picture") as client:
        infos = client.collect(f"{args.node}/world_info", String)
        images = client.collect(topic, Image)  # subscribing is what makes the camera render
        try:
            period = yaml.safe_load(client.wait_for(infos, timeout=args.timeout).data)[
                "step_period_s"]
            msg = client.wait_for(images, timeout=args.timeout, where=lambda m: _seconds(
                m.header.stamp) >= args.after_steps * period - 1e-6)
        except TimeoutError:
            print(f"cellworld_picture: no image on {topic} in {args.timeout} s (is the node "
                  f"running, with a camera {args.camera!r}?)", file=sys.stderr)
            return 1
        time.sleep(0.1)
    if args.depth:
        depth = np.frombuffer(bytes(msg.data), "<f4").reshape(msg.height, msg.width)
        image = colour_depth(depth)
    else:
        image = np.frombuffer(bytes(msg.data), np.uint8).reshape(msg.height, msg.width, 3)
    write_png(args.output, image)
    print(f"wrote {args.output}: camera {args.camera!r}, {msg.width} x {msg.height}, step "
          f"{round(_seconds(msg.header.stamp) / period)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

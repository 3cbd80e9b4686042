"""Take a picture of the running node's world: ``cellworld_picture out.png``.

Subscribes to ``/cellworld/world_info`` and ``/cellworld/points`` (latched), draws the cloud as
isometric voxels and writes a PNG. Cameras are a later issue; this shows what ``~/points``
carries.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import yaml
from rclpy.utilities import remove_ros_args
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String

from ..render.cloud import decode_points
from ..render.isometric import isometric, write_png
from .harness import Client


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="cellworld_picture", description=__doc__.splitlines()[0])
    parser.add_argument("output", type=Path)
    parser.add_argument("--after-steps", type=int, default=0,
                        help="wait for a cloud of at least this step")
    parser.add_argument("--timeout", type=float, default=60.0)
    args = parser.parse_args(remove_ros_args(argv if argv is not None else sys.argv)[1:])
    with Client("cellworld_picture") as client:
        infos = client.collect("/cellworld/world_info", String)
        clouds = client.collect("/cellworld/points", PointCloud2)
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


if __name__ == "__main__":
    sys.exit(main())

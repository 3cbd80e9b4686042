#!/usr/bin/env python3
"""A small agent: digs a pit in the sandbox and pours water into it, watching the cloud.

    ros2 run cellworld_ros cellworld_node --ros-args -p scene:=sandbox   # or ./dev run -p scene:=sandbox
    python3 examples/dig_and_pour.py

It reads the world's bounds and element table from ~/world_info, removes a box of sand with
~/remove, pours water above the pit with ~/spawn, and watches ~/points until the water has
settled into the pit. Exits 0 when the pit holds water, 1 otherwise.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
import yaml
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
POINT = np.dtype({"names": ["x", "y", "z", "element"], "formats": ["<f4", "<f4", "<f4", "u1"],
                  "offsets": [0, 4, 8, 16], "itemsize": 20})


class DigAndPour(Node):
    def __init__(self) -> None:
        super().__init__("dig_and_pour")
        self.info: dict | None = None
        self.cloud: np.ndarray | None = None
        self.create_subscription(String, "/cellworld/world_info", self._on_info, LATCHED)
        self.create_subscription(PointCloud2, "/cellworld/points", self._on_cloud, LATCHED)
        self.spawn = self.create_client(SetParametersAtomically, "/cellworld/spawn")
        self.remove = self.create_client(SetParametersAtomically, "/cellworld/remove")

    def _on_info(self, msg: String) -> None:
        self.info = yaml.safe_load(msg.data)

    def _on_cloud(self, msg: PointCloud2) -> None:
        self.cloud = np.frombuffer(bytes(msg.data), POINT)

    def call(self, client, **params) -> str:
        request = SetParametersAtomically.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in params.items()])
        future = client.call_async(request)
        # spin_once in a loop, not spin_until_future_complete(timeout_sec=...): in rclpy 7.1.6
        # that one gets slower with every call on the same executor (4 ms to 17 ms in 300 calls)
        while not future.done():
            rclpy.spin_once(self, timeout_sec=0.05)
        result = future.result().result
        if not result.successful:
            raise RuntimeError(result.reason)
        return result.reason

    def wait(self, condition, timeout: float) -> bool:
        deadline = time.time() + timeout
        while time.time() < deadline:
            rclpy.spin_once(self, timeout_sec=0.05)
            if condition():
                return True
        return False


def main() -> int:
    rclpy.init()
    agent = DigAndPour()
    try:
        if not agent.wait(lambda: agent.info is not None and agent.cloud is not None, 30.0):
            agent.get_logger().error("no world_info or points from /cellworld")
            return 1
        names = {e["name"]: e["id"] for e in agent.info["elements"]}
        size = np.array(agent.info["world_size"]) * agent.info["voxel_size"]
        origin = np.array(agent.info["origin"])
        centre = origin + size / 2
        pit = [centre[0] - 0.6, centre[1] - 0.6, origin[2] + 0.15 * size[2],
               centre[0] + 0.6, centre[1] + 0.6, origin[2] + size[2]]
        for client in (agent.spawn, agent.remove):
            client.wait_for_service(timeout_sec=10.0)
        agent.get_logger().info("digging: " + agent.call(agent.remove, box=pit, element="sand"))
        for _ in range(5):
            pour = [centre[0] - 0.3, centre[1] - 0.3, origin[2] + 0.8 * size[2],
                    centre[0] + 0.3, centre[1] + 0.3, origin[2] + 0.9 * size[2]]
            agent.get_logger().info("pouring: " + agent.call(agent.spawn, box=pour, element="water"))
            agent.wait(lambda: False, 0.5)

        # The pit's sand walls slide in (a crater of slope one); the water must pool in it,
        # below the sandbox's surface, rather than spread over the top.
        surface = origin[2] + 0.4 * size[2]

        def water_in_pit() -> bool:
            c = agent.cloud
            water = c[c["element"] == names["water"]]
            if water.size == 0:
                return False
            below = water["z"] < surface
            near = np.hypot(water["x"] - centre[0], water["y"] - centre[1]) < 0.25 * size[0]
            return (below & near).mean() > 0.9

        if agent.wait(water_in_pit, 60.0):
            agent.get_logger().info("the pit holds water")
            return 0
        agent.get_logger().error("the water did not settle in the pit")
        return 1
    finally:
        agent.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())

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

import numpy as np
import rclpy
from rcl_interfaces.srv import SetParametersAtomically

from world_watcher import WorldWatcher


class DigAndPour(WorldWatcher):
    def __init__(self) -> None:
        super().__init__("dig_and_pour")
        self.spawn = self.create_client(SetParametersAtomically, "/cellworld/spawn")
        self.remove = self.create_client(SetParametersAtomically, "/cellworld/remove")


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
        agent.get_logger().info("digging: " + agent.request(agent.remove, box=pit, element="sand"))
        for _ in range(5):
            pour = [centre[0] - 0.3, centre[1] - 0.3, origin[2] + 0.8 * size[2],
                    centre[0] + 0.3, centre[1] + 0.3, origin[2] + 0.9 * size[2]]
            agent.get_logger().info("pouring: " + agent.request(agent.spawn, box=pour, element="water"))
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

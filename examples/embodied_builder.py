#!/usr/bin/env python3
"""An embodied agent: it spawns a body, walks to sand, digs, carries it and builds a pile.

    ./dev run -p scene:=empty_box -p "cameras:=[builder_eye]" -p cameras.builder_eye.mount:=builder
    python3 examples/embodied_builder.py

Only its body acts on the world: it spawns the agent ``builder`` (~/spawn_agent), drives it with
velocity commands (~/agents/builder/cmd_vel, geometry_msgs/Twist), steers by its odometry
(~/agents/builder/odom), reads what it carries from its state (~/agents/builder/state), and
digs and places with its tools (~/agents/builder/dig, place). The camera riding on it
(``builder_eye``, if the node mounts one) tells it, from the element labels, whether sand is
ahead before it digs. Where there is no sand yet it pours a heap first (~/spawn), a stand-in
for a world that has some. Exits 0 when the pile stands where it wanted it, 1 otherwise.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import rclpy
import yaml
from geometry_msgs.msg import Twist, Vector3
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import SetParametersAtomically
from sensor_msgs.msg import Image
from std_msgs.msg import String

from world_watcher import LATCHED, WorldWatcher

NAME, CAMERA = "builder", "builder_eye"
LOAD = 8  # cells of sand to carry to the pile
SPEED, TURN = 0.3, 1.0  # m/s, rad/s


class Builder(WorldWatcher):
    def __init__(self) -> None:
        super().__init__("embodied_builder")
        self.odom: Odometry | None = None
        self.state: dict | None = None
        self.labels: np.ndarray | None = None
        base = f"/cellworld/agents/{NAME}"
        self.create_subscription(Odometry, f"{base}/odom", self._on_odom, 10)
        self.create_subscription(String, f"{base}/state", self._on_state, LATCHED)
        self.create_subscription(Image, f"/cellworld/camera/{CAMERA}/labels/image_raw",
                                 self._on_labels, LATCHED)
        self.cmd_vel = self.create_publisher(Twist, f"{base}/cmd_vel", 10)
        self.tools = {name: self.create_client(SetParametersAtomically, f"/cellworld/{name}")
                         for name in ("spawn", "spawn_agent", "remove_agent",
                                      f"agents/{NAME}/dig", f"agents/{NAME}/place")}

    def _on_odom(self, msg: Odometry) -> None:
        self.odom = msg

    def _on_state(self, msg: String) -> None:
        self.state = yaml.safe_load(msg.data)

    def _on_labels(self, msg: Image) -> None:
        self.labels = np.frombuffer(bytes(msg.data), np.uint8).reshape(msg.height, msg.step)

    # -- talking to the node -------------------------------------------------------------
    def call(self, service: str, **params) -> str:
        client = self.tools[service]
        if not client.wait_for_service(timeout_sec=10.0):
            raise RuntimeError(f"no service /cellworld/{service}")
        return self.request(client, **params)

    def drive(self, forward: float = 0.0, turn: float = 0.0) -> None:
        self.cmd_vel.publish(Twist(linear=Vector3(x=forward), angular=Vector3(z=turn)))

    def stop(self) -> None:
        for _ in range(3):  # best effort: one could be lost
            self.drive()
            self.wait(lambda: False, 0.02)

    # -- what it knows of itself ---------------------------------------------------------
    def pose(self) -> tuple[float, float, float]:
        p, q = self.odom.pose.pose.position, self.odom.pose.pose.orientation
        return p.x, p.y, 2.0 * math.atan2(q.z, q.w)

    def carried(self) -> int:
        return sum((self.state or {}).get("carried", {}).values())

    def sees(self, element: int) -> float:
        """The share of the camera's pixels that show ``element`` (0 without a camera)."""
        return 0.0 if self.labels is None else float((self.labels == element).mean())

    # -- behaviours ----------------------------------------------------------------------
    def face(self, yaw: float, timeout: float = 15.0) -> bool:
        """Turn on the spot until odometry says the heading is ``yaw``."""
        def error() -> float:
            return math.remainder(yaw - self.pose()[2], math.tau)

        def turned() -> bool:
            e = error()
            if abs(e) < 0.05:
                return True
            self.drive(turn=math.copysign(min(TURN, 4.0 * abs(e)), e))
            return False
        done = self.wait(turned, timeout)
        self.stop()
        return done

    def walk_to(self, x: float, y: float, stop_short: float, timeout: float = 30.0) -> bool:
        """Face the point, then walk until odometry says it is within ``stop_short`` metres of
        it or the state says something blocks the way."""
        here = self.pose()
        if not self.face(math.atan2(y - here[1], x - here[0])):
            return False
        start_step = self.state["step"]

        def arrived() -> bool:
            px, py, _ = self.pose()
            blocked = self.state["blocked"] is not None and self.state["step"] > start_step + 2
            if math.hypot(x - px, y - py) <= stop_short or blocked:
                return True
            self.drive(forward=SPEED)
            return False
        done = self.wait(arrived, timeout)
        self.stop()
        return done


def main() -> int:
    rclpy.init()
    me = Builder()
    try:
        if not me.wait(lambda: me.info is not None and me.cloud is not None, 30.0):
            me.get_logger().error("no world_info or points from /cellworld")
            return 1
        ids = {e["name"]: e["id"] for e in me.info["elements"]}
        voxel = me.info["voxel_size"]
        origin = np.array(me.info["origin"])
        floor = origin[2]
        def cell_centre(fx: float, fy: float) -> np.ndarray:
            """The centre of the cell at fractions of the world's width and depth."""
            cells = np.floor(np.array(me.info["world_size"][:2]) * [fx, fy])
            return origin[:2] + (cells + 0.5) * voxel

        sand_at = cell_centre(0.7, 0.5)  # where it digs (east)
        pile_at = cell_centre(0.25, 0.5)  # where it builds (west)
        start = cell_centre(0.45, 0.5)

        sand = me.cloud[me.cloud["element"] == ids["sand"]]
        if sand.size == 0:  # a stand-in for a world with sand in it: a flat heap, 2 cells high
            lo, hi = sand_at - 2.5 * voxel, sand_at + 2.5 * voxel
            me.get_logger().info("no sand: pouring a heap: " + me.call(
                "spawn", box=[lo[0], lo[1], floor, hi[0], hi[1], floor + 1.5 * voxel],
                element="sand"))
        me.get_logger().info("spawning my body: " + me.call(
            "spawn_agent", name=NAME, position=[float(start[0]), float(start[1]), float(floor)],
            yaw=0.0, capacity=LOAD))
        if not me.wait(lambda: me.odom is not None and me.state is not None, 15.0):
            me.get_logger().error("no odometry or state of my body")
            return 1

        # walk to the sand: its nearest cell, stopping when it blocks the way
        me.wait(lambda: False, 1.0)  # the cloud with the heap
        sand = me.cloud[me.cloud["element"] == ids["sand"]]
        here = np.array(me.pose()[:2])
        nearest = sand[np.argmin(np.hypot(sand["x"] - here[0], sand["y"] - here[1]))]
        me.walk_to(float(nearest["x"]), float(nearest["y"]), stop_short=1.2 * voxel)
        me.get_logger().info(f"at the sand: odometry {me.pose()[:2]}, blocked by "
                             f"{(me.state['blocked'] or {}).get('element')}")
        if me.labels is not None:
            me.wait(lambda: me.sees(ids["sand"]) > 0.05, 5.0)
            me.get_logger().info(f"my camera sees {me.sees(ids['sand']):.0%} sand ahead")

        # dig until loaded: step forward into the hole when nothing is in reach any more
        for _ in range(20):
            if me.carried() >= LOAD:
                break
            reply = me.call(f"agents/{NAME}/dig", target="front", count=LOAD, reach=2)
            me.get_logger().info("digging: " + reply)
            if reply.startswith("dug=0"):
                me.wait(lambda: False, 0.3)
                me.drive(forward=SPEED)
                me.wait(lambda: False, 0.4)
                me.stop()
            me.wait(lambda: False, 0.2)
        me.wait(lambda: me.carried() >= LOAD, 5.0)
        load = me.carried()
        if load == 0:
            me.get_logger().error("dug no sand")
            return 1

        # carry it west and pile it up, a few cells at a time (the heap slides into a cone)
        # (it moves a cell at a time: within 0.6 of a cell is on the cell)
        me.walk_to(float(pile_at[0]), float(pile_at[1]), stop_short=0.6 * voxel)
        me.get_logger().info(f"at the building site: odometry {me.pose()[:2]}")
        for _ in range(40):
            if me.carried() == 0:
                break
            reply = me.call(f"agents/{NAME}/place", target="front", count=2, element="sand")
            me.get_logger().info("building: " + reply)
            me.wait(lambda: False, 0.4)  # the top cell slides off before the next
        me.wait(lambda: me.carried() == 0, 5.0)
        x, y, yaw = me.pose()
        ahead = np.array([x + math.cos(yaw) * 2 * voxel, y + math.sin(yaw) * 2 * voxel])
        me.wait(lambda: False, 2.0)  # the pile settles; the cloud catches up
        c = me.cloud[me.cloud["element"] == ids["sand"]]
        near = int((np.hypot(c["x"] - ahead[0], c["y"] - ahead[1]) < 4 * voxel).sum())
        if me.carried() == 0 and near >= load:
            me.get_logger().info(f"built a pile of {near} sand cells at {ahead.round(2).tolist()}"
                                 f" from {load} carried")
            return 0
        me.get_logger().error(f"no pile: {near} sand cells near {ahead.tolist()}, still "
                              f"carrying {me.carried()}")
        return 1
    finally:
        try:
            me.stop()
        finally:
            me.destroy_node()
            rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())

"""What the example agents share: a plain rclpy node that watches the world (~/world_info and
~/points, both latched), calls the node's SetParametersAtomically services and waits for a
condition while spinning. Stock message types only; run the examples from this folder's
parent (``python3 examples/<name>.py``), so that this module is found beside them."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import rclpy
import yaml
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.client import Client
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: One point of ~/points: x, y, z (metres) and the element id.
POINT = np.dtype({"names": ["x", "y", "z", "element"], "formats": ["<f4", "<f4", "<f4", "u1"],
                  "offsets": [0, 4, 8, 16], "itemsize": 20})


class WorldWatcher(Node):
    """``info`` (the parsed ~/world_info) and ``cloud`` (~/points as POINT records), None until
    they arrive."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.info: dict | None = None
        self.cloud: np.ndarray | None = None
        self.create_subscription(String, "/cellworld/world_info", self._on_info, LATCHED)
        self.create_subscription(PointCloud2, "/cellworld/points", self._on_cloud, LATCHED)

    def _on_info(self, msg: String) -> None:
        self.info = yaml.safe_load(msg.data)

    def _on_cloud(self, msg: PointCloud2) -> None:
        self.cloud = np.frombuffer(bytes(msg.data), POINT)

    def request(self, client: Client, **params) -> str:
        """Call a SetParametersAtomically service with ``params``: its reason, or RuntimeError
        with the reason of a refusal."""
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

    def wait(self, condition: Callable[[], bool], timeout: float) -> bool:
        """Spin until ``condition()`` holds (True) or ``timeout`` seconds pass (False)."""
        deadline = time.time() + timeout
        while time.time() < deadline:
            rclpy.spin_once(self, timeout_sec=0.05)
            if condition():
                return True
        return False

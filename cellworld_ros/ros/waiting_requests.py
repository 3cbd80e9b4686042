"""Whether a request waits at one of a node's services, asked without taking it.

The executor runs ready timers before ready services, and a node stepping flat out always has
its step timer ready: a request that arrives during a step would wait for that step and then
for the next one. The step timer asks this first and lets the request go ahead. rclpy has no
public call for it; this is the zero-timeout wait that its executor itself makes, on a wait
set that holds the node's services alone (nothing is taken: the executor's own wait then
finds the request still there).
"""

from __future__ import annotations

from contextlib import ExitStack

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node


class WaitingRequests:
    def __init__(self, node: Node) -> None:
        self._node = node

    def any(self) -> bool:
        """True when a request waits at one of the node's services."""
        services = list(self._node.services)
        if not services:
            return False
        with ExitStack() as handles:
            for service in services:
                handles.enter_context(service.handle)
            handles.enter_context(self._node.context.handle)
            wait_set = _rclpy.WaitSet(0, 0, 0, 0, len(services), 0, self._node.context.handle)
            for service in services:
                wait_set.add_service(service.handle)
            wait_set.wait(0)
            return bool(wait_set.get_ready_entities("service"))

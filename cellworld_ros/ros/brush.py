"""The brush: a point clicked in RViz or Foxglove (``/clicked_point``) becomes an edit.

A stroke is exactly a ``spawn`` of a ``sphere`` of ``brush_element`` with ``brush_radius`` and
mode ``fill`` (or a ``remove`` of that sphere where the element is ``vacuum``), made through the
node's own service callback: ``~/edits``, the ledger and replay see an ordinary edit. A point
outside the world or in another frame is ignored with one warning.
"""

from __future__ import annotations

import math
from typing import Callable

from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import SetParametersResult
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..core import ElementTable, World
from .parameters import ConfigError

TOPIC = "/clicked_point"
VACUUM = "vacuum"


class Ignored(Exception):
    """A clicked point that makes no stroke (the message says why)."""


def stroke(point: PointStamped, frame_id: str, world: World, element: str,
           radius: float) -> tuple[str, list]:
    """The service (``spawn`` or ``remove``) and the request parameters of one stroke."""
    p = point.point
    if point.header.frame_id != frame_id:
        msg = (f"clicked point in frame {point.header.frame_id!r} ignored: the brush takes "
               f"points in the world frame {frame_id!r}")
        raise Ignored(msg)
    centre = [p.x, p.y, p.z]
    lo = [float(o) for o in world.origin]
    hi = [o + n * world.voxel_size for o, n in zip(lo, world.shape)]
    if not all(math.isfinite(c) and a <= c <= b for c, a, b in zip(centre, lo, hi)):
        msg = (f"clicked point ({p.x:.3f}, {p.y:.3f}, {p.z:.3f}) ignored: outside the world "
               f"[{lo[0]:g}..{hi[0]:g}] x [{lo[1]:g}..{hi[1]:g}] x [{lo[2]:g}..{hi[2]:g}] m")
        raise Ignored(msg)
    sphere = Parameter("sphere", value=[float(c) for c in centre] + [float(radius)])
    if element == VACUUM:
        return "remove", [sphere.to_parameter_msg()]
    return "spawn", [sphere.to_parameter_msg(), Parameter("element", value=element).to_parameter_msg(),
                     Parameter("mode", value="fill").to_parameter_msg()]


def check_element(name: str, table: ElementTable) -> str | None:
    """Why ``name`` cannot be the brush's element, or None."""
    names = [e.name for e in table.elements]
    if name in names:
        return None
    return f"brush_element must be one of {', '.join(names)} (vacuum removes), got {name!r}"


class Brush:
    """Subscribes ``/clicked_point`` and applies strokes through ``services`` (the node's spawn
    and remove callbacks, by name)."""

    def __init__(self, node: Node, table: ElementTable, world: Callable[[], World],
                 config: Callable[[], object],
                 services: dict[str, Callable]) -> None:
        self.node, self.table, self.world, self.config = node, table, world, config
        self.services = services
        problem = check_element(config().brush_element, table)
        if problem:
            raise ConfigError(problem)
        node.add_on_set_parameters_callback(self._validate)
        self.subscription = node.create_subscription(PointStamped, TOPIC, self.clicked, 10)

    def _validate(self, params) -> SetParametersResult:
        for p in params:
            problem = check_element(p.value, self.table) if p.name == "brush_element" else None
            if problem:
                return SetParametersResult(successful=False, reason=problem)
        return SetParametersResult(successful=True)

    def clicked(self, point: PointStamped) -> None:
        config = self.config()
        try:
            service, parameters = stroke(point, config.frame_id, self.world(),
                                         config.brush_element, config.brush_radius)
        except Ignored as exc:
            self.node.get_logger().warning(str(exc))
            return
        request = SetParametersAtomically.Request(parameters=parameters)
        reply = self.services[service](request, SetParametersAtomically.Response())
        if not reply.result.successful:
            self.node.get_logger().warning(f"brush stroke refused: {reply.result.reason}")

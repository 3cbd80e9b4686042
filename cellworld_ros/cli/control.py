"""``pause``, ``resume``, ``step N``: the node's stepping (~/set_paused, ~/step_simulation)."""

from __future__ import annotations

from .errors import refused
from .node_client import NodeClient, node_options


def register(commands) -> None:
    parent = node_options()
    for name, paused in (("pause", True), ("resume", False)):
        sub = commands.add_parser(name, parents=[parent], help=f"{name} stepping",
                                  description=f"{name.capitalize()} stepping (~/set_paused).")
        sub.set_defaults(run=lambda args, paused=paused: _set_paused(args, paused))
    step = commands.add_parser("step", parents=[parent], help="advance N steps while paused",
                               description="Advance N steps while paused (~/step_simulation); "
                               "the node refuses while it is running.")
    step.add_argument("steps", metavar="N", type=int, nargs="?", default=1,
                      help="steps to take (default 1; at most the node's max_steps_per_call)")
    step.set_defaults(run=_step)


def _set_paused(args, paused: bool) -> int:
    from std_srvs.srv import SetBool
    with NodeClient(args) as node:
        response = node.call("set_paused", SetBool, SetBool.Request(data=paused))
    if not response.success:
        raise refused(response.message)
    print(response.message)
    return 0


def _step(args) -> int:
    with NodeClient(args) as node:
        print(node.edit("step_simulation", steps=args.steps))
    return 0

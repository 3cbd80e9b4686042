"""``agent spawn|remove|list|drive|dig|place|state|teleop``: the node's agents
(msg_conventions/agents.md) from a shell.

``spawn`` and ``remove`` call ``~/spawn_agent`` and ``~/remove_agent``; ``dig`` and
``place`` an agent's ``~/agents/<n>/dig`` and ``place``; ``drive`` publishes
``geometry_msgs/Twist`` on its ``cmd_vel`` at a rate for a while, then a stop; ``list`` finds
the node's agents' state topics (``/diagnostics`` cannot tell two nodes apart) and reads each;
``state`` prints the agent's latched YAML state. ``teleop`` (cli/teleop.py)
drives one from the keyboard.
"""

from __future__ import annotations

import argparse
import math
import time

from .edit import _region, _region_options
from .errors import USAGE, CliError
from .node_client import NodeClient, node_options

#: Commands repeated this often by default: well within the node's agent_cmd_timeout_s (0.5 s).
DEFAULT_RATE_HZ = 20.0
#: Zero Twists sent at the end of a drive: cmd_vel is best effort, one could be lost.
STOP_REPEATS = 3


def register(commands) -> None:
    parent = node_options()
    agent = commands.add_parser("agent", help="spawn, drive, dig with and list agents",
                                description="The node's agents: bodies driven by velocity "
                                "commands that dig and place matter (~/spawn_agent, "
                                "~/remove_agent, ~/agents/<n>/...).")
    verbs = agent.add_subparsers(dest="verb", metavar="VERB", required=True)

    spawn = verbs.add_parser("spawn", parents=[parent], help="a new agent",
                             description="A new agent (~/spawn_agent) whose body's bottom face "
                             "is centred on the position.")
    spawn.add_argument("name", metavar="NAME", help="a ROS name token: scout, robot_2")
    spawn.add_argument("--position", nargs=3, type=float, required=True,
                       metavar=("X", "Y", "Z"), help="metres: the centre of the body's bottom face")
    spawn.add_argument("--yaw", type=float, help="radians, 0 = +x, counter-clockwise (default 0)")
    spawn.add_argument("--size", nargs=3, type=int, metavar=("W", "D", "H"),
                       help="cells (default 1 1 2)")
    spawn.add_argument("--capacity", type=int, metavar="N",
                       help="cells it can carry (default 1000)")
    spawn.set_defaults(run=_spawn)

    remove = verbs.add_parser("remove", parents=[parent], help="remove an agent",
                              description="Remove an agent (~/remove_agent); what it carried is "
                              "put back around its body.")
    remove.add_argument("name", metavar="NAME")
    remove.set_defaults(run=_remove)

    listing = verbs.add_parser("list", parents=[parent], help="the agents, one line each",
                               description="The agents, one line each: name, body cells (lowest "
                               "and highest), cells carried in all and per element (from each "
                               "agent's latched state).")
    listing.set_defaults(run=_list)

    drive = verbs.add_parser("drive", parents=[parent], help="drive an agent for a while",
                             description="Publish a velocity command on ~/agents/NAME/cmd_vel "
                             "at --rate for --for seconds, then a stop; prints where the agent "
                             "ended up (its odometry).")
    drive.add_argument("name", metavar="NAME")
    drive.add_argument("--forward", type=float, default=0.0, metavar="M_S",
                       help="m/s along the heading (linear.x; negative backwards)")
    drive.add_argument("--lateral", type=float, default=0.0, metavar="M_S",
                       help="m/s to the left (linear.y)")
    drive.add_argument("--turn", type=float, default=0.0, metavar="RAD_S",
                       help="rad/s, counter-clockwise (angular.z)")
    drive.add_argument("--jump", action="store_true", help="jump whenever the body can")
    drive.add_argument("--for", dest="duration", type=float, default=1.0, metavar="S",
                       help="seconds to drive (default 1)")
    drive.add_argument("--rate", type=float, default=DEFAULT_RATE_HZ, metavar="HZ",
                       help=f"commands per second (default {DEFAULT_RATE_HZ:g})")
    drive.set_defaults(run=lambda args: _drive(drive, args))

    for action, text in (("dig", "take matter into the agent's inventory"),
                         ("place", "put carried matter back into the world")):
        tool = verbs.add_parser(action, parents=[parent], help=text,
                                description=f"{text[0].upper()}{text[1:]} (~/agents/NAME/"
                                f"{action}): the layer --target names, or a region within "
                                "--reach of the body.")
        tool.add_argument("name", metavar="NAME")
        tool.add_argument("--target", choices=("front", "below", "above"),
                          help="the layer beyond the front face, under or over the body "
                          "(default front)")
        _region_options(tool, required=False)
        tool.add_argument("--count", type=int, metavar="N", help="cells at most (default 1)")
        tool.add_argument("--reach", type=int, metavar="R", help="cells, 1 to 8 (default 1)")
        if action == "place":
            tool.add_argument("--element", metavar="ELEMENT",
                              help="what to place (default: the element carried most)")
        tool.set_defaults(run=lambda args, tool=tool, action=action: _tool(tool, args, action))

    state = verbs.add_parser("state", parents=[parent], help="an agent's state (YAML)",
                             description="The agent's latched state, as the node publishes it "
                             "on ~/agents/NAME/state (YAML: cells, yaw, carried, command, ...).")
    state.add_argument("name", metavar="NAME")
    state.set_defaults(run=_state)

    from . import teleop  # its own module: terminal handling
    teleop.register(verbs, parent)
    for name, verb in verbs.choices.items():  # errors say "cellworld agent drive: ..."
        verb.set_defaults(command=f"agent {name}")


# -- helpers ---------------------------------------------------------------------------------
def _optional(args: argparse.Namespace, **names: str) -> dict:
    """The request parameters ``{parameter: args.<attribute>}`` that were given."""
    values = {param: getattr(args, attr) for param, attr in names.items()}
    return {k: (list(v) if isinstance(v, (list, tuple)) else v) for k, v in values.items()
            if v is not None}


def finite(value: float, option: str) -> float:
    """``value`` unless NaN or infinite (a usage error naming ``option``)."""
    if not math.isfinite(value):
        raise CliError(f"{option} must be a finite number, got {value}", code=USAGE)
    return value


def agent_topic(node: NodeClient, name: str, what: str) -> str:
    return node.name(f"agents/{name}/{what}")


def no_agent(node: NodeClient, name: str, kind: str, full: str) -> CliError:
    """The error for an agent's ``kind`` (``service`` or ``topic``) ``full`` not there in time:
    no node, a busy node (the name exists but did not answer), or a node without that agent."""
    if node._node_seen() and not _node_has(node, kind, full):
        return CliError(f"node {node.node_name} has no agent {name!r} (no {kind} {full} after "
                        f"{node.timeout:g} s; 'cellworld agent list' names the agents)")
    return node.unreachable(f"{kind} {full}")


def _node_has(node: NodeClient, kind: str, full: str) -> bool:
    """Whether the node serves the service ``full``, or publishes or subscribes the topic
    ``full`` (this process's own end of a topic does not count)."""
    if kind == "service":  # (the graph's service names include those with only a client)
        namespace, _, name = node.node_name.rpartition("/")
        served = node.ros.get_service_names_and_types_by_node(name, namespace or "/")
        return full in {n for n, _ in served}
    ends = [*node.ros.get_publishers_info_by_topic(full),
            *node.ros.get_subscriptions_info_by_topic(full)]
    return any(f"{e.node_namespace.rstrip('/')}/{e.node_name}" == node.node_name for e in ends)


def wait_for_subscriber(node: NodeClient, publisher, name: str) -> None:
    """Until the node's cmd_vel subscription of agent ``name`` has matched ``publisher``."""
    deadline = time.monotonic() + node.timeout
    while publisher.get_subscription_count() == 0:
        if time.monotonic() > deadline:
            raise no_agent(node, name, "topic", publisher.topic_name)
        time.sleep(0.02)


def twist(forward: float = 0.0, lateral: float = 0.0, turn: float = 0.0, jump: bool = False):
    from geometry_msgs.msg import Twist, Vector3
    return Twist(linear=Vector3(x=float(forward), y=float(lateral), z=1.0 if jump else 0.0),
                 angular=Vector3(z=float(turn)))


def pose_line(odom) -> str:
    """``base_link X Y Z m, yaw Y rad`` of an Odometry."""
    p, q = odom.pose.pose.position, odom.pose.pose.orientation
    yaw = 2.0 * math.atan2(q.z, q.w)
    return f"base_link {p.x:.3f} {p.y:.3f} {p.z:.3f} m, yaw {math.remainder(yaw, math.tau):.3f} rad"


def tool_call(node: NodeClient, name: str, action: str, **params) -> str:
    """An agent's dig or place: the node's reply, or CliError (refused, or no such agent)."""
    try:
        return node.edit(f"agents/{name}/{action}", **params)
    except CliError as exc:
        if "did not answer" in str(exc):  # the node is up: its agent is not
            raise no_agent(node, name, "service", agent_topic(node, name, action)) from None
        raise


# -- the verbs -------------------------------------------------------------------------------
def _spawn(args) -> int:
    for i, v in enumerate(args.position):
        finite(v, f"--position ({'XYZ'[i]})")
    if args.yaw is not None:
        finite(args.yaw, "--yaw")
    params = {"name": args.name, "position": list(args.position),
              **_optional(args, yaw="yaw", size="size", capacity="capacity")}
    with NodeClient(args) as node:
        print(node.edit("spawn_agent", **params))
    return 0


def _remove(args) -> int:
    with NodeClient(args) as node:
        print(node.edit("remove_agent", name=args.name))
    return 0


def _agent_names(node: NodeClient) -> list[str]:
    """The agents of the node, from the graph: the ``~/agents/<n>/state`` topics it publishes.
    Waits until the node and its endpoints are seen (its ``~/world_info``), within the
    timeout."""
    prefix, world_info = node.name("agents/"), node.name("world_info")
    deadline = time.monotonic() + node.timeout
    while not (node._node_seen() and _node_has(node, "topic", world_info)):
        if time.monotonic() > deadline:
            raise node.unreachable(f"topic {world_info}")
        time.sleep(0.05)
    names = {n[len(prefix):-len("/state")] for n, _ in node.ros.get_topic_names_and_types()
             if n.startswith(prefix) and n.endswith("/state")
             and n.count("/") == prefix.count("/") + 1}
    return sorted(n for n in names if _node_has(node, "topic", f"{prefix}{n}/state"))


def agent_line(state: dict) -> str:
    """``name cells=i,j,k..i,j,k carried=N element=N ...`` of an agent's state document."""
    cells = "..".join(",".join(str(v) for v in cell) for cell in state["cells"])
    carried = state.get("carried") or {}
    per_element = "".join(f" {e}={n}" for e, n in sorted(carried.items()))
    return f"{state['name']} cells={cells} carried={sum(carried.values())}{per_element}"


def _list(args) -> int:
    import yaml
    from std_msgs.msg import String
    with NodeClient(args) as node:
        names = _agent_names(node)
        received = {n: node.subscribe(agent_topic(node, n, "state"), String) for n in names}
        lines = []
        for name, messages in received.items():
            try:
                lines.append(agent_line(yaml.safe_load(node.first(messages, name).data)))
            except CliError:  # removed since the graph named it
                continue
    for line in lines:
        print(line)
    return 0


def _drive(parser, args) -> int:
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    for option in ("forward", "lateral", "turn", "duration", "rate"):
        flag = "--for" if option == "duration" else f"--{option}"
        finite(getattr(args, option), flag)
    if args.duration < 0:
        parser.error(f"--for must be 0 or more seconds, got {args.duration:g}")
    if args.rate <= 0:
        parser.error(f"--rate must be more than 0 per second, got {args.rate:g}")
    command = twist(args.forward, args.lateral, args.turn, args.jump)
    with NodeClient(args) as node:
        odometry = node.subscribe(agent_topic(node, args.name, "odom"), Odometry, qos=10)
        publisher = node.ros.create_publisher(Twist, agent_topic(node, args.name, "cmd_vel"), 10)
        wait_for_subscriber(node, publisher, args.name)
        start, period, sent = time.monotonic(), 1.0 / args.rate, 0
        try:
            while time.monotonic() - start < args.duration:
                publisher.publish(command)
                sent += 1
                time.sleep(max(0.0, start + sent * period - time.monotonic()))
        finally:  # Ctrl-C included: the agent stops rather than waiting out the node's timeout
            for _ in range(STOP_REPEATS):
                publisher.publish(twist())
                time.sleep(0.01)
        # a step or two for the stop to act on; odometry comes at least once a second
        deadline = time.monotonic() + min(node.timeout, 1.5)
        seen = len(odometry)
        while len(odometry) <= seen and time.monotonic() < deadline:
            time.sleep(0.02)
        where = f"; {pose_line(odometry[-1])}" if odometry else ""
    print(f"drove {args.name!r} {args.duration:g} s at {args.rate:g} Hz ({sent} commands), "
          f"then stopped{where}")
    return 0


def _tool(parser, args, action: str) -> int:
    region = _region(parser, args)
    if region and args.target:
        parser.error(f"--target {args.target} and a region (--{next(iter(region))}) exclude "
                     f"each other")
    params = {**region, **_optional(args, target="target", count="count", reach="reach")}
    if action == "place" and args.element:
        params["element"] = args.element
    with NodeClient(args) as node:
        print(tool_call(node, args.name, action, **params))
    return 0


def _state(args) -> int:
    from std_msgs.msg import String
    with NodeClient(args) as node:
        topic = agent_topic(node, args.name, "state")
        received = node.subscribe(topic, String)
        try:
            message = node.first(received, topic)
        except CliError:
            raise no_agent(node, args.name, "topic", topic) from None
    print(message.data, end="" if message.data.endswith("\n") else "\n")
    return 0

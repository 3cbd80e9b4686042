"""The node's agents on ROS: spawned and removed by service, driven by ``cmd_vel``, digging and
placing by service, reporting odometry and state; every change they make is an edit on
``~/edits``.

Two layers. The plain functions at the top convert between ROS units (metres, m/s, rad/s) and
the core's (cells, cells per step, 1/65536 turns per step) and apply an agent edit to a
:class:`~cellworld_ros.core.Simulation`; ``cellworld replay`` applies recorded edits with the
same :func:`apply_edit`, so a replay needs no conversion of its own. :class:`AgentPorts` wires
them to the node: per agent a ``cmd_vel`` subscription, ``dig`` and ``place`` services, ``odom``
and a latched ``state``, created on spawn and destroyed on remove, reset and load
(:meth:`AgentPorts.sync`). The node calls :meth:`AgentPorts.before_step` before every step (the
commands in force are sampled there) and :meth:`AgentPorts.after_step` after it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import yaml
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, Quaternion, Transform, TransformStamped, Twist, Vector3
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterType, SetParametersResult
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header, String

from ..core import CellworldError, EditError, Simulation
from ..core.agents import (DEFAULT_CAPACITY, DEFAULT_SIZE, MAX_SPEED_FIXED, MAX_TURN_FIXED,
                           TARGETS)
from ..core.kernels.agents import ONE as FIXED  # 1/65536 cell, 1/65536 turn
from . import messages, requests
from .cameras.poses import OneWarning

_T = ParameterType
_NUMBERS = (_T.PARAMETER_DOUBLE_ARRAY, _T.PARAMETER_INTEGER_ARRAY)
_NUMBER = (_T.PARAMETER_DOUBLE, _T.PARAMETER_INTEGER)
_REGIONS = {"box": _NUMBERS, "sphere": _NUMBERS, "points": _NUMBERS,
            "cells": (_T.PARAMETER_INTEGER_ARRAY,)}
#: What each agent service takes (and what its edit records): parameter name -> types.
SCHEMAS = {
    "spawn_agent": {"name": (_T.PARAMETER_STRING,), "position": _NUMBERS, "yaw": _NUMBER,
                    "size": (_T.PARAMETER_INTEGER_ARRAY,), "capacity": (_T.PARAMETER_INTEGER,)},
    "remove_agent": {"name": (_T.PARAMETER_STRING,)},
    "dig": {"target": (_T.PARAMETER_STRING,), "count": (_T.PARAMETER_INTEGER,),
            "reach": (_T.PARAMETER_INTEGER,), **_REGIONS},
    "place": {"target": (_T.PARAMETER_STRING,), "count": (_T.PARAMETER_INTEGER,),
              "reach": (_T.PARAMETER_INTEGER,), "element": (_T.PARAMETER_STRING,), **_REGIONS},
    # the edit of a change of the command in force, in the core's units
    "cmd_vel": {"forward": (_T.PARAMETER_INTEGER,), "lateral": (_T.PARAMETER_INTEGER,),
                "turn": (_T.PARAMETER_INTEGER,), "jump": (_T.PARAMETER_BOOL,)},
}
ODOM_PERIOD_S = 1.0
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: cmd_vel: best effort, so that reliable and best-effort controllers are both heard.
COMMANDS = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
#: ``/tf`` as tf2's dynamic broadcaster has it (reliable, volatile, 100 deep).
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
TF_KEY = "agents.tf"


def tf_message_type():
    """tf2_msgs/TFMessage where it can be imported (a full ROS install), else None: the
    ROS wheels on PyPI have no tf2_msgs, and there the frames go on the live view only."""
    try:
        from tf2_msgs.msg import TFMessage
    except ImportError:
        return None
    return TFMessage

#: (forward, lateral) in 1/65536 cell per step, turn in 1/65536 turn per step, jump.
Command = tuple[int, int, int, bool]
STOP: Command = (0, 0, 0, False)


# -- units -----------------------------------------------------------------------------------
def _finite(values, what: str, count: int | None = None) -> list[float]:
    items = [float(v) for v in values]
    if count is not None and len(items) != count:
        msg = f"{what} needs {count} numbers, got {len(items)}: {items}"
        raise requests.RequestError(msg)
    bad = [v for v in items if not math.isfinite(v)]
    if bad:
        msg = f"{what} must be finite numbers, got {items}"
        raise requests.RequestError(msg)
    return items


def cell_of(position, size, origin, voxel_size: float) -> tuple[int, int, int]:
    """The body box's lowest cell for ``position`` [x y z], metres, of the centre of its bottom
    face (the nearest cell boundary on each axis)."""
    x, y, z = _finite(position, "position [x y z]", 3)
    w, d, _ = size
    ox, oy, oz = origin
    return (math.floor((x - ox) / voxel_size - w / 2 + 0.5),
            math.floor((y - oy) / voxel_size - d / 2 + 0.5),
            math.floor((z - oz) / voxel_size + 0.5))


def base_position(state, origin, voxel_size: float) -> tuple[float, float, float]:
    """The centre of the body's bottom face (``<name>/base_link``), metres."""
    (i, j, k), _ = state.cells
    w, d, _ = state.size
    return (origin[0] + (i + w / 2) * voxel_size, origin[1] + (j + d / 2) * voxel_size,
            origin[2] + k * voxel_size)


def command_from_twist(msg: Twist, voxel_size: float, step_period_s: float) -> Command:
    """A Twist (m/s, rad/s; ``linear.z > 0`` a jump) as the core's command, clamped to the
    core's bounds (just below 2 cells and half a turn per step); ValueError names a number that
    is NaN or infinite."""
    numbers = {"linear.x": msg.linear.x, "linear.y": msg.linear.y, "linear.z": msg.linear.z,
               "angular.z": msg.angular.z}
    bad = {k: v for k, v in numbers.items() if not math.isfinite(v)}
    if bad:
        msg_text = f"cmd_vel with non-finite {', '.join(f'{k}={v}' for k, v in bad.items())}"
        raise ValueError(msg_text)
    cells = step_period_s / voxel_size * FIXED

    def fixed(value: float, scale: float, limit: int) -> int:
        return max(-limit, min(limit, round(value * scale)))
    return (fixed(msg.linear.x, cells, MAX_SPEED_FIXED),
            fixed(msg.linear.y, cells, MAX_SPEED_FIXED),
            fixed(msg.angular.z, step_period_s / math.tau * FIXED, MAX_TURN_FIXED),
            msg.linear.z > 0.0)


def command_of(state) -> Command:
    """The command in force of an AgentState, in fixed point."""
    forward, lateral, turn, jump = state.command_fixed
    return int(forward), int(lateral), int(turn), bool(jump)


def set_command(simulation: Simulation, name: str, command: Command) -> None:
    simulation.command_fixed(name, *command)


def command_parameters(command: Command) -> list[Parameter]:
    """The request of a command edit (SCHEMAS["cmd_vel"])."""
    forward, lateral, turn, jump = command
    return [messages.parameter("forward", forward), messages.parameter("lateral", lateral),
            messages.parameter("turn", turn), messages.parameter("jump", jump)]


# -- requests --------------------------------------------------------------------------------
def split_service(service: str) -> tuple[str | None, str]:
    """``agents/<n>/dig`` as (n, "dig"); ``spawn_agent`` as (None, "spawn_agent")."""
    parts = service.split("/")
    if len(parts) == 3 and parts[0] == "agents":
        return parts[1], parts[2]
    return None, service


def is_agent_edit(service: str) -> bool:
    return split_service(service)[1] in SCHEMAS


def parse(service: str, parameters) -> dict:
    """The request of an agent service (or a recorded agent edit), checked."""
    return requests.parse(split_service(service)[1], parameters, SCHEMAS)


@dataclass(frozen=True)
class AgentSpec:
    """An agent to add: the core's arguments (cells, radians)."""

    name: str
    cell: tuple[int, int, int]
    yaw: float = 0.0
    size: tuple[int, int, int] = DEFAULT_SIZE
    capacity: int = DEFAULT_CAPACITY

    def add_to(self, simulation: Simulation):
        return simulation.add_agent(self.name, self.cell, yaw=self.yaw, size=self.size,
                                    capacity=self.capacity)

    def as_dict(self) -> dict:
        return {"name": self.name, "cell": list(self.cell), "yaw": self.yaw,
                "size": list(self.size), "capacity": self.capacity}

    @classmethod
    def from_dict(cls, d: dict) -> AgentSpec:
        return cls(d["name"], tuple(d["cell"]), float(d["yaw"]), tuple(d["size"]),
                   int(d["capacity"]))


def spec_from_values(values: dict, origin, voxel_size: float) -> AgentSpec:
    """``spawn_agent``'s values (or an agent's parameters) as an AgentSpec."""
    if "name" not in values:
        raise requests.RequestError("spawn_agent needs name (string): a letter, then letters, "
                                    "digits or '_', at most 64 characters")
    if "position" not in values:
        raise requests.RequestError("spawn_agent needs position (double[3]): x y z, metres, "
                                    "of the centre of the body's bottom face")
    size = tuple(int(v) for v in values.get("size", DEFAULT_SIZE))
    if len(size) != 3 or min(size) < 1:
        msg = f"size needs 3 whole numbers >= 1 (cells w d h), got {list(size)}"
        raise requests.RequestError(msg)
    (yaw,) = _finite([values.get("yaw", 0.0)], "yaw")
    return AgentSpec(values["name"], cell_of(values["position"], size, origin, voxel_size), yaw,
                     size, int(values.get("capacity", DEFAULT_CAPACITY)))


def _target(values: dict):
    """A tool's target: front, below, above, or a region (box, sphere, cells, points)."""
    regions = [k for k in _REGIONS if k in values]
    if regions and "target" in values:
        msg = f"give target or a region, not both (got target and {', '.join(regions)})"
        raise requests.RequestError(msg)
    if regions:
        return requests.region(values)
    target = values.get("target", "front")
    if target not in TARGETS:
        msg = (f"unknown target {target!r}: one of {', '.join(TARGETS)}, or a region (box, "
               f"sphere, cells, points) within reach of the body")
        raise requests.RequestError(msg)
    return target


def _tool_arguments(values: dict) -> dict:
    """dig's and place's arguments (the core checks count and reach)."""
    return {"target": _target(values), "count": values.get("count", 1),
            "reach": values.get("reach", 1)}


def _require_agent(simulation: Simulation, name: str) -> None:
    names = simulation.agents()
    if name not in names:
        msg = f"no agent named {name!r}; agents: {', '.join(names) or 'none'}"
        raise EditError(msg)


def apply_edit(simulation: Simulation, service: str, values: dict):
    """Apply one agent edit (the node's, or a recorded one): the core's result (an
    AgentState, a ToolResult, or None for a command); RequestError or a core error, with
    nothing changed, for a refused one."""
    agent, action = split_service(service)
    world = simulation.world
    if action == "spawn_agent":
        return spec_from_values(values, world.origin, world.voxel_size).add_to(simulation)
    if action == "remove_agent":
        if "name" not in values:
            raise requests.RequestError("remove_agent needs name (string): the agent's name")
        _require_agent(simulation, values["name"])
        return simulation.remove_agent(values["name"])
    if agent is None:
        msg = f"unknown agent edit {service!r}"
        raise requests.RequestError(msg)
    _require_agent(simulation, agent)
    if action == "cmd_vel":
        set_command(simulation, agent, (values.get("forward", 0), values.get("lateral", 0),
                                        values.get("turn", 0), values.get("jump", False)))
        return None
    arguments = _tool_arguments(values)
    if action == "dig":
        return simulation.dig(agent, **arguments)
    return simulation.place(agent, element=values.get("element"), **arguments)


# -- the node's side -------------------------------------------------------------------------
def odometry(state, previous_yaw: float, origin, voxel_size: float, step_period_s: float,
             frame_id: str, stamp: Time) -> Odometry:
    """nav_msgs/Odometry of an agent: ``<name>/base_link`` at the centre of the body's bottom
    face, x along yaw; the twist is the body's motion over the last step in that frame."""
    x, y, z = base_position(state, origin, voxel_size)
    yaw = state.yaw
    dx, dy, dz = (m * voxel_size / step_period_s for m in state.moved)
    c, s = math.cos(yaw), math.sin(yaw)
    turned = math.remainder(yaw - previous_yaw, math.tau)
    msg = Odometry(header=Header(stamp=stamp, frame_id=frame_id),
                   child_frame_id=base_frame(state.name))
    msg.pose.pose = Pose(position=Point(x=x, y=y, z=z),
                         orientation=Quaternion(z=math.sin(yaw / 2), w=math.cos(yaw / 2)))
    msg.twist.twist = Twist(linear=Vector3(x=c * dx + s * dy, y=-s * dx + c * dy, z=dz),
                            angular=Vector3(z=turned / step_period_s))
    return msg


def transform_of(odom: Odometry) -> TransformStamped:
    """The ``/tf`` transform of an odometry message: its frame to its child, at its pose."""
    p = odom.pose.pose.position
    return TransformStamped(header=odom.header, child_frame_id=odom.child_frame_id,
                            transform=Transform(translation=Vector3(x=p.x, y=p.y, z=p.z),
                                                rotation=odom.pose.pose.orientation))


def base_frame(name: str) -> str:
    return f"{name}/base_link"


#: libyaml's emitter where PyYAML has it: the same text as yaml.safe_dump's, about 3x faster
#: (a state goes out every step an agent moves or turns: 8 agents at 20 Hz are 160 a second).
_STATE_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def state_document(state, origin, voxel_size: float, step: int) -> str:
    """The YAML of ``~/agents/<n>/state``."""
    document = {"step": step, **state.as_dict(),
                "base_link": [round(v, 9) for v in base_position(state, origin, voxel_size)]}
    return yaml.dump(document, Dumper=_STATE_DUMPER, sort_keys=False)


@dataclass
class _Agent:
    """One agent's ROS entities and what the node last saw of it."""

    subscription: object
    services: list
    command: Command = STOP  # in force in the core
    latest: tuple[Command, float] | None = None  # the last good cmd_vel and its wall time
    bad_commands: OneWarning = field(default_factory=OneWarning)
    yaw: float = 0.0  # after the step before the last one (odometry's turn rate)
    odom_at: float = 0.0  # wall time of the last odometry
    state_shown: dict | None = None  # the state (as_dict) last published


class AgentPorts:
    """The agents' topics, services and edits on a node.

    ``node`` is the CellworldNode (its served world, outputs, config, logger, stamps);
    ``wrap(fn)`` makes a service callback of ``fn`` (the node's: an unexpected error is a
    refusal); ``moved(name, state)`` is called after a step for every agent (mounted cameras).
    """

    def __init__(self, node, wrap: Callable, moved: Callable | None = None) -> None:
        self.node = node
        self._wrap = wrap
        self._moved = moved or (lambda name, state: None)
        self.agents: dict[str, _Agent] = {}
        node.create_service(SetParametersAtomically, "~/spawn_agent",
                            wrap(self._refusing("spawn_agent", self._spawn)))
        node.create_service(SetParametersAtomically, "~/remove_agent",
                            wrap(self._refusing("remove_agent", self._remove)))
        node.create_timer(ODOM_PERIOD_S, self._odom_tick)
        self._tf = tf_message_type()
        if self._tf is not None:
            node.outputs.add(TF_KEY, self._tf, "/tf", TF_QOS)
        self.sync()

    # -- plumbing --------------------------------------------------------------------------
    @property
    def _served(self):
        return self.node.served

    def _refusing(self, service: str, fn):
        def handle(request, response):
            try:
                reason = fn(request.parameters)
            except (requests.RequestError, CellworldError) as exc:
                response.result = SetParametersResult(successful=False, reason=str(exc))
                return response
            response.result = SetParametersResult(successful=True, reason=reason)
            return response
        handle.__name__ = service
        return handle

    def _edit(self, service: str, request, change: Callable[[Simulation], object],
              outcome: Callable[[object], dict] = lambda result: {}):
        """Apply an agent edit and journal it on ``~/edits``: (its result, the outcome)."""
        done = self._served.apply(change)
        extra = outcome(done.result)
        event = ParameterEvent(
            stamp=messages.sim_time(done.step, self.node.config.step_period_s), node=service,
            new_parameters=list(request),
            changed_parameters=[messages.parameter(k, v) for k, v in
                                {"seq": done.seq, "step": done.step,
                                 "state_hash": done.state_hash, **extra}.items()])
        self.node.outputs.publish("edits", event)
        return done.result, done

    def _edit_request(self, service: str, parameters):
        values = parse(service, parameters)
        return self._edit(service, parameters,
                          lambda sim: apply_edit(sim, service, values),
                          lambda result: _tool_outcome(result))

    # -- services --------------------------------------------------------------------------
    def _spawn(self, parameters) -> str:
        state, done = self._edit_request("spawn_agent", parameters)
        self.sync()
        lo, hi = state.cells
        return (f"spawned {state.name!r} cells={_ijk(lo)}..{_ijk(hi)} yaw={state.yaw:.6f} "
                f"step={done.step} state_hash={done.state_hash}")

    def _remove(self, parameters) -> str:
        result, done = self._edit_request("remove_agent", parameters)
        self.sync()
        return f"{_summary(result)} step={done.step} state_hash={done.state_hash}"

    def _tool(self, name: str, action: str):
        service = f"agents/{name}/{action}"

        def handle(parameters) -> str:
            result, done = self._edit_request(service, parameters)
            self._publish_state(name, force=True)
            return f"{_summary(result)} step={done.step} state_hash={done.state_hash}"
        return self._refusing(service, handle)

    # -- the set of agents -----------------------------------------------------------------
    def sync(self) -> None:
        """Match the per-agent topics and services to the world's agents (after a spawn, a
        remove, a reset or a load). Each agent's command in force is read from the world; an
        agent that is new here has no cmd_vel yet, the others keep their latest (a spawn must
        not stop them; after a reset a controller still sending drives on at the next step)."""
        with self._served.lock:
            simulation = self._served.simulation
            names = simulation.agents()
            states = {name: simulation.agent(name) for name in names}
        for name in [n for n in self.agents if n not in states]:
            self._destroy(name)
        for name, state in states.items():
            if name not in self.agents:
                self._create(name)
            agent = self.agents[name]
            agent.command, agent.yaw = command_of(state), state.yaw
            agent.state_shown = None
            self._publish_state(name)
            self._publish_odom(name, state)

    def _create(self, name: str) -> None:
        node, base = self.node, f"~/agents/{name}"
        node.outputs.add(_key(name, "odom"), Odometry, f"{base}/odom", 10)
        node.outputs.add(_key(name, "state"), String, f"{base}/state", LATCHED)
        subscription = node.create_subscription(
            Twist, f"{base}/cmd_vel", lambda msg: self.command_received(name, msg), COMMANDS)
        services = [node.create_service(SetParametersAtomically, f"{base}/{action}",
                                        self._wrap(self._tool(name, action)))
                    for action in ("dig", "place")]
        self.agents[name] = _Agent(subscription, services)

    def _destroy(self, name: str) -> None:
        agent = self.agents.pop(name)
        self.node.destroy_subscription(agent.subscription)
        for service in agent.services:
            self.node.destroy_service(service)
        for what in ("odom", "state"):
            self.node.outputs.remove(_key(name, what))

    # -- commands --------------------------------------------------------------------------
    def command_received(self, name: str, msg: Twist) -> None:
        """A cmd_vel (from ROS or the live view): kept until the next step samples it; a bad
        one is ignored with one warning for a run of them."""
        agent = self.agents.get(name)
        if agent is None:
            return
        world = self._served.state
        try:
            command = command_from_twist(msg, world.voxel_size, self.node.config.step_period_s)
        except ValueError as exc:
            if agent.bad_commands.should_warn():
                self.node.get_logger().warning(
                    f"agent {name!r}: {exc} ignored (further bad commands are ignored "
                    f"silently until a good one)")
            return
        agent.bad_commands.good()
        agent.latest = (command, time.monotonic())

    def before_step(self) -> None:
        """Before a step: each agent's command as sampled now (its latest cmd_vel, or a stop
        once it is older than agent_cmd_timeout_s); a change is applied and journalled."""
        now, timeout = time.monotonic(), self.node.config.agent_cmd_timeout_s
        for name, agent in list(self.agents.items()):
            fresh = agent.latest is not None and now - agent.latest[1] <= timeout
            wanted = agent.latest[0] if fresh else STOP
            if wanted == agent.command:
                continue
            cause = "cmd_vel" if fresh else "timeout"
            service = f"agents/{name}/cmd_vel"
            self._edit(service, command_parameters(wanted),
                       lambda sim, w=wanted, n=name: set_command(sim, n, w),
                       lambda _: {"cause": cause})
            agent.command = wanted

    def after_step(self) -> None:
        """After a step: odometry of every agent that moved (or turned), its state when it
        changed, and ``moved`` for the mounted cameras."""
        with self._served.lock:
            simulation = self._served.simulation
            states = {name: simulation.agent(name) for name in self.agents
                      if name in simulation.agents()}
        now = time.monotonic()
        for name, state in states.items():
            agent = self.agents[name]
            if (any(state.moved) or state.yaw != agent.yaw
                    or now - agent.odom_at >= ODOM_PERIOD_S):
                self._publish_odom(name, state)
            self._publish_state(name, state=state)
            self._moved(name, state)

    # -- outputs ---------------------------------------------------------------------------
    def _publish_odom(self, name: str, state) -> None:
        agent = self.agents[name]
        world, config = self._served.state, self.node.config
        odom = odometry(state, agent.yaw, world.origin, world.voxel_size, config.step_period_s,
                        config.frame_id, messages.sim_time(world.step, config.step_period_s))
        self.node.outputs.publish(_key(name, "odom"), odom)
        if self._tf is not None:
            self.node.outputs.publish(TF_KEY, self._tf(transforms=[transform_of(odom)]))
        agent.yaw, agent.odom_at = state.yaw, time.monotonic()

    def _odom_tick(self) -> None:
        """At least 1 Hz of odometry, paused or not."""
        now = time.monotonic()
        stale = [n for n, a in self.agents.items() if now - a.odom_at >= ODOM_PERIOD_S * 0.9]
        if not stale:
            return
        with self._served.lock:
            states = {n: self._served.simulation.agent(n) for n in stale
                      if n in self._served.simulation.agents()}
        for name, state in states.items():
            self._publish_odom(name, state)

    def _publish_state(self, name: str, force: bool = False, state=None) -> None:
        agent = self.agents[name]
        with self._served.lock:
            world = self._served.state
            state = state or self._served.simulation.agent(name)
            step = world.step
        shown = state.as_dict()  # the step alone changing is no news
        if force or shown != agent.state_shown:
            self.node.outputs.publish(_key(name, "state"), String(
                data=state_document(state, world.origin, world.voxel_size, step)))
            agent.state_shown = shown

    # -- reports ---------------------------------------------------------------------------
    def diagnostics(self) -> dict[str, object]:
        """``/diagnostics`` values: the agents and what each carries."""
        with self._served.lock:
            simulation = self._served.simulation
            states = [simulation.agent(n) for n in simulation.agents()]
        values: dict[str, object] = {"agents": ", ".join(s.name for s in states)}
        for s in states:
            lo, hi = s.cells
            values[f"agent.{s.name}.cells"] = f"{_ijk(lo)}..{_ijk(hi)}"
            values[f"agent.{s.name}.carried"] = sum(s.carried.values())
            for element, count in sorted(s.carried.items()):
                values[f"agent.{s.name}.carried.{element}"] = count
        return values


def _key(name: str, what: str) -> str:
    return f"agent.{name}.{what}"


def _ijk(cell) -> str:
    return ",".join(str(int(v)) for v in cell)


def _summary(result) -> str:
    text = result.summary()
    for extra in ("returned", "lost"):
        value = getattr(result, extra, 0)
        if value and f"{extra}=" not in text:
            text += f" {extra}={value}"
    return text


def _tool_outcome(result) -> dict:
    """The counts of a ToolResult for an edit's ``changed_parameters``."""
    if result is None or not hasattr(result, "summary") or not hasattr(result, "dug"):
        return {}
    return {"dug": result.dug, "placed": result.placed, "carried": result.carried,
            "returned": result.returned, "lost": result.lost}

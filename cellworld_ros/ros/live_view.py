"""The live view: the node served over the Foxglove WebSocket protocol (foxglove-sdk).

Named as foxglove_bridge names things, so that Foxglove treats the node as it treats a ROS 2
robot: a channel per published topic under its ROS name, carrying the node's own messages
(``ros2msg`` schema, ``cdr`` encoding); the node's services under their full names; its
parameters as ``/cellworld.<name>``; client publishing only on the topics the node listens to
for it (``/clicked_point`` and the cameras' ``set_pose``). Besides: the world as a
``foxglove.VoxelGrid`` (``/cellworld/voxel_grid``), the camera frames and the agents'
``<n>/base_link`` (from their odometry) as ``foxglove.FrameTransforms``
(``/cellworld/camera_frames``), and server time (simulation time, at most 30 Hz).

Costs: a channel does nothing while no client subscribes (``has_sinks``); each client has a
backlog of :data:`BACKLOG` messages, and a slow client loses the oldest, never the node's pace
or memory; what it lost of a latched topic it gets again once the topic is quiet
(:data:`RESEND_QUIET_S`), so that a paused world still reaches it. Threading: every SDK
callback is handed to the node's executor (:class:`ExecutorBridge`); nothing runs against the
world on the SDK's threads.
"""

from __future__ import annotations

import json
import re
from collections import deque
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import foxglove
from foxglove import (MessageSchema, Parameter as FoxParameter, ParameterType as FoxType,
                      Schema, Service, ServiceSchema, StatusLevel)
from foxglove.channels import FrameTransformsChannel, VoxelGridChannel
from foxglove.messages import (FrameTransform, FrameTransforms, PackedElementField,
                               PackedElementFieldNumericType, Pose, Quaternion, Timestamp,
                               Vector3, VoxelGrid)
from foxglove.websocket import Capability, ServerListener
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

from ..core import World
from ..render import voxel_grid
from . import priority
from .executor_bridge import ExecutorBridge, ExecutorClosed
from .live_messages import from_json, ros2msg_schema, stamp_ns, type_name
from .serialized import as_bytes, is_serialized
from .outputs import Outputs
from .served_world import ServedWorld

#: Messages queued per client before the oldest is dropped.
BACKLOG = 4
#: A new subscriber's latched messages go out one per this period: a client subscribing to
#: every channel at once would otherwise get more of them at once than its backlog holds.
LATCHED_PERIOD_S = 0.02
#: A latched state topic (depth 1: the world, the world info, a camera's images, ...) sends its
#: last message to its subscribers again this many seconds after it went out, while neither
#: the world nor the topic has changed since: the SDK drops a slow client's oldest message when
#: its backlog is full, and a paused world would never send the lost one again. A new message
#: or a new subscriber starts the count again; a stepping world repeats nothing, and neither
#: does ``~/edits`` (a history, not a state: a repeat would read as another edit).
RESEND_QUIET_S = (1.0, 3.0, 7.0)
#: How often quiet channels are looked at.
RESEND_CHECK_S = 0.25
#: Server time goes out at most this often.
TIME_RATE_HZ = 30.0
#: How long an SDK callback waits for the executor (a service call, a parameter request).
REPLY_TIMEOUT_S = 30.0
VOXEL_TOPIC = "~/voxel_grid"
FRAMES_TOPIC = "~/camera_frames"
#: Topics not mirrored as channels: /clock becomes server time; the rest are ROS plumbing.
NOT_MIRRORED = ("/clock", "/rosout", "/parameter_events")
#: The services every rclpy node has; its parameters are Foxglove parameters instead.
PARAMETER_SERVICES = ("describe_parameters", "get_parameter_types", "get_parameters",
                      "list_parameters", "set_parameters", "set_parameters_atomically",
                      "get_type_description")
CAMERA_POSE = re.compile(r"/camera/(?P<name>[^/]+)/pose$")
#: An agent's odometry: its frame <n>/base_link goes on the FrameTransforms channel too.
AGENT_ODOM = re.compile(r"/agents/(?P<name>[^/]+)/odom$")


def _accepts_client_messages(topic: str) -> bool:
    # an agent's cmd_vel: Foxglove's Teleop panel drives it (config/foxglove_layout.json)
    return (topic == "/clicked_point" or topic.endswith("/set_pose")
            or topic.endswith("/cmd_vel"))


@dataclass
class Resends:
    """When a channel's last message goes out again (see RESEND_QUIET_S): ``restart`` when it
    goes out (or gets a subscriber), ``due`` on each look; ``version`` is the world's."""

    since: float = 0.0
    version: int | None = None
    done: int = len(RESEND_QUIET_S)  # nothing sent yet: nothing to repeat

    def restart(self, now: float, version: int | None) -> None:
        self.since, self.version, self.done = now, version, 0

    def due(self, now: float, version: int | None) -> bool:
        """Whether to send again now (then counted as sent)."""
        if (self.done >= len(RESEND_QUIET_S) or version != self.version
                or now - self.since < RESEND_QUIET_S[self.done]):
            return False
        self.done += 1
        return True


@dataclass
class _Mirror:
    """A publisher of the node and its channel."""

    channel: foxglove.Channel
    msg_type: Any
    latched: bool
    resent: bool  # a state topic (latched, depth 1): see RESEND_QUIET_S
    # a latched publisher's last message and its bytes (serialized once, for every client it
    # goes to), for a late subscriber; one tuple, replaced whole, so that it is read whole
    last: tuple[Any, bytes | None] | None = None


@dataclass
class _ClientChannel:
    topic: str
    encoding: str
    subscription: Any
    warned: bool = field(default=False)


class _Listener(ServerListener):
    """SDK callbacks: each hands its work to the node's executor."""

    def __init__(self, view: LiveView) -> None:
        self.view = view

    def on_subscribe(self, client, channel) -> None:
        self.view.bridge.run(lambda: self.view._subscribed(channel.id, client.id))

    def on_client_advertise(self, client, channel) -> None:
        topic, encoding = channel.topic, channel.encoding
        self.view.bridge.run(lambda: self.view._client_advertised(client.id, channel.id, topic,
                                                                   encoding))

    def on_client_unadvertise(self, client, client_channel_id: int) -> None:
        self.view.bridge.run(lambda: self.view._inputs.pop((client.id, client_channel_id), None))

    def on_message_data(self, client, client_channel_id: int, data: bytes) -> None:
        self.view.bridge.run(lambda: self.view._deliver(client.id, client_channel_id, data))

    def on_get_parameters(self, client, param_names, request_id=None):
        return self.view._on_executor(lambda: self.view._get_parameters(param_names), [])

    def on_set_parameters(self, client, parameters, request_id=None):
        return self.view._on_executor(lambda: self.view._set_parameters(parameters), [])


class LiveView:
    """The Foxglove WebSocket server of one node. Build it with :meth:`start`."""

    def __init__(self, node: Node, server_factory: Callable[[_Listener], Any],
                 world: ServedWorld | None = None, frame_id: str = "world",
                 step_period_s: float = 0.05,
                 background: Callable[[Callable[[], None]], None] | None = None) -> None:
        self.node = node
        # The live view's timers (wake-up, time flush, latched sends, resends) keep wall time,
        # not the world's: on a steady clock of their own. That also keeps the node's clock
        # under the 8 timers beyond which rclpy's events executor warns at every start.
        self.clock = Clock(clock_type=ClockType.STEADY_TIME)
        self.bridge = ExecutorBridge(node, self.clock)
        self.context = foxglove.Context()
        self._prefix = node.get_fully_qualified_name() + "."
        self._mirrors: dict[int, _Mirror] = {}  # by channel id
        self._by_topic: dict[str, _Mirror] = {}
        # two publishing threads may meet a new topic; a latched message and its bytes
        self._lock = threading.Lock()
        self._points_topic = node.resolve_topic_name("~/points")
        self._inputs: dict[tuple[int, int], _ClientChannel] = {}
        self._services: set[str] = set()
        self._world = world
        # where a late subscriber's voxel grid is built (the node's view thread), not to hold
        # up the executor; here where there is none
        self._background = background or (lambda job: job())
        self._frame_id = frame_id
        self._step_period_s = step_period_s
        self._time_pending: int | None = None
        self._time_last: int | None = None
        self._time_sent_at = 0.0
        self._frames: dict[str, FrameTransform] = {}  # by child frame: cameras', agents'
        self._frame_of: dict[str, str] = {}  # the child frame each pose topic moves
        self.voxels = VoxelGridChannel(node.resolve_topic_name(VOXEL_TOPIC), context=self.context)
        self.frames = FrameTransformsChannel(node.resolve_topic_name(FRAMES_TOPIC),
                                             context=self.context)
        self._special = {self.voxels.id(): self._send_voxels_to,
                         self.frames.id(): self._send_frames_to}
        # the channels of state topics (see RESEND_QUIET_S), by id, with their resends
        self._resends: dict[int, tuple[Any, Resends]] = {
            channel.id(): (channel, Resends()) for channel in (self.voxels, self.frames)}
        self.server = server_factory(_Listener(self))
        self._time_timer = node.create_timer(1.0 / TIME_RATE_HZ, self._flush_time,
                                             clock=self.clock)
        self._latched_due: deque[tuple[int, int | None]] = deque()  # (channel, client or all)
        self._latched_timer = node.create_timer(LATCHED_PERIOD_S, self._send_next_latched,
                                                clock=self.clock)
        self._latched_timer.cancel()
        self._time_timer.cancel()
        self._resend_timer = node.create_timer(RESEND_CHECK_S, self._resend_quiet,
                                               clock=self.clock)
        node.add_post_set_parameters_callback(self._parameters_changed)

    @classmethod
    def start(cls, node: Node, host: str, port: int, **kwargs) -> LiveView | None:
        """Serve at ``host:port``; None (and one error in the log) where the port is in use or
        the address cannot be bound; the node runs on without the live view."""
        if port == 0:
            return None

        def server(listener: _Listener):
            # the SDK's sending threads are a view of the world: nicer than stepping
            return priority.lower_threads_started_by(lambda: foxglove.start_server(
                name=node.get_fully_qualified_name(), host=host, port=port,
                capabilities=[Capability.ClientPublish, Capability.Parameters,
                              Capability.Services, Capability.Time],
                supported_encodings=["cdr", "json"], server_listener=listener,
                context=listener.view.context, message_backlog_size=BACKLOG))
        try:
            view = cls(node, server, **kwargs)
        except RuntimeError as exc:
            node.get_logger().error(
                f"live view off: cannot serve on {host}:{port} ({exc}); the port is probably in "
                f"use: set the parameter live_view_port to a free port (0 turns the live view "
                f"off). The node runs on without the live view.")
            return None
        node.get_logger().info(f"live view: Foxglove WebSocket at ws://{host}:{view.server.port}")
        return view

    @property
    def port(self) -> int:
        return self.server.port

    def close(self) -> None:
        """Stop serving; queued SDK work is refused (nothing waits forever)."""
        self.bridge.close()
        self.server.stop()

    # -- what the node publishes -------------------------------------------------------------
    def mirror_outputs(self, outputs: Outputs) -> None:
        """The one call: every topic the node publishes through ``outputs``, now and later
        (a camera added later is mirrored on its first message), goes out on a channel of the
        same name; ``/clock`` becomes server time."""
        for publisher in self.node.publishers:
            if publisher.topic_name not in NOT_MIRRORED:
                self._mirror(publisher.topic_name, publisher.msg_type)
        outputs.add_listener(self._published, self._audience, self._removed)

    def _audience(self, topic: str) -> int:
        """1 where a client subscribes to ``topic``'s channel (the node then renders for it)."""
        mirror = self._by_topic.get(topic)
        return int(mirror is not None and mirror.channel.has_sinks())

    def _mirror(self, topic: str, msg_type) -> _Mirror:
        """The channel of ``topic`` (created on first use). A latched topic keeps its last
        message for each new subscriber, as transient local QoS does for a late ROS one."""
        with self._lock:
            mirror = self._by_topic.get(topic)
            if mirror is not None:
                return mirror
            name = type_name(msg_type)
            channel = foxglove.Channel(
                topic, message_encoding="cdr", context=self.context,
                schema=Schema(name=name, encoding="ros2msg", data=ros2msg_schema(name).encode()))
            latched = [p.qos_profile.depth for p in self.node.publishers
                       if p.topic_name == topic
                       and p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL]
            mirror = self._mirrors[channel.id()] = self._by_topic[topic] = _Mirror(
                channel, msg_type, latched=bool(latched), resent=latched == [1])
            if mirror.resent:
                self._resends[channel.id()] = (channel, Resends())
            return mirror

    def _published(self, topic: str, msg_type, message) -> None:
        """Outputs' listener: runs on the publishing thread (the executor's or the view
        thread); serializes only for a channel with subscribers."""
        if topic == "/clock":
            self._clock(message)
            return
        if topic in NOT_MIRRORED:
            return
        mirror = self._mirror(topic, msg_type)
        data = None
        if mirror.channel.has_sinks():
            data = self._log(mirror, message)
        if mirror.latched:
            # kept once: a serialized message as the bytes already made of it
            with self._lock:
                mirror.last = (data if data is not None and is_serialized(message) else message,
                               data)
            self._restart_resends(mirror.channel.id())
        camera = CAMERA_POSE.search(topic) if msg_type is PoseStamped else None
        if camera:
            self._frame_moved(topic, f"{camera['name']}_optical_frame", message.header,
                              message.pose)
        elif msg_type is Odometry and AGENT_ODOM.search(topic):
            self._frame_moved(topic, message.child_frame_id, message.header, message.pose.pose)
        if topic == self._points_topic:
            self._publish_voxels()
            self._restart_resends(self.voxels.id())

    def _clock(self, msg) -> None:
        """Server time, at most TIME_RATE_HZ (the latest time is never lost)."""
        self._time_pending = stamp_ns(msg)
        if time.monotonic() - self._time_sent_at >= 1.0 / TIME_RATE_HZ:
            self._flush_time()
        elif self._time_timer.is_canceled():
            self._time_timer.reset()

    def _flush_time(self) -> None:
        self._time_timer.cancel()
        if self._time_pending is not None:
            self.server.broadcast_time(self._time_pending)
            self._time_last, self._time_pending = self._time_pending, None
            self._time_sent_at = time.monotonic()

    def _log(self, mirror: _Mirror, msg, sink_id: int | None = None,
             data: bytes | None = None) -> bytes:
        """Send ``msg`` (to every subscriber, or to ``sink_id``); its bytes, serialized here
        unless given (the SDK takes bytes: one copy, for every client)."""
        if data is None:
            data = as_bytes(msg) if is_serialized(msg) else serialize_message(msg)
        log_time = stamp_ns(msg, mirror.msg_type)
        mirror.channel.log(data, log_time=log_time if log_time is not None
                           else self._now_ns(), sink_id=sink_id)
        return data

    def _now_ns(self) -> int:
        """Simulation time now (wall time for a node without a world)."""
        if self._world is None:
            return time.time_ns()
        return int(round(self._world.state.step * self._step_period_s * 1e9))

    def _subscribed(self, channel_id: int, client_id: int) -> None:
        """A new subscriber: the channel's last message, in turn (see LATCHED_PERIOD_S), again
        while the channel stays quiet (RESEND_QUIET_S), and the time, which a paused world
        would not send again."""
        if self._time_pending is None and self._time_last is not None:
            # coalesced: the SDK drops a client whose control queue (BACKLOG) overflows
            self._time_pending = self._time_last
            if self._time_timer.is_canceled():
                self._time_timer.reset()
        self._queue_latched(channel_id, client_id)
        self._restart_resends(channel_id)

    def _queue_latched(self, channel_id: int, client_id: int | None) -> None:
        """Send the channel's last message in turn: one per LATCHED_PERIOD_S."""
        self._latched_due.append((channel_id, client_id))
        if self._latched_timer.is_canceled():
            self._latched_timer.reset()

    def _send_next_latched(self) -> None:
        if not self._latched_due:
            self._latched_timer.cancel()
            return
        self._send_latched(*self._latched_due.popleft())

    def _send_latched(self, channel_id: int, client_id: int | None) -> None:
        """The channel's last message to one client (None: to every subscriber)."""
        if channel_id in self._special:
            self._special[channel_id](client_id)
            return
        mirror = self._mirrors.get(channel_id)
        last = mirror.last if mirror is not None else None
        if last is not None:
            message, data = last
            data = self._log(mirror, message, sink_id=client_id, data=data)
            with self._lock:
                if mirror.last is last:  # not replaced meanwhile (on the view thread)
                    mirror.last = (message, data)

    def _world_version(self) -> int | None:
        return self._world.version if self._world is not None else None

    def _restart_resends(self, channel_id: int) -> None:
        if channel_id in self._resends:
            self._resends[channel_id][1].restart(time.monotonic(), self._world_version())

    def _resend_quiet(self) -> None:
        """Queue the last message of each state topic due to go out again (RESEND_QUIET_S)."""
        now, version = time.monotonic(), self._world_version()
        for channel_id, (channel, resends) in list(self._resends.items()):
            if channel.has_sinks() and resends.due(now, version):
                self._queue_latched(channel_id, None)

    # -- the world as a voxel grid, the camera frames ----------------------------------------
    def _publish_voxels(self, sink_id: int | None = None) -> None:
        """With each new cloud (on the thread that built it), the voxel grid, if wanted."""
        if self._world is None or not (sink_id is not None or self.voxels.has_sinks()):
            return
        with self._world.lock:
            world = self._world.state.copy()
        colors = self._world.table.colors
        self.voxels.log(voxel_grid_message(world, colors, self._frame_id, self._step_period_s),
                        log_time=int(round(world.step * self._step_period_s * 1e9)),
                        sink_id=sink_id)

    def _send_voxels_to(self, client_id: int | None) -> None:
        self._background(lambda: self._publish_voxels(sink_id=client_id))

    def _removed(self, topic: str) -> None:
        """Outputs' ``removed``: the node no longer publishes ``topic`` (a removed agent's
        odometry and state): its channel goes, and so does the frame it moved, so that no
        client that comes later is sent a frame of an agent that is gone."""
        with self._lock:
            mirror = self._by_topic.pop(topic, None)
            if mirror is not None:
                self._mirrors.pop(mirror.channel.id(), None)
                self._resends.pop(mirror.channel.id(), None)
            child = self._frame_of.pop(topic, None)
            if child is not None:
                self._frames.pop(child, None)
        if mirror is not None:
            mirror.channel.close()

    def _frame_moved(self, topic: str, child: str, header, pose) -> None:
        """A camera's optical frame or an agent's base_link (moved by ``topic``) moved to
        ``pose`` (a geometry_msgs Pose in ``header.frame_id``)."""
        self._frame_of[topic] = child
        p, q = pose.position, pose.orientation
        stamp = header.stamp
        self._frames[child] = FrameTransform(
            timestamp=Timestamp(sec=stamp.sec, nsec=stamp.nanosec),
            parent_frame_id=header.frame_id, child_frame_id=child,
            translation=Vector3(x=p.x, y=p.y, z=p.z),
            rotation=Quaternion(x=q.x, y=q.y, z=q.z, w=q.w))
        if self.frames.has_sinks():
            self.frames.log(FrameTransforms(transforms=[self._frames[child]]),
                            log_time=stamp.sec * 1_000_000_000 + stamp.nanosec)
        self._restart_resends(self.frames.id())

    def _send_frames_to(self, client_id: int | None) -> None:
        if self._frames:
            self.frames.log(FrameTransforms(transforms=list(self._frames.values())),
                            sink_id=client_id)

    # -- services ----------------------------------------------------------------------------
    def mirror_services(self) -> None:
        """Offer every service of the node (not the parameter services) under its full name."""
        services = []
        for service in self.node.services:
            name = self.node.resolve_service_name(service.srv_name)
            if name in self._services or name.rsplit("/", 1)[-1] in PARAMETER_SERVICES:
                continue
            self._services.add(name)
            srv = service.srv_type

            def schema(part):
                part_name = type_name(part)
                return MessageSchema(encoding="cdr", schema=Schema(
                    name=part_name, encoding="ros2msg", data=ros2msg_schema(part_name).encode()))
            services.append(Service(name, schema=ServiceSchema(
                type_name(srv), request=schema(srv.Request), response=schema(srv.Response)),
                handler=self._service_handler(name, service)))
        if services:
            self.server.add_services(services)

    def _service_handler(self, name: str, service) -> Callable:
        def handle(request) -> bytes:
            if request.encoding != "cdr":
                msg = f"{name} takes cdr requests, got {request.encoding!r}"
                raise ValueError(msg)
            payload = request.payload

            def call() -> bytes:
                ros_request = deserialize_message(payload, service.srv_type.Request)
                return serialize_message(service.callback(ros_request, service.srv_type.Response()))
            return self.bridge.call(call, REPLY_TIMEOUT_S)
        return handle

    # -- client publishing -------------------------------------------------------------------
    def _client_advertised(self, client_id: int, channel_id: int, topic: str,
                           encoding: str) -> None:
        inputs = {s.topic_name: s for s in self.node.subscriptions
                  if _accepts_client_messages(s.topic_name)}
        if topic not in inputs or encoding not in ("cdr", "json"):
            self._status(f"{topic} ({encoding}): clients may publish only on "
                         f"{', '.join(sorted(inputs))}, in cdr or json", StatusLevel.Warning)
            return
        self._inputs[(client_id, channel_id)] = _ClientChannel(topic, encoding, inputs[topic])

    def _deliver(self, client_id: int, channel_id: int, data: bytes) -> None:
        entry = self._inputs.get((client_id, channel_id))
        if entry is None:
            return  # refused at advertisement (the client was told then)
        msg_type = entry.subscription.msg_type
        try:
            if entry.encoding == "cdr":
                msg = deserialize_message(data, msg_type)
            else:
                msg = from_json(msg_type, json.loads(data))
        except Exception as exc:  # noqa: BLE001 - a client's bytes must not take the node down
            if not entry.warned:
                entry.warned = True
                self._status(f"{entry.topic}: cannot decode a {entry.encoding} "
                             f"{type_name(msg_type)} ({exc}); such messages are ignored",
                             StatusLevel.Warning)
            return
        entry.subscription.callback(msg)

    def _status(self, message: str, level) -> None:
        self.node.get_logger().warning(f"live view: {message}")
        self.server.publish_status(f"cellworld: {message}", level)

    # -- parameters --------------------------------------------------------------------------
    def _on_executor(self, fn, fallback):
        try:
            return self.bridge.call(fn, REPLY_TIMEOUT_S)
        except (ExecutorClosed, TimeoutError):
            return fallback

    def _get_parameters(self, names: list[str]) -> list[FoxParameter]:
        wanted = [n[len(self._prefix):] for n in names if n.startswith(self._prefix)]
        params = (self.node.get_parameters([n for n in wanted if self.node.has_parameter(n)])
                  if names else self.node.get_parameters_by_prefix("").values())
        return [_to_foxglove(self._prefix + p.name, p) for p in params
                if p.type_ != Parameter.Type.NOT_SET]

    def _set_parameters(self, changes: list[FoxParameter]) -> list[FoxParameter]:
        names = []
        for change in changes:
            name = change.name[len(self._prefix):] if change.name.startswith(self._prefix) else ""
            if not name or not self.node.has_parameter(name):
                self._status(f"no parameter {change.name!r}; the node's parameters are "
                             f"{self._prefix}<name>", StatusLevel.Warning)
                continue
            names.append(change.name)
            if self.node.describe_parameter(name).read_only:
                self._status(f"parameter {name} is read-only (it needs a restart)",
                             StatusLevel.Warning)
                continue
            try:
                value = _from_foxglove(change, self.node.get_parameter(name).type_)
                result = self.node.set_parameters([Parameter(name, value=value)])[0]
            except (TypeError, ValueError) as exc:
                self._status(f"parameter {name}: {exc}", StatusLevel.Warning)
                continue
            if not result.successful:
                self._status(f"parameter {name} refused: {result.reason}", StatusLevel.Warning)
        return self._get_parameters(names) if names else []

    def _parameters_changed(self, params) -> None:
        self.server.publish_parameter_values([_to_foxglove(self._prefix + p.name, p)
                                              for p in params])


def _to_foxglove(name: str, p: Parameter) -> FoxParameter:
    t = p.type_
    if t == Parameter.Type.DOUBLE:
        return FoxParameter(name, value=float(p.value), type=FoxType.Float64)
    if t == Parameter.Type.DOUBLE_ARRAY:
        return FoxParameter(name, value=[float(v) for v in p.value], type=FoxType.Float64Array)
    if t == Parameter.Type.BYTE_ARRAY:
        return FoxParameter(name, value=bytes(p.value), type=FoxType.ByteArray)
    value = list(p.value) if t in (Parameter.Type.INTEGER_ARRAY, Parameter.Type.BOOL_ARRAY,
                                   Parameter.Type.STRING_ARRAY) else p.value
    return FoxParameter(name, value=value)


def _from_foxglove(change: FoxParameter, declared: Parameter.Type):
    """The value of a client's parameter, as the declared type (a whole number sent for a
    double is a double)."""
    value = change.get_value()
    if declared == Parameter.Type.DOUBLE and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if declared == Parameter.Type.DOUBLE_ARRAY and isinstance(value, list):
        return [float(v) for v in value]
    if Parameter.Type.from_parameter_value(value) != declared:
        msg = f"expected a {declared.name.lower()}, got {value!r}"
        raise TypeError(msg)
    return value


def voxel_grid_message(world: World, colors, frame_id: str, step_period_s: float) -> VoxelGrid:
    """The world as a foxglove.VoxelGrid: RGBA cells, vacuum transparent, origin at the world's
    corner."""
    nx, ny, _ = world.shape
    size = float(world.voxel_size)
    ox, oy, oz = (float(v) for v in world.origin)
    nanoseconds = int(round(world.step * step_period_s * 1e9))
    uint8 = PackedElementFieldNumericType.Uint8
    return VoxelGrid(
        timestamp=Timestamp(sec=nanoseconds // 1_000_000_000, nsec=nanoseconds % 1_000_000_000),
        frame_id=frame_id,
        pose=Pose(position=Vector3(x=ox, y=oy, z=oz), orientation=Quaternion(x=0, y=0, z=0, w=1)),
        row_count=ny, column_count=nx, cell_size=Vector3(x=size, y=size, z=size),
        slice_stride=nx * ny * voxel_grid.CELL_STRIDE, row_stride=nx * voxel_grid.CELL_STRIDE,
        cell_stride=voxel_grid.CELL_STRIDE,
        fields=[PackedElementField(name=n, offset=o, type=uint8) for n, o in voxel_grid.FIELDS],
        data=voxel_grid.voxel_bytes(world.grid, colors))


def serve(node: Node, config, world: ServedWorld, outputs: Outputs,
          background: Callable[[Callable[[], None]], None] | None = None) -> LiveView | None:
    """The node's live view at ``config.live_view_host:live_view_port``, with everything the
    node publishes through ``outputs`` and every service of the node mirrored (None where it is
    off or cannot start); ``background`` runs a job on the node's view thread."""
    view = LiveView.start(node, config.live_view_host, config.live_view_port, world=world,
                          frame_id=config.frame_id, step_period_s=config.step_period_s,
                          background=background)
    if view is not None:
        view.mirror_outputs(outputs)
        view.mirror_services()
    return view

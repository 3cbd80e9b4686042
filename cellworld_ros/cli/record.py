"""``record -o BAG [TOPIC ...]``: the node's topics into a standard rosbag2 bag.

By default every topic the node publishes (``/clock`` and ``/diagnostics`` among them, and any
topic it starts publishing while the recorder runs, as rosbag2 discovers topics). Messages
are taken serialized (rclpy ``raw=True``) and written as they are; each is stamped with its
publisher's send time, so topics keep the order the node published them in. The bag is finished
cleanly on Ctrl-C and on SIGTERM; a bad topic or an unwritable path fails before anything is
made.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from .errors import CliError
from .node_client import NodeClient, node_options, where_looked
from .stopping import sleep_unless

#: Topics every node has; not the node's own, so not recorded by default.
STANDARD_TOPICS = ("/parameter_events", "/rosout")
PROGRESS_PERIOD_S = 0.5
PIPED_PERIOD_S = 5.0
#: The node's topic list must stand still this long before recording starts.
SETTLE_S = 0.5
#: How often the node's topics are listed again while recording (a topic may start later).
DISCOVERY_PERIOD_S = 1.0


def register(commands) -> None:
    record = commands.add_parser(
        "record", parents=[node_options()], help="record the node's topics into a bag",
        description="Record the node's topics (default: every topic it publishes) into a "
        "rosbag2 bag (metadata version 9, as Jazzy writes it), until Ctrl-C or SIGTERM.")
    record.add_argument("-o", "--output", required=True, type=Path, metavar="BAG",
                        help="the bag folder to create (must not exist)")
    record.add_argument("topics", nargs="*", metavar="TOPIC",
                        help="topics to record (full names, or ~/name for the node's own); "
                        "default: every topic of the node")
    record.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap",
                        help="storage plugin (default mcap)")
    record.add_argument("--compression", choices=("none", "zstd"), default="none",
                        help="zstd: compressed MCAP chunks")
    record.add_argument("--duration", type=float, default=0.0, metavar="S",
                        help="stop after S seconds (default: until Ctrl-C or SIGTERM)")
    record.add_argument("--quiet", action="store_true", help="no progress line")
    record.set_defaults(run=_run)


@dataclass(frozen=True)
class Plan:
    """One topic to record: its type and the QoS of the subscription and of the metadata."""

    topic: str
    msgtype: str
    qos: object  # qos.TopicQos
    offered: int  # number of publishers


def _resolve(node: NodeClient, topic: str) -> str:
    if topic.startswith("~/"):
        return node.name(topic[2:])
    return topic if topic.startswith("/") else "/" + topic


def _node_topics(node: NodeClient) -> list[str]:
    namespace, _, base = node.node_name.rpartition("/")
    found = node.ros.get_publisher_names_and_types_by_node(base, namespace or "/")
    return sorted(name for name, _ in found if name not in STANDARD_TOPICS)


def plan_topics(node: NodeClient, wanted: list[str]) -> list[Plan]:
    """The topics with their publishers' types and QoS, waiting up to the timeout for them
    (for the node's own topics, until its list has stopped growing for SETTLE_S)."""
    deadline = time.monotonic() + node.timeout
    seen, settled_at = None, 0.0
    while True:
        names = [_resolve(node, t) for t in wanted] if wanted else _node_topics_or_none(node) or []
        infos = {name: node.ros.get_publishers_info_by_topic(name) for name in names}
        missing = [name for name, found in infos.items() if not found]
        if names and not missing:
            if wanted or names == seen and time.monotonic() - settled_at >= SETTLE_S:
                break
            if names != seen:
                seen, settled_at = names, time.monotonic()
        elif time.monotonic() > deadline:
            if not names:
                raise node.unreachable("its topic list")
            published = _node_topics_or_none(node)
            if published is None:
                raise node.unreachable(f"topic {', '.join(missing)}")
            raise CliError(f"no publisher of {', '.join(missing)} after {node.timeout:g} s "
                           f"(looked in {where_looked()}); check the name (the node publishes "
                           f"{', '.join(published) or 'nothing'})")
        time.sleep(0.1)
    return [plan_of(node, name, publishers) for name, publishers in infos.items()]


def plan_of(node: NodeClient, name: str, publishers) -> Plan:
    """How to record ``name``, from its publishers' endpoint infos."""
    from . import qos
    types = sorted({p.topic_type for p in publishers})
    if len(types) != 1:
        raise CliError(f"topic {name} is published with several types: {', '.join(types)}")
    depth = qos.documented_depth(name, node.node_name) or qos.UNDOCUMENTED_DEPTH
    return Plan(name, types[0], qos.from_offers([p.qos_profile for p in publishers], depth),
                len(publishers))


def _node_topics_or_none(node: NodeClient) -> list[str] | None:
    """The node's topics, or None where the node is not discovered."""
    try:
        return _node_topics(node)
    except Exception:  # noqa: BLE001 - rclpy raises NodeNameNonExistentError
        return None


class Recorder:
    """Raw subscriptions of the planned topics, each message written to the bag at once."""

    def __init__(self, node: NodeClient, bag, stop: threading.Event) -> None:
        self.node = node
        self.bag = bag
        self.lock = threading.Lock()
        self.stop = stop
        self.error: Exception | None = None
        self.started = time.monotonic()
        self.topics: set[str] = set()

    def add(self, plan: Plan) -> None:
        """Record one more topic (also while recording: a topic the node starts later)."""
        from . import bagio
        offered = bagio.qos_profile(plan.qos.reliable, plan.qos.transient_local, plan.qos.depth)
        with self.lock:
            self.bag.add_topic(plan.topic, plan.msgtype, [offered] * plan.offered)
            self.topics.add(plan.topic)
        self.node.ros.create_subscription(message_class(plan.msgtype), plan.topic,
                                          self._writer_of(plan.topic), plan.qos.profile(),
                                          raw=True)

    def discover(self) -> list[str]:
        """Start recording the node's topics that appeared since; their names."""
        names = [n for n in _node_topics_or_none(self.node) or [] if n not in self.topics]
        added = []
        for name in names:
            publishers = self.node.ros.get_publishers_info_by_topic(name)
            if publishers:
                self.add(plan_of(self.node, name, publishers))
                added.append(name)
        return added

    def _writer_of(self, topic: str):
        def write(data: bytes, info: dict) -> None:
            stamp = info.get("source_timestamp") or time.time_ns()
            try:
                with self.lock:
                    self.bag.write(topic, int(stamp), data)
            except Exception as exc:  # noqa: BLE001 - ends the recording, reported by _run
                self.error = self.error or exc
                self.stop.set()
        return write

    def progress(self) -> str:
        with self.lock:
            count, size = sum(self.bag.counts.values()), self.bag.bytes
        elapsed = max(time.monotonic() - self.started, 1e-9)
        return (f"{count} messages, {size / 1e6:.1f} MB, {count / elapsed:.1f} msg/s, "
                f"{size / 1e6 / elapsed:.2f} MB/s, {elapsed:.0f} s")


def message_class(msgtype: str):
    """The Python class of ``pkg/msg/Name`` (rosidl_runtime_py is not in the wheels)."""
    import importlib
    package, kind, name = msgtype.split("/")
    try:
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ImportError, AttributeError):
        raise CliError(f"message type {msgtype} is not installed here") from None


def _run(args) -> int:
    from . import bagio
    bagio.check_new_bag(args.output)
    stop = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        with NodeClient(args) as node:
            plans = plan_topics(node, args.topics)
            bag = bagio.BagWriter(args.output, args.storage, args.compression)
            try:
                recorder = Recorder(node, bag, stop)
                for plan in plans:
                    recorder.add(plan)
            except BaseException:
                bag.abort()
                raise
            print(f"recording {len(plans)} topics into {args.output}: "
                  f"{', '.join(p.topic for p in plans)}", file=sys.stderr, flush=True)
            try:
                _wait(stop, recorder, args)
            except KeyboardInterrupt:
                pass
            finally:  # whatever ends the recording, the bag is finished
                node.client.stop_spinning()
                with recorder.lock:
                    bag.close()
            line = recorder.progress()
            if recorder.error is not None:
                raise CliError(f"writing {args.output} failed: {recorder.error!r} (the bag is "
                               f"closed with what was written before: {line})")
    finally:
        signal.signal(signal.SIGTERM, previous)
    print(f"wrote {args.output}: {line}")
    return 0


def _wait(stop: threading.Event, recorder: Recorder, args) -> None:
    """Until SIGTERM (``stop``), Ctrl-C (KeyboardInterrupt) or the duration; the progress line
    on stderr, redrawn in place on a terminal, one line every PIPED_PERIOD_S when piped."""
    end = time.monotonic() + args.duration if args.duration > 0 else None
    tty = sys.stderr.isatty()
    shown = discovered = time.monotonic()
    while not stop.is_set() and (end is None or time.monotonic() < end):
        sleep_unless(stop, PROGRESS_PERIOD_S)
        if not args.topics and time.monotonic() - discovered >= DISCOVERY_PERIOD_S:
            discovered = time.monotonic()
            for name in recorder.discover():
                sys.stderr.write(("\r\x1b[K" if tty else "") + f"recording new topic {name}\n")
        if args.quiet:
            continue
        if tty:
            sys.stderr.write(f"\r\x1b[K{recorder.progress()}")
        elif time.monotonic() - shown >= PIPED_PERIOD_S:
            sys.stderr.write(recorder.progress() + "\n")
            shown = time.monotonic()
        sys.stderr.flush()
    if tty and not args.quiet:
        sys.stderr.write("\n")

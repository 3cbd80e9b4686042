"""``play BAG [--rate R] [--topics ...]``: republish a bag's messages as they were recorded.

Each topic gets a publisher with the QoS its publishers offered (latched topics stay latched
for late subscribers while ``play`` runs), and messages go out serialized, as recorded, at the
recorded pace (times ``--rate``). Messages the recorder received from the latched history at
its start (stamped before the recording began) are published at once, then the live part is
paced.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from pathlib import Path

from .errors import CliError
from .stopping import sleep_unless

def register(commands) -> None:
    play = commands.add_parser(
        "play", help="republish a bag at its recorded pace",
        description="Republish BAG's messages with their recorded QoS at the recorded pace, so "
        "RViz, Foxglove or an agent sees the recorded run live.")
    play.add_argument("bag", type=Path, metavar="BAG")
    play.add_argument("--rate", type=float, default=1.0, metavar="R",
                      help="pace factor (2: twice as fast; default 1)")
    play.add_argument("--topics", nargs="+", metavar="TOPIC", help="only these topics")
    play.add_argument("--delay", type=float, default=1.0, metavar="S",
                      help="seconds between creating the publishers and the first message, for "
                      "subscribers to discover them (default 1)")
    play.add_argument("--hold", action="store_true",
                      help="after the last message keep the latched topics up until Ctrl-C")
    play.set_defaults(run=_run)


def _profile(qos: list[dict]):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    first = qos[0] if qos else {}
    best_effort = any(p.get("reliability") == "best_effort" for p in qos)
    latched = bool(qos) and all(p.get("durability") == "transient_local" for p in qos)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(first.get("depth") or 0) or 10,
                      reliability=ReliabilityPolicy.BEST_EFFORT if best_effort
                      else ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def _run(args) -> int:
    import yaml

    from . import bagio
    from .record import message_class
    from ..client import Client
    if not args.rate > 0:
        raise CliError(f"--rate must be positive, got {args.rate}", code=2)
    reader = bagio.open_bag(args.bag)
    topics = {t.name: t for t in bagio.topics(args.bag)}
    wanted = args.topics or sorted(topics)
    unknown = [t for t in wanted if t not in topics]
    if unknown:
        reader.close()
        raise CliError(f"not in {args.bag}: {', '.join(unknown)} (it holds "
                       f"{', '.join(sorted(topics))})")
    meta = yaml.safe_load((args.bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    started = int((meta.get("custom_data") or {}).get(bagio.RECORDING_STARTED, 0))
    stop = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    client = Client("cellworld_play", signal_handlers=False)
    played = 0
    try:
        publishers = {name: client.node.create_publisher(
            message_class(topics[name].msgtype), name, _profile(topics[name].qos))
            for name in wanted}
        sleep_unless(stop, args.delay)
        wall0 = bag0 = None
        for topic, _, stamp, data in bagio.messages(reader, wanted):
            if stop.is_set():
                break
            paced = max(stamp, started)
            if wall0 is None:
                wall0, bag0 = time.monotonic(), paced
            wait = wall0 + (paced - bag0) / 1e9 / args.rate - time.monotonic()
            if wait > 0 and sleep_unless(stop, wait):
                break
            publishers[topic].publish(data)
            played += 1
        print(f"played {played} messages on {len(wanted)} topics", flush=True)
        if args.hold and not stop.is_set():
            print("holding the latched topics; Ctrl-C to end", file=sys.stderr, flush=True)
            sleep_unless(stop)
        else:
            sleep_unless(stop, 1.0)  # reliable messages in flight reach their subscribers
    except KeyboardInterrupt:
        print(f"played {played} messages on {len(wanted)} topics (interrupted)", flush=True)
    finally:
        signal.signal(signal.SIGTERM, previous)
        reader.close()
        client.close()
    return 0

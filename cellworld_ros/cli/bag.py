"""``bag info BAG``: what a bag holds, as ``ros2 bag info`` shows it, plus its runs."""

from __future__ import annotations

from datetime import datetime, timezone
from pathlib import Path

import yaml

from .errors import CliError


def register(commands) -> None:
    bag = commands.add_parser("bag", help="look at a bag (bag info BAG)",
                              description="Look at a recorded bag.")
    verbs = bag.add_subparsers(dest="verb", metavar="VERB", required=True)
    info = verbs.add_parser("info", help="topics, types, counts, QoS, duration, size, runs",
                            description="Topics, types, counts, QoS, duration, size and runs of "
                            "BAG (as 'ros2 bag info').")
    info.add_argument("bag", type=Path, metavar="BAG")
    info.set_defaults(run=_info)


def _time(ns: int) -> str:
    moment = datetime.fromtimestamp(ns / 1e9, tz=timezone.utc)
    return f"{moment:%Y-%m-%d %H:%M:%S.%f}"[:-3] + f" UTC ({ns / 1e9:.3f})"


def _qos(profiles: list[dict]) -> str:
    if not profiles:
        return "none offered"
    p = profiles[0]
    text = f"{p['reliability']}, {p['durability']}, {p['history']} {p['depth']}"
    return text + (f" ({len(profiles)} publishers)" if len(profiles) > 1 else "")


def _size(path: Path) -> str:
    total = sum(f.stat().st_size for f in path.iterdir() if f.is_file())
    return f"{total / 2**20:.1f} MiB"


def _info(args) -> int:
    from . import bagio
    from .runs import read_runs
    path: Path = args.bag
    reader = bagio.open_bag(path)
    reader.close()
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    topics = bagio.topics(path)
    start = int(meta["starting_time"]["nanoseconds_since_epoch"])
    duration = int(meta["duration"]["nanoseconds"])
    lines = [
        ("Files", ", ".join(meta["relative_file_paths"])),
        ("Bag size", _size(path)),
        ("Storage id", meta["storage_identifier"]
         + (f" ({meta['compression_format']} compressed)" if meta.get("compression_format")
            else "")),
        ("ROS distro", f"{meta.get('ros_distro', '?')} (metadata version {meta['version']})"),
        ("Duration", f"{duration / 1e9:.3f} s"),
        ("Start", _time(start)),
        ("End", _time(start + duration)),
        ("Messages", str(meta["message_count"])),
    ]
    for key, text in lines:
        print(f"{key + ':':<20}{text}")
    width = max((len(t.name) for t in topics), default=0)
    print(f"{'Topics:':<20}{len(topics)}")
    for t in sorted(topics, key=lambda t: t.name):
        print(f"  {t.name:<{width}}  {t.msgtype}  count {t.count}  QoS {_qos(t.qos)}")
    try:
        bag = read_runs(path)
    except CliError as exc:
        print(f"{'Runs:':<20}none ({exc})")
        return 0
    print(f"{'Runs:':<20}{len(bag.runs)}")
    for run in bag.runs:
        seqs = [e.seq for e in run.edits]
        span = f" (seq {seqs[0]}-{seqs[-1]})" if seqs else ""
        steps = [s for s, _ in run.hashes] + [e.step for e in run.edits]
        last = f", last step {max(steps)}" if steps else ""
        print(f"  {run.describe()}: {len(run.edits)} edits{span}, {len(run.hashes)} recorded "
              f"hashes{last}")
    if bag.skipped_edits:
        print(f"  ({bag.skipped_edits} edits before the first ~/world_info)")
    return 0

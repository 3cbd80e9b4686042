"""``bench=record``: does ``cellworld record`` keep up with the node without dropping a message?

Drops are counted against the node's own publish counts: every ``/diagnostics`` message carries
``published.<topic>``, so between the first and the last ``/diagnostics`` the recorder wrote,
each topic's recorded messages (by their publish stamps) are compared with what the node says
it published. ``/clock`` is also checked step by step (one message per step, none missing).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

CELLWORLD = Path(sys.executable).parent / "cellworld"


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def record_for(bag: Path, seconds: float) -> dict:
    """Run the recorder for ``seconds``; its CPU share (of one core) and wall time."""
    proc = subprocess.Popen([str(CELLWORLD), "record", "-o", str(bag), "--quiet",
                             "--duration", str(seconds)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stderr.readline().startswith("recording"), proc.stderr.read()
    start, cpu, last = time.perf_counter(), 0.0, 0.0
    while proc.poll() is None:
        try:
            cpu = _cpu_seconds(proc.pid)
            last = time.perf_counter()
        except (OSError, IndexError):
            pass
        time.sleep(0.2)
    out, err = proc.communicate()
    assert proc.returncode == 0, err
    return {"cpu_share": cpu / max(last - start, 1e-9), "wall_s": time.perf_counter() - start}


def drops(bag: Path) -> dict:
    """Published (node's count) and recorded messages per topic between the first and the
    last recorded /diagnostics, the missing /clock steps, and the bytes recorded per second."""
    store = get_typestore(Stores.ROS2_JAZZY)
    stamps: dict[str, list[int]] = {}
    diagnostics: list[tuple[int, dict]] = []
    clock_steps, period, sizes = [], None, []
    with Reader(bag) as reader:
        for connection, stamp, data in reader.messages():
            stamps.setdefault(connection.topic, []).append(stamp)
            sizes.append((stamp, len(data)))
            if connection.topic == "/diagnostics":
                message = store.deserialize_cdr(data, connection.msgtype)
                values = {kv.key: kv.value for kv in message.status[0].values}
                diagnostics.append((stamp, values))
            elif connection.topic == "/clock":
                clock = store.deserialize_cdr(data, connection.msgtype).clock
                clock_steps.append((stamp, clock.sec * 10**9 + clock.nanosec))
            elif connection.topic.endswith("/world_info") and period is None:
                import yaml
                period = yaml.safe_load(store.deserialize_cdr(data, connection.msgtype).data)[
                    "step_period_s"]
    (t0, first), (t1, last) = diagnostics[1], diagnostics[-1]  # [0] may be a late one
    topics = {}
    for key in first:
        if key.startswith("published."):
            topic = key.split(".", 1)[1]
            published = int(last[key]) - int(first[key])
            recorded = sum(t0 < s <= t1 for s in stamps.get(topic, []))
            topics[topic] = {"published": published, "recorded": recorded}
    steps = sorted({round(ns / (period * 1e9)) for s, ns in clock_steps if t0 < s <= t1})
    missing = (steps[-1] - steps[0] + 1) - len(steps) if steps else 0
    seconds = (t1 - t0) / 1e9
    in_window = sum(n for s, n in sizes if t0 < s <= t1)
    return {"topics": topics, "clock_steps_missing": missing, "window_s": seconds,
            "mb_per_s": in_window / 1e6 / max(seconds, 1e-9)}


def _dropped(figures: dict) -> int:
    return sum(max(0, t["published"] - t["recorded"]) for t in figures["topics"].values())


def record_rows(quick: bool, record) -> list[dict]:
    """The two rows: the island at default rates, and a 1 M-voxel world at rising cloud rates."""
    from ..client import ROOT, NodeProcess
    rows = []
    seconds = 15.0 if quick else 60.0
    with tempfile.TemporaryDirectory() as folder:
        print(f"[bench] recorder: island at default rates for {seconds:.0f} s", file=sys.stderr)
        with NodeProcess(params_file=ROOT / "config" / "cellworld.yaml"):
            time.sleep(2.0)
            run = record_for(Path(folder) / "island", seconds)
        figures = drops(Path(folder) / "island")
        rows.append(record(
            "record", 128, "island_default_rates", 2, dropped=_dropped(figures),
            clock_steps_missing=figures["clock_steps_missing"],
            cpu_share=round(run["cpu_share"], 3), mb_per_s=round(figures["mb_per_s"], 2),
            published={t: v["published"] for t, v in figures["topics"].items()},
            recorded={t: v["recorded"] for t, v in figures["topics"].items()},
            what=f"cellworld record, every topic, {figures['window_s']:.0f} s window; drops "
                 f"= node's publish count - recorded"))
        best, tried = None, []
        for rate in ((2.0, 5.0) if quick else (2.0, 3.0, 4.0, 5.0, 10.0)):
            print(f"[bench] recorder: 1M voxels, clouds at {rate} Hz", file=sys.stderr)
            bag = Path(folder) / f"million_{rate:g}"
            with NodeProcess({"scene": "empty_box", "world_size": [128, 128, 64],
                              "max_edit_cells": 2_000_000, "points_rate_hz": rate, "points_mode": "all",
                              "markers_rate_hz": 0.0}):
                from ..client import Client
                with Client("bench_record_fill") as client:
                    reply = client.edit("/cellworld/spawn", box=[0, 0, 0, 12.8, 12.8, 6.4],
                                        element="stone")
                    assert reply.successful, reply.reason
                time.sleep(2.0)
                run = record_for(bag, 10.0 if quick else 15.0)
            figures = drops(bag)
            points = figures["topics"].get("/cellworld/points", {"published": 0, "recorded": 0})
            achieved = points["published"] / max(figures["window_s"], 1e-9)
            row = {"rate_hz": rate, "achieved_hz": round(achieved, 2), "dropped": _dropped(figures),
                   "mb_per_s": round(figures["mb_per_s"], 1),
                   "cpu_share": round(run["cpu_share"], 3),
                   "dropped_by_topic": {t: v["published"] - v["recorded"]
                                        for t, v in figures["topics"].items()
                                        if v["published"] != v["recorded"]}}
            print(f"[bench]   {row}", file=sys.stderr)
            tried.append(row)
            for leftover in bag.iterdir():
                leftover.unlink()
            if row["dropped"] and best is not None:
                break
            best = row
            if row["dropped"]:
                break
        rows.append(record(
            "record", 128, "million_voxels_cloud", 2, points_hz=best["achieved_hz"],
            configured_hz=best["rate_hz"], mb_per_s=best["mb_per_s"],
            cpu_share=best["cpu_share"], dropped=best["dropped"], tried=tried,
            what="highest ~/points rate of a 1,048,576-voxel world recorded without a drop "
                 "(20 MB clouds); dropped > 0: even the lowest rate tried dropped"))
    return rows

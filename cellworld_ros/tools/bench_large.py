"""Large worlds: cost follows activity, not size (the ``large`` benchmark group).

Times a settled island with a few active 16³ regions against the world's size (64³ to 512³)
and against the number of active regions (256³), draws both as ``docs/cost_vs_activity.png``,
and measures a 512³ node (``large_island``): resident memory with its cloud, and a warm start.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from ..core import Simulation, set_threads
from ..ros.paths import config_dir
from . import bench_scenes

#: Steps timed per figure (after the warm-up that teaches the settled-tile cache).
STEPS = 32
WARMUP = 160


def _ms_per_step(settled: Simulation, regions: int, table) -> float:
    sim = Simulation(settled.world.copy(), table)
    if regions:
        bench_scenes.add_storm_regions(sim, regions, table)
    for _ in range(WARMUP):
        bench_scenes.sand_stream(sim)
        sim.step()
    start = time.perf_counter()
    for _ in range(STEPS):
        bench_scenes.sand_stream(sim)
        sim.step()
    return 1e3 * (time.perf_counter() - start) / STEPS


def large_rows(quick: bool, table, record, progress, plot_path: Path | None) -> list[dict]:
    sizes = [64, 128] if quick else [64, 128, 256, 512]
    island = config_dir() / "scenes" / "island.yaml"
    settled = {}
    for size in sizes:
        progress(f"large: settling the rest scene at {size}^3")
        settled[size] = bench_scenes.rest(size, table, island)
    set_threads(2)
    rows, by_size, by_regions = [], [], []
    for size in sizes:
        ms = _ms_per_step(settled[size], 1, table)
        by_size.append((size, ms))
        progress(f"large: {size}^3, one active region: {ms:.3f} ms/step")
        rows.append(record("step", size, "rest_one_region", 2, ms=round(ms, 3),
                           steps_per_s=round(1e3 / ms, 1),
                           what="settled island, one 16^3 storm region and a sand stream"))
    probe = sizes[-2] if len(sizes) > 2 else sizes[-1]
    for regions in ([0, 1, 4] if quick else [0, 1, 2, 4, 8, 16]):
        ms = _ms_per_step(settled[probe], regions, table)
        by_regions.append((regions * 16**3, ms))
        progress(f"large: {probe}^3, {regions} active regions: {ms:.3f} ms/step")
    largest = sizes[-1]
    for threads in (1, 2):
        set_threads(threads)
        ms = _ms_per_step(settled[largest], 4, table)
        rows.append(record("step", largest, "local_storm", threads, steps_per_s=round(1e3 / ms, 1),
                           ms=round(ms, 3), what="rest with four 16^3 storm regions"))
    set_threads(2)
    rows.append(record("step", probe, "active_volume_sweep", 2,
                       ms_by_active_cells={str(cells): round(ms, 3) for cells, ms in by_regions},
                       what="ms per step against the active volume (16^3 storm regions)"))
    if plot_path is not None:
        _plot(by_size, by_regions, probe, plot_path)
        progress(f"large: wrote {plot_path}")
    if not quick:
        rows += _node_rows(record, progress)
    return rows


def _plot(by_size, by_regions, probe: int, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4), dpi=100)
    cells = [s**3 for s, _ in by_size]
    left.plot(cells, [ms for _, ms in by_size], "o-")
    left.set_xscale("log")
    left.set_xlabel("world size (cells)")
    left.set_xticks(cells, [f"{s}³" for s, _ in by_size])
    left.set_ylabel("ms per step (2 threads)")
    left.set_title("settled island, one active 16³ region")
    left.set_ylim(bottom=0)
    right.plot([c for c, _ in by_regions], [ms for _, ms in by_regions], "o-")
    right.set_xlabel("active cells (16³ storm regions)")
    right.set_ylabel("ms per step (2 threads)")
    right.set_title(f"{probe}³ settled island")
    right.set_ylim(bottom=0)
    fig.suptitle("The cost of a step follows the active volume, not the world's size")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _node_rows(record, progress) -> list[dict]:
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import PointCloud2

    from ..client import Client, NodeProcess
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    progress("large: a 512^3 node (large_island): warm start to the first ~/points, memory")
    with Client("cellworld_bench_large") as client:
        clouds = client.collect("/cellworld/points", PointCloud2, qos=QoSProfile(depth=1),
                                raw=True)
        start = time.perf_counter()
        with NodeProcess({"scene": "large_island"}, ready_timeout=300) as node:
            client.wait_for(clouds, timeout=300)
            ready_ms = 1e3 * (time.perf_counter() - start)
            time.sleep(10)  # a few clouds and steps
            status = Path(f"/proc/{node.proc.pid}/status").read_text()
            rss = {line.split(":")[0]: int(line.split()[1]) for line in status.splitlines()
                   if line.startswith(("VmRSS", "VmHWM"))}
            cloud_mb = len(clouds[-1]) / 2**20
    return [record("startup", 512, "warm", 2, ms=round(ready_ms),
                   what="node: process start to the first ~/points, large_island (512^3)"),
            record("memory", 512, "island", 2, mb=round(rss["VmHWM"] / 1024, 1),
                   rss_now_mb=round(rss["VmRSS"] / 1024, 1), cloud_mb=round(cloud_mb, 1),
                   what="peak resident memory of the whole node, large_island, its cloud "
                        "(points_mode auto: the surface) published")]

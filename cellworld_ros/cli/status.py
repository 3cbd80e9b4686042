"""``info`` and ``watch``: the running node's world, from ``~/world_info`` and ``/diagnostics``."""

from __future__ import annotations

import signal
import sys
import time

import yaml

from .node_client import NodeClient, node_options

#: /diagnostics is published once a second: wait at least this long for one.
DIAGNOSTICS_WAIT_S = 2.5


def register(commands) -> None:
    parent = node_options()
    info = commands.add_parser("info", parents=[parent], help="the running node's world",
                               description="The running node's world in a few lines (from "
                               "~/world_info and /diagnostics).")
    info.set_defaults(run=_info)
    watch = commands.add_parser("watch", parents=[parent], help="a live status line",
                                description="One live status line from /diagnostics (step, "
                                "rate, voxels, ledger, hash), redrawn in place on a terminal, one "
                                "line per update when piped, until Ctrl-C.")
    watch.add_argument("--count", type=int, default=0, metavar="N",
                       help="stop after N updates (default: until Ctrl-C)")
    watch.set_defaults(run=_watch)


def diagnostic_values(array) -> dict[str, str] | None:
    """The key/value pairs of the node's status in a DiagnosticArray (None: not the node's)."""
    for status in array.status:
        if status.hardware_id == "cellworld":
            return {kv.key: kv.value for kv in status.values}
    return None


def _diagnostics(node: NodeClient, received: list, start: int = 0) -> tuple[dict[str, str], int]:
    """The node's values in the first /diagnostics message from index ``start`` of
    ``received``, and the index after it."""
    deadline = time.monotonic() + max(node.timeout, DIAGNOSTICS_WAIT_S)
    while time.monotonic() < deadline:
        while start < len(received):
            values = diagnostic_values(received[start])
            start += 1
            if values is not None:
                return values, start
        time.sleep(0.02)
    raise node.unreachable("topic /diagnostics")


def _voxels(values: dict[str, str]) -> dict[str, int]:
    return {key.split(".", 1)[1]: int(v) for key, v in values.items() if key.startswith("voxels.")}


def _info(args) -> int:
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import String
    with NodeClient(args) as node:
        infos = node.subscribe(node.name("world_info"), String)
        diagnostics = node.subscribe("/diagnostics", DiagnosticArray, qos=10)
        world = yaml.safe_load(node.first(infos, node.name("world_info")).data)
        values, _ = _diagnostics(node, diagnostics)
    size, voxel = world["world_size"], world["voxel_size"]
    metres = " x ".join(f"{n * voxel:g}" for n in size)
    paused = values.get("paused") == "True"
    voxels = _voxels(values)
    snapshot = world.get("snapshot", {}).get("name")
    lines = [
        ("node", node.node_name),
        ("world", f"{' x '.join(map(str, size))} cells of {voxel:g} m ({metres} m), origin "
                  f"{world['origin']}, frame {world['frame_id']}"),
        ("scene", f"{world['scene']['name']}, seed {world['seed']}"
                  f"{f', from snapshot {snapshot!r}' if snapshot else ''}"),
        ("step", f"{values['step']} ({'paused' if paused else values['step_rate_hz'] + ' steps/s'}"
                 f", {values['ms_per_step']} ms per step)"),
        ("voxels", f"{sum(voxels.values())}: " + ", ".join(f"{k} {v}" for k, v in voxels.items())),
        ("ledger", "balanced" if values["ledger_balanced"] == "True" else "OUT OF BALANCE"),
        ("state hash", values["state_hash"]),
    ]
    for key, text in lines:
        print(f"{key:<11} {text}")
    return 0


def status_line(values: dict[str, str]) -> str:
    voxels = sum(_voxels(values).values())
    state = "paused" if values.get("paused") == "True" else f"{values['step_rate_hz']} steps/s"
    ledger = "balanced" if values["ledger_balanced"] == "True" else "OUT OF BALANCE"
    return (f"step {values['step']}  {state}  {voxels} voxels  ledger {ledger}  "
            f"hash {values['state_hash']}")


def _watch(args) -> int:
    from diagnostic_msgs.msg import DiagnosticArray
    # SIGTERM ends the watch as Ctrl-C does
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    in_place = sys.stdout.isatty()
    shown = seen = 0
    with NodeClient(args) as node:
        received = node.subscribe("/diagnostics", DiagnosticArray, qos=10)
        try:
            while not args.count or shown < args.count:
                values, seen = _diagnostics(node, received, seen)
                line = status_line(values)
                if in_place:
                    sys.stdout.write("\r\x1b[K" + line)
                else:
                    sys.stdout.write(line + "\n")
                sys.stdout.flush()
                shown += 1
        except KeyboardInterrupt:
            pass
        finally:
            if in_place:
                sys.stdout.write("\n")
    return 0

"""A bag as runs: each ``~/world_info`` starts one, with the edits and diagnostics after it.

No rclpy: messages are decoded with the Jazzy type store. Messages are taken in bag time order
(the recorder stamps each with its publisher's send time, so the node's order holds across
topics). Edits and diagnostics before the bag's first ``~/world_info`` cannot be replayed and
are only counted.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

from . import bagio
from .errors import CliError

#: Services whose edit starts a new run (its ~/world_info comes just before it).
RUN_STARTS = ("reset_simulation", "load_world")


@dataclass
class Edit:
    service: str
    request: list  # the request's Parameter messages, as sent
    seq: int
    step: int
    state_hash: str
    outcome: dict


@dataclass
class Run:
    number: int
    info: dict  # the ~/world_info document
    edits: list[Edit] = field(default_factory=list)
    #: (step, state hash) of every /diagnostics message of the run
    hashes: list[tuple[int, str]] = field(default_factory=list)

    @property
    def start_step(self) -> int:
        return int(self.info["step"])

    def describe(self) -> str:
        snapshot = self.info.get("snapshot", {}).get("name")
        source = f"snapshot {snapshot!r}" if snapshot else f"scene {self.info['scene']['name']}"
        return (f"run {self.number}: {source}, seed {self.info['seed']}, "
                f"{'x'.join(map(str, self.info['world_size']))} cells, from step "
                f"{self.start_step}")


@dataclass
class Bag:
    runs: list[Run]
    skipped_edits: int  # before the first ~/world_info
    skipped_hashes: int


def _outcome(parameters) -> dict:
    values = {}
    for p in parameters:
        v = p.value
        values[p.name] = v.string_value if v.type == 4 else int(v.integer_value)
    return values


def _diagnostic(message) -> tuple[int, str] | None:
    for status in message.status:
        if status.hardware_id == "cellworld":
            values = {kv.key: kv.value for kv in status.values}
            if "state_hash" in values and "step" in values:
                return int(values["step"]), values["state_hash"]
    return None


def find_topic(names: list[str], suffix: str, node: str | None) -> str | None:
    """The bag's topic ``<node>/<suffix>`` (any node name when ``node`` is None)."""
    if node is not None:
        wanted = f"{node.rstrip('/')}/{suffix}"
        return wanted if wanted in names else None
    found = sorted(n for n in names if n.endswith("/" + suffix))
    if len(found) > 1:
        raise CliError(f"the bag holds {', '.join(found)}: name the node with --node")
    return found[0] if found else None


def read_runs(path: Path, node: str | None = None) -> Bag:
    store = bagio.typestore()
    reader = bagio.open_bag(path)
    try:
        names = [c.topic for c in reader.connections]
        info_topic = find_topic(names, "world_info", node)
        edits_topic = find_topic(names, "edits", node)
        if info_topic is None:
            raise CliError(f"{path} has no ~/world_info topic: nothing to replay from "
                           f"(topics: {', '.join(sorted(set(names)))})")
        wanted = [t for t in (info_topic, edits_topic, "/diagnostics") if t in names]
        runs: list[Run] = []
        skipped_edits = skipped_hashes = 0
        for topic, msgtype, _, data in bagio.messages(reader, wanted):
            message = store.deserialize_cdr(data, msgtype)
            if topic == info_topic:
                runs.append(Run(len(runs) + 1, yaml.safe_load(message.data)))
            elif topic == edits_topic:
                outcome = _outcome(message.changed_parameters)
                edit = Edit(message.node, list(message.new_parameters), outcome.get("seq", 0),
                            outcome["step"], outcome["state_hash"], outcome)
                if runs:
                    runs[-1].edits.append(edit)
                else:
                    skipped_edits += 1
            else:
                found = _diagnostic(message)
                if found is None:
                    continue
                if runs:
                    runs[-1].hashes.append(found)
                else:
                    skipped_hashes += 1
    finally:
        reader.close()
    return Bag(runs, skipped_edits, skipped_hashes)

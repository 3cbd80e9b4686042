"""``replay BAG``: re-run every run of a bag with the core library and check it, bit for bit.

Each run is rebuilt from its ``~/world_info`` (the scene, size, seed and element table it
describes, or the snapshot it names, taken from the worlds directory when its hash matches);
the recorded edits are re-applied at their steps in ``seq`` order; the state hash is checked
after every edit and against every hash ``/diagnostics`` recorded. The first difference, or a
gap in ``seq``, is reported and the command exits 1. ``--live`` drives a running node through
the same runs instead (pause, reset or load, edits, steps).
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import TYPE_CHECKING

import yaml

from .errors import CliError
from .runs import RUN_STARTS, Edit, Run, read_runs

if TYPE_CHECKING:
    from ..core import Simulation

# The core library (and numba with it) is imported where a replay needs it, not here: every
# cellworld command imports this module to list it, and numba alone would add about a second
# to each of them.


def register(commands) -> None:
    from .node_client import node_options
    replay = commands.add_parser(
        "replay", parents=[node_options()], help="re-run a bag's runs and check every hash",
        description="Rebuild each run of BAG from its ~/world_info, re-apply the recorded edits "
        "at their steps and check the state hash after every edit and against every recorded "
        "/diagnostics hash; exit 1 at the first difference or gap in seq.")
    replay.add_argument("bag", type=Path, metavar="BAG")
    replay.add_argument("--worlds-dir", type=Path, metavar="DIR",
                        help="where snapshots of load_world runs are (default: the node's "
                        "default, $ROS_HOME/cellworld/worlds)")
    replay.add_argument("--live", action="store_true",
                        help="drive the running node (--node) through the runs instead")
    replay.set_defaults(run=_run)


class Mismatch(CliError):
    """Replay and recording differ (exit 1)."""


# -- rebuilding a run's start ------------------------------------------------------------------
def table_of(info: dict):
    from ..core import element_table_from_dict
    return element_table_from_dict({"elements": info["elements"], "reactions": info["reactions"]},
                                   source="~/world_info")


def initial_world(run: Run, table, worlds_dir: Path):
    """The world the run starts from: the scene's, or the snapshot the run loaded."""
    from ..core import build_world, load_snapshot, scene_from_dict
    from ..core.errors import CellworldError
    info = run.info
    snapshot = info.get("snapshot")
    if snapshot:
        path = worlds_dir / f"{snapshot['name']}.npz"
        if not path.is_file():
            raise CliError(f"{run.describe()}: needs snapshot {snapshot['name']!r}, not found in "
                           f"{worlds_dir} (give --worlds-dir)")
        try:
            world, _, header = load_snapshot(path)
        except CellworldError as exc:
            raise CliError(f"{run.describe()}: snapshot {snapshot['name']!r}: {exc}") from None
        if header["state_hash"] != snapshot["state_hash"]:
            raise CliError(f"{run.describe()}: snapshot {snapshot['name']!r} in {worlds_dir} is "
                           f"not the one loaded (state hash {header['state_hash']}, recorded "
                           f"{snapshot['state_hash']})")
        return world
    scene = scene_from_dict(yaml.safe_load(info["scene"]["text"]), name=info["scene"]["name"],
                            source=f"scene {info['scene']['name']!r} in ~/world_info")
    return build_world(scene, table, size=tuple(info["world_size"]),
                       voxel_size=info["voxel_size"], origin=tuple(info["origin"]),
                       seed=info["seed"])


def add_parameter_agents(simulation: Simulation, run: Run) -> None:
    """The agents the node added to the scene's from its parameters (``parameter_agents`` of
    ~/world_info, in cells): they are part of the run's start, as at every reset."""
    from ..core.errors import CellworldError
    from ..ros.agents import AgentSpec
    for entry in run.info.get("parameter_agents", []):
        try:
            AgentSpec.from_dict(entry).add_to(simulation)
        except CellworldError as exc:
            raise CliError(f"{run.describe()}: agent {entry.get('name')!r} of ~/world_info "
                           f"cannot be added: {exc}") from None


def check_seq(run: Run) -> None:
    """Edits numbered 1, 2, 3... in the run; a gap is reported at the step of the edit after it
    (the missing edit acted between the previous edit's step and that one)."""
    expected, previous_step = 1, run.start_step
    for edit in run.edits:
        if edit.seq != expected:
            raise Mismatch(f"{run.describe()}: seq gap caught at step {edit.step}: expected edit "
                           f"seq {expected}, next recorded is seq {edit.seq} ({edit.service}); "
                           f"the edit before acted on step {previous_step}")
        expected, previous_step = expected + 1, edit.step
    if run.edits and run.edits[0].service in RUN_STARTS:
        return
    for edit in run.edits[1:]:
        if edit.service in RUN_STARTS:
            raise Mismatch(f"{run.describe()}: a {edit.service} edit (seq {edit.seq}, step "
                           f"{edit.step}) without its ~/world_info")


def apply(simulation: Simulation, edit: Edit) -> None:
    """Re-apply one recorded edit (its request as sent) through the core library."""
    from ..ros import agents, requests
    if edit.service == "spawn":
        values = requests.parse("spawn", edit.request)
        simulation.spawn(requests.region(values), values["element"], values.get("mode", "fill"))
    elif edit.service == "remove":
        values = requests.parse("remove", edit.request)
        simulation.remove(requests.region(values), values.get("element"))
    elif edit.service == "clear":
        simulation.clear()
    elif agents.is_agent_edit(edit.service):
        # spawn_agent, remove_agent, agents/<n>/dig|place|cmd_vel (a command in core units)
        agents.apply_edit(simulation, edit.service, agents.parse(edit.service, edit.request))
    else:
        raise Mismatch(f"edit seq {edit.seq}: unknown service {edit.service!r}")


# -- replaying ---------------------------------------------------------------------------------
class OfflineTarget:
    """A fresh world of the core library, rebuilt from the run's ~/world_info."""

    def __init__(self, run: Run, worlds_dir: Path) -> None:
        from ..core import Simulation
        table = table_of(run.info)
        self.simulation = Simulation(initial_world(run, table, worlds_dir), table)
        add_parameter_agents(self.simulation, run)

    @property
    def step(self) -> int:
        return self.simulation.world.step

    def start(self, run: Run) -> str:
        return self.simulation.state_hash()

    def step_to(self, step: int) -> str:
        self.simulation.step(step - self.simulation.world.step)
        return self.simulation.state_hash()

    def apply(self, edit: Edit) -> str:
        apply(self.simulation, edit)
        return self.simulation.state_hash()


def check_run(run: Run, target) -> str:
    """Drive ``target`` through the run and compare every hash; a summary line, or Mismatch
    at the first difference. A /diagnostics hash of step S may have been taken before or
    after any of the edits at step S, so it must equal one of those states."""
    from ..core.errors import CellworldError
    check_seq(run)
    edits = run.edits
    digest = target.start(run)
    if edits and edits[0].service in RUN_STARTS:
        start, edits = edits[0], edits[1:]
        if digest != start.state_hash:
            raise Mismatch(f"{run.describe()}: state differs at step {start.step}: after "
                           f"{start.service} (seq 1) recorded {start.state_hash}, rebuilt "
                           f"{digest}")
    hashes = defaultdict(set)
    for step, digest in run.hashes:
        if step >= run.start_step:
            hashes[step].add(digest)
    by_step = defaultdict(list)
    for edit in edits:
        by_step[edit.step].append(edit)
    checked = 0
    for step in sorted(set(hashes) | set(by_step)):
        if step < target.step:
            first = by_step[step][0] if by_step[step] else None
            raise Mismatch(f"{run.describe()}: edit seq {first.seq if first else '?'} acts on "
                           f"step {step}, before the run's step {target.step}")
        seen = {target.step_to(step)}
        for edit in by_step[step]:
            try:
                digest = target.apply(edit)
            except CellworldError as exc:
                raise Mismatch(f"{run.describe()}: edit seq {edit.seq} ({edit.service}) at step "
                               f"{step} cannot be re-applied: {exc}") from None
            if digest != edit.state_hash:
                raise Mismatch(f"{run.describe()}: state differs at step {step}: after edit seq "
                               f"{edit.seq} ({edit.service}) recorded {edit.state_hash}, "
                               f"replayed {digest}")
            seen.add(digest)
            checked += 1
        for digest in hashes.get(step, ()):
            if digest not in seen:
                raise Mismatch(f"{run.describe()}: state differs at step {step}: /diagnostics "
                               f"recorded {digest}, replayed {' or '.join(sorted(seen))}")
            checked += 1
    return (f"{run.describe()}: {len(run.edits)} edits, {checked} hashes checked, up to step "
            f"{target.step}: identical")


def _run(args) -> int:
    bag = read_runs(args.bag)
    if not bag.runs:
        raise CliError(f"{args.bag} holds no ~/world_info: nothing to replay")
    if bag.skipped_edits:
        print(f"skipped {bag.skipped_edits} edits recorded before the first ~/world_info")
    if args.live:
        from .node_client import NodeClient
        from .replay_live import LiveTarget
        with NodeClient(args) as node:
            for run in bag.runs:
                print(check_run(run, LiveTarget(node, run)), flush=True)
    else:
        from ..ros.parameters import default_worlds_dir
        worlds_dir = args.worlds_dir or default_worlds_dir()
        for run in bag.runs:
            print(check_run(run, OfflineTarget(run, worlds_dir)), flush=True)
    print(f"replay of {args.bag}: {len(bag.runs)} runs, every hash identical")
    return 0

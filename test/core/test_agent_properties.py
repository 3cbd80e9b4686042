"""Agents' invariants over many random worlds and random action sequences, every step, and the
jitted agents' step against the plain Python reference (test/naive_agents.py)."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from cellworld_ros.core import (Simulation, build_world, load_scene, load_snapshot,
                                save_snapshot, set_threads, state_hash)
from cellworld_ros.core import agents as bodies
from cellworld_ros.core.agents import Agents
from cellworld_ros.core.kernels import agents as k
from naive_agents import Reference
from worlds import ROOT, make_sim, random_grid

AGENT = 6
SIZES = [(1, 1, 2), (1, 1, 1), (2, 1, 2), (2, 2, 3)]
SHAPE = (12, 10, 10)
SEEDS = range(6)
STEPS = 120


def agent_world(table, seed, skip_settled=True):
    """A random world with four agents carved into it, and a random plan of actions."""
    rng = np.random.default_rng(seed)
    grid = random_grid(SHAPE, table, 0.3, seed, ids=[1, 2, 3, 4, 5])
    grid[:, :, 0] = 1
    spots = []
    for n in range(4):
        size = SIZES[n]
        while True:
            lo = [int(rng.integers(0, SHAPE[a] - size[a] + 1)) for a in range(3)]
            if all(any(lo[a] + size[a] <= s[a] or s[a] + t[a] <= lo[a] for a in range(3))
                   for s, t in spots):
                break
        spots.append((lo, size))
        grid[lo[0]:lo[0] + size[0], lo[1]:lo[1] + size[1], lo[2]:lo[2] + size[2]] = 0
    sim = make_sim(grid, table, seed=seed, skip_settled=skip_settled)
    for n, (lo, size) in enumerate(spots):
        sim.add_agent(f"agent{3 - n}", lo, yaw=float(rng.uniform(-math.pi, math.pi)),
                      size=size, capacity=int(rng.integers(0, 6)))
    plan = []
    for step in range(STEPS):
        command = None
        if step % 7 == 0:
            command = (f"agent{int(rng.integers(0, 4))}", float(rng.uniform(-1.9, 1.9)),
                       float(rng.uniform(-1.9, 1.9)), float(rng.uniform(-1, 1)),
                       bool(rng.random() < 0.3))
        plan.append((rng.integers(0, len(bodies.ACTIONS), 4), command))
    return sim, plan


def follow(sim, entry) -> None:
    codes, command = entry
    sim.act_all(codes)
    if command is not None:
        name, forward, lateral, turn, jump = command
        sim.command(name, forward=forward, lateral=lateral, turn=turn, jump=jump)


def bodies_mask(sim) -> np.ndarray:
    mask = np.zeros(sim.world.shape, dtype=bool)
    for a in range(len(sim.world.agents)):
        lo, hi = sim.world.agents.box(a)
        block = mask[lo[0]:hi[0] + 1, lo[1]:hi[1] + 1, lo[2]:hi[2] + 1]
        assert not block.any(), "two bodies overlap"
        block[...] = True
    return mask


@pytest.mark.parametrize("seed", SEEDS)
def test_every_cell_on_the_ledger_and_bodies_hold_agent_every_step(table, seed):
    sim, plan = agent_world(table, seed)
    moved = 0
    for step, entry in enumerate(plan):
        follow(sim, entry)
        sim.step()
        assert sim.balanced(), f"grid + carried out of balance after step {step}"
        np.testing.assert_array_equal(sim.world.grid == AGENT, bodies_mask(sim),
                                      err_msg=f"agent cells and bodies differ after step {step}")
        moved += sum(any(sim.agent(n).moved) for n in sim.agents())
    assert moved > 50, "the plan should move the agents"
    assert sim.carried_counts().sum() > 0 or seed % 2, "some agent should have dug"


def run(table, seed, threads=2, skip_settled=True, snapshot_at=None, tmp_path=None):
    set_threads(threads)
    try:
        sim, plan = agent_world(table, seed, skip_settled)
        hashes = []
        for step, entry in enumerate(plan):
            if step == snapshot_at:
                save_snapshot(tmp_path / "mid.npz", sim.world, table)
                world, loaded, _ = load_snapshot(tmp_path / "mid.npz")
                sim = Simulation(world, loaded, skip_settled=skip_settled)
            follow(sim, entry)
            sim.step()
            hashes.append(sim.state_hash())
        return hashes
    finally:
        set_threads(2)


@pytest.mark.parametrize("seed", SEEDS[:3])
def test_same_seed_and_actions_give_the_same_hashes_whatever_threads_cache_or_snapshot(
        table, seed, tmp_path):
    reference = run(table, seed)
    assert len(set(reference)) > STEPS // 2
    assert run(table, seed, threads=1) == reference
    assert run(table, seed, skip_settled=False) == reference
    assert run(table, seed, snapshot_at=STEPS // 2, tmp_path=tmp_path) == reference


def reference_agents(sim) -> list[dict]:
    """The agents of ``sim`` as the reference's dicts."""
    out = []
    for a, name in enumerate(sim.world.agents.names):
        row = sim.world.agents.ints[a]
        out.append({
            "name": name, "lo": list(row[k.X:k.Z + 1]), "size": list(row[k.W:k.H + 1]),
            "yaw": int(row[k.YAW]), "px": int(row[k.PX]), "py": int(row[k.PY]),
            "command": tuple(int(v) for v in row[k.CMD_FORWARD:k.CMD_JUMP + 1]),
            "capacity": int(row[k.CAPACITY]), "action": int(row[k.ACTION]),
            "carried": {e: int(n) for e, n in enumerate(sim.world.agents.carried[a]) if n}})
    return out


@pytest.mark.parametrize("seed", SEEDS)
def test_the_jitted_agents_step_equals_the_python_reference(table, seed):
    sim, plan = agent_world(table, seed)
    tables = bodies.agent_tables(table)
    for step, entry in enumerate(plan):
        follow(sim, entry)
        expected = Reference(sim.world.grid.copy(), table, reference_agents(sim))
        expected.step()
        # the agents' turn alone (what Simulation.step runs first), then the automaton alone
        bodies.step(sim.world, tables, sim._stable)
        np.testing.assert_array_equal(sim.world.grid, expected.grid, err_msg=f"step {step}")
        for a, agent in enumerate(expected.agents):
            state = sim.agent(agent["name"])
            row = sim.world.agents.ints[a]
            got = (list(state.cells[0]), state.yaw_fixed, int(row[k.PX]), int(row[k.PY]),
                   {table.id_of(n): c for n, c in state.carried.items()},
                   None if state.blocked is None else tuple(state.blocked["cell"]),
                   list(state.moved))
            want = ([int(v) for v in agent["lo"]], agent["yaw"], agent["px"], agent["py"],
                    agent["carried"], None if agent["blocked"] is None else agent["blocked"][1],
                    agent["moved"])
            assert got == want, f"step {step}, agent {agent['name']}"
        agents, sim.world.agents = sim.world.agents, Agents.none(table.size)
        try:
            sim.step()
        finally:
            sim.world.agents = agents


GOLDEN = Path(__file__).with_name("golden_hashes.json")


def test_worlds_without_agents_keep_the_state_hashes_of_the_code_before_agents(table):
    """The digests below were computed by the code before agents existed (and before the
    agent element joined the table)."""
    golden = json.loads(GOLDEN.read_text())
    got = {}
    for scene, steps, size in (("island", 40, (48, 40, 32)), ("sandbox", 60, None),
                               ("sand_stream", 80, None)):
        sim = Simulation(build_world(load_scene(ROOT / "config" / "scenes" / f"{scene}.yaml"),
                                     table, size=size), table)
        sim.step(steps)
        got[f"{scene}_{steps}"] = sim.state_hash()
    grid = random_grid((16, 14, 12), table, 0.35, 7)
    sim = make_sim(grid, table, seed=7)
    got["random_7_0"] = sim.state_hash()
    sim.step(251)
    got["random_7_251"] = sim.state_hash()
    assert got == golden
    assert state_hash(sim.world) == got["random_7_251"]

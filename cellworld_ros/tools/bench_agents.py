"""Benchmark group ``agents``: the agents' own step on the settled island, and what the tiles
they wake cost the automaton.

The agents' step (every agent's turn, one jitted call) is timed alone, with random discrete
actions every step; the automaton's step is timed separately on the same world, and beside it
the automaton's step of the same world without agents, as a ratio (measured in one run).
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from ..core import ElementTable, Simulation, set_threads
from ..core import agents as bodies
from ..core.agents import ACTIONS, Agents
from ..core.scenes import standing_height
from . import bench_scenes
from ..ros.paths import config_dir

#: (world size, agents) of the rows.
CASES = ((128, 16), (256, 1000))
QUICK_CASES = ((64, 16),)
STEPS = 200
WARMUP = 160  # the settled-tile cache learns each partition first (as the settled rows do)


def place_agents(sim: Simulation, count: int, seed: int = 3) -> None:
    """``count`` 1 x 1 x 2 agents standing on the terrain at random free columns."""
    rng = np.random.default_rng(seed)
    nx, ny, nz = sim.world.shape
    solid = bodies.agent_tables(sim.table).solid
    placed = 0
    while placed < count:
        i, j = int(rng.integers(0, nx)), int(rng.integers(0, ny))
        k = standing_height(sim.world.grid, solid, (i, j), (1, 1, 2))
        if k + 2 <= nz and not sim.world.grid[i, j, k:k + 2].any():
            sim.add_agent(f"a{placed:04d}", (i, j, k), yaw=float(rng.uniform(-np.pi, np.pi)))
            placed += 1


def _automaton_only(sim: Simulation) -> None:
    """One step of the automaton alone: the agents stand aside for it (they acted already)."""
    agents, sim.world.agents = sim.world.agents, Agents.none(sim.table.size)
    try:
        sim.step()
    finally:
        sim.world.agents = agents


def _time_run(sim: Simulation, rng, with_agents: bool) -> tuple[list[float], list[float]]:
    """Per step: seconds of the agents' step and of the automaton's step."""
    tables = bodies.agent_tables(sim.table)
    agent_s, automaton_s = [], []
    n = len(sim.world.agents)
    for step in range(WARMUP + STEPS):
        bench_scenes.sand_stream(sim)
        start = time.perf_counter()
        if with_agents:
            sim.act_all(rng.integers(0, len(ACTIONS), n))
            start = time.perf_counter()
            bodies.step(sim.world, tables, sim._stable)
        middle = time.perf_counter()
        _automaton_only(sim)
        end = time.perf_counter()
        if step >= WARMUP:
            agent_s.append(middle - start)
            automaton_s.append(end - middle)
    return agent_s, automaton_s


def agents_rows(quick: bool, table: ElementTable, record, progress) -> list[dict]:
    rows = []
    set_threads(2)
    island = config_dir() / "scenes" / "island.yaml"
    for size, count in (QUICK_CASES if quick else CASES):
        progress(f"agents: building the rest scene at {size}^3")
        settled = bench_scenes.rest(size, table, island, progress)
        with_agents = Simulation(settled.world.copy(), table)
        place_agents(with_agents, count)
        without = Simulation(settled.world.copy(), table)
        progress(f"agents: {count} agents on the {size}^3 rest scene, random actions")
        agent_s, automaton_s = _time_run(with_agents, np.random.default_rng(1), True)
        _, alone_s = _time_run(without, np.random.default_rng(1), False)
        assert with_agents.balanced(), "the ledger must balance with agents"
        moved = sum(any(with_agents.agent(n).moved) for n in with_agents.agents())
        median_us = 1e6 * statistics.median(agent_s)
        rows.append(record(
            "agents", size, "rest", 2, agents=count, ms=round(median_us / 1e3, 4),
            us_per_step=round(median_us, 1), worst_us=round(1e6 * max(agent_s), 1),
            us_per_agent=round(median_us / count, 3),
            automaton_ms=round(1e3 * statistics.median(automaton_s), 3),
            automaton_ms_without_agents=round(1e3 * statistics.median(alone_s), 3),
            automaton_ratio_to_without=round(statistics.median(automaton_s)
                                             / statistics.median(alone_s), 2),
            agents_moved_last_step=moved))
    return rows

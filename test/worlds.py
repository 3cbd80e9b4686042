"""Small worlds for the tests: grids, simulations, paths (import as ``from worlds import ...``;
conftest modules are not importable by name once several folders have one)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cellworld_ros.core import Simulation, World

ROOT = Path(__file__).resolve().parents[1]
ELEMENTS = ROOT / "config" / "elements.yaml"


def make_world(grid: np.ndarray, table, seed: int = 1, voxel_size: float = 0.1) -> World:
    grid = np.array(grid, dtype=np.uint8, order="C")  # a copy: worlds never share a grid
    return World.fresh(grid, table.size, voxel_size=voxel_size, seed=seed)


def make_sim(grid: np.ndarray, table, seed: int = 1, skip_settled: bool = True) -> Simulation:
    return Simulation(make_world(grid, table, seed), table, skip_settled=skip_settled)


def random_grid(shape, table, fill: float, seed: int, ids=None) -> np.ndarray:
    rng = np.random.default_rng(seed)
    # matter only: an agent cell belongs to a body, which a grid alone cannot have
    ids = ids if ids is not None else [e.id for e in table.elements
                                       if e.id and e.name != "agent"]
    grid = rng.choice(ids, size=shape).astype(np.uint8)
    grid[rng.random(shape) >= fill] = 0
    return grid


def skip_data(grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The traversal renderer's skip field and box of matter, derived from ``grid`` anew."""
    from cellworld_ros.render.traversal import COARSE_SHIFT, _skip_field
    block = 1 << COARSE_SHIFT
    field = np.empty(tuple(-(-n // block) for n in grid.shape), np.uint8)
    box = np.full(6, -7, np.int64)  # every entry written: no -7 may be left
    _skip_field(grid, COARSE_SHIFT, field, box)
    return field, box

"""The fixed benchmark scenes of performance.md, built from the core library."""

from __future__ import annotations

import numpy as np

from ..core import (ElementTable, Simulation, World, build_world, cells, load_scene,
                    scene_from_dict)

STORM_MIX = {"sand": 5, "water": 4, "steam": 1}
STORM_FILL = 0.3
REGION = 16


def storm_grid(shape, table: ElementTable, seed: int = 1) -> np.ndarray:
    """30 % of the cells matter (sand, water, steam 5 : 4 : 1), at random in the upper 2/3."""
    rng = np.random.default_rng(seed)
    grid = np.zeros(shape, np.uint8)
    upper = grid[:, :, shape[2] // 3:]
    ids = [table.id_of(n) for n in STORM_MIX]
    weights = np.array(list(STORM_MIX.values()), float)
    kind = rng.choice(ids, size=upper.shape, p=weights / weights.sum()).astype(np.uint8)
    mask = rng.random(upper.shape) < STORM_FILL
    upper[mask] = kind[mask]
    return grid


def storm(size: int, table: ElementTable) -> Simulation:
    return Simulation(World.fresh(storm_grid((size,) * 3, table), table.size, seed=1), table)


def rest(size: int, table: ElementTable, island_path, progress=None) -> Simulation:
    """The island's stone and sand, settled (liquids and gases left out: they never rest)."""
    island = load_scene(island_path)
    solids = [f for f in island.fills if next(iter(f.values()))["element"] in ("stone", "sand")]
    scene = scene_from_dict({"size": [size] * 3, "voxel_size": island.voxel_size,
                             "seed": island.seed, "fills": solids}, name="rest")
    sim = Simulation(build_world(scene, table), table)
    previous, steps = sim.world.grid.copy(), 0
    while True:
        sim.step(50)
        steps += 50
        if np.array_equal(previous, sim.world.grid):
            break
        previous = sim.world.grid.copy()
        if progress:
            progress(f"settling rest {size}^3: {steps} steps")
    sim.step(16)  # every partition seen: settled tiles are cached
    return sim


def sand_stream(sim: Simulation) -> None:
    """Keep one 16^3 region active: a grain into the top of the central region every step."""
    n = sim.world.shape
    sim.spawn(cells([n[0] // 2, n[1] // 2, n[2] - 2]), "sand")


def add_storm_regions(sim: Simulation, count: int, table: ElementTable) -> None:
    """``count`` 16^3 regions of storm in the air of a rest world (local_storm)."""
    n = sim.world.shape
    rng = np.random.default_rng(7)
    for _ in range(count):
        x, y = rng.integers(0, n[0] - REGION, size=2)
        z = n[2] - REGION - 2
        block = sim.world.grid[x:x + REGION, y:y + REGION, z:z + REGION]
        fresh = storm_grid((REGION, REGION, REGION * 3 // 2), table, seed=int(x))[:, :, -REGION:]
        empty = block == 0
        before = block[empty].copy()
        block[empty] = fresh[empty]
        sim.world.ledger.record_edit(before, block[empty])
    sim.invalidate()


def add_steam(sim: Simulation, fraction: float, table: ElementTable) -> None:
    """Steam in ``fraction`` of the cells, in the air above the terrain (steam)."""
    rng = np.random.default_rng(11)
    grid = sim.world.grid
    empty = np.flatnonzero(grid.ravel() == 0)
    chosen = rng.choice(empty, size=int(fraction * grid.size), replace=False)
    before = grid.ravel()[chosen].copy()
    grid.ravel()[chosen] = table.id_of("steam")
    sim.world.ledger.record_edit(before, grid.ravel()[chosen])
    sim.invalidate()

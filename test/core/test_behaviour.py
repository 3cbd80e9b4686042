"""What a user sees (rules.md, "Behaviour"), each in a small world."""

import numpy as np
import pytest

from cellworld_ros.core import cells
from worlds import make_sim

STONE, SAND, WATER, LAVA, STEAM, OIL = 1, 2, 3, 4, 5, 7  # 6 is agent


def settle(sim, max_steps=6000, quiet=100, each_step=None):
    """Step until no solid voxel has moved for ``quiet`` steps (rules.md's "settled")."""
    solids = [e.id for e in sim.table.elements if e.state == "solid"]
    last, still = np.isin(sim.world.grid, solids), 0
    for _ in range(max_steps):
        if each_step:
            each_step(sim)
        sim.step()
        now = np.isin(sim.world.grid, solids)
        still = still + 1 if np.array_equal(now, last) and each_step is None else 0
        last = now
        if still >= quiet:
            return
    if each_step is None:
        raise AssertionError(f"not settled after {max_steps} steps")


def heights(grid, element=None):
    """Per column, one past the highest cell holding ``element`` (any matter when None)."""
    mask = grid != 0 if element is None else grid == element
    top = grid.shape[2] - np.argmax(mask[:, :, ::-1], axis=2)
    return np.where(mask.any(axis=2), top, 0)


def assert_nothing_hovers(grid, elements=(STONE, SAND, WATER, LAVA)):
    below_empty = np.zeros_like(grid, dtype=bool)
    below_empty[:, :, 1:] = grid[:, :, :-1] == 0
    hovering = np.isin(grid, elements) & below_empty
    assert not hovering.any(), f"{int(hovering.sum())} voxels hover, e.g. at {np.argwhere(hovering)[:5].tolist()}"


def test_stone_falls_straight_and_stacks_in_jagged_pillars(table):
    rng = np.random.default_rng(1)
    grid = np.zeros((12, 12, 20), np.uint8)
    grid[rng.random(grid.shape) < 0.15] = STONE
    per_column = (grid == STONE).sum(axis=2)
    sim = make_sim(grid, table, seed=1)
    settle(sim)
    g = sim.world.grid
    assert np.array_equal((g == STONE).sum(axis=2), per_column), "stone never moves sideways"
    assert np.array_equal(heights(g), per_column), "each column is a solid pillar from the floor"
    assert np.abs(np.diff(per_column, axis=0)).max() >= 3, "pillars stay jagged"


@pytest.mark.parametrize("where", ["centre", "wall", "corner"])
def test_sand_stream_makes_a_pile_no_flank_steeper_than_one(table, where):
    n = 24
    grid = np.zeros((n, n, 22), np.uint8)
    sim = make_sim(grid, table, seed=2)
    source = {"centre": (n // 2, n // 2), "wall": (0, n // 2), "corner": (0, 0)}[where]
    for _ in range(900):  # a stream of sand from one point, a grain every other step
        if sim.world.step % 2 == 0:
            sim.spawn(cells([source[0], source[1], 21]), "sand")
        sim.step()
    settle(sim)
    h = heights(sim.world.grid)
    assert (sim.world.grid == SAND).sum() == 450
    for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):  # every horizontal direction
        a = h[max(dx, 0):n + min(dx, 0), max(dy, 0):n + min(dy, 0)]
        b = h[max(-dx, 0):n + min(-dx, 0), max(-dy, 0):n + min(-dy, 0)]
        assert np.abs(a - b).max() <= 1, f"a flank steeper than one along {(dx, dy)}"
    assert_nothing_hovers(sim.world.grid)
    if where == "centre":  # isotropic: as wide in every direction
        occupied = np.argwhere(h > 0)
        reach = [source[0] - occupied[:, 0].min(), occupied[:, 0].max() - source[0],
                 source[1] - occupied[:, 1].min(), occupied[:, 1].max() - source[1]]
        assert max(reach) - min(reach) <= 2, f"pile is not round or square: {reach}"


@pytest.mark.parametrize("liquid", [WATER, LAVA])
def test_liquid_poured_into_a_basin_levels_out(table, liquid):
    grid = np.zeros((16, 16, 16), np.uint8)
    grid[:, :, 0] = STONE
    grid[2:8, 2:8, 4:14] = liquid  # 612 cells poured in two heaps: 2.4 layers once level
    grid[9:15, 9:15, 5:12] = liquid
    sim = make_sim(grid, table, seed=4)
    settle(sim)
    sim.step(1500)
    h = heights(sim.world.grid, liquid)
    assert h.max() - h.min() <= 1, f"surface heights {np.unique(h)}"


def spread_and_octants(grid, element):
    """Positional spread per axis (std of the element's cell positions) relative to that of a
    uniform fill of the box, and each octant's count relative to its fair share."""
    shape = np.array(grid.shape)
    p = np.argwhere(grid == element) + 0.5
    spread = p.std(axis=0) / (shape / np.sqrt(12))
    octant = (p >= shape / 2) @ np.array([1, 2, 4])
    return spread, np.bincount(octant, minlength=8) / (len(p) / 8)


@pytest.mark.parametrize("shape, steps, every", [
    ((128, 128, 64), 2000, 100),  # a large world
    ((24, 24, 24), 1000, 25),     # a small closed box
])
def test_steam_released_in_a_corner_spreads_through_the_box(table, shape, steps, every):
    # judged at one instant, not over time: a clump that wanders through every octant fails
    grid = np.zeros(shape, np.uint8)
    grid[:10, :10, :10] = STEAM  # 1000 voxels: chance alone cannot fail a uniform fill
    sim = make_sim(grid, table, seed=5)
    spreads = [spread_and_octants(sim.world.grid, STEAM)[0]]
    for _ in range(steps // every):
        sim.step(every)
        spreads.append(spread_and_octants(sim.world.grid, STEAM)[0])
    spreads = np.array(spreads)
    uniform = np.all(np.abs(spreads - 1) <= 0.1, axis=1)
    assert uniform.any(), f"the spread never matched a uniform fill: {spreads[-1].round(2)}"
    reached = int(np.argmax(uniform))
    rising = spreads[:reached + 1].mean(axis=1)
    assert reached > 0 and np.all(rising[1:] >= np.maximum.accumulate(rising)[:-1] - 0.05), \
        f"the spread grows with time until it matches a uniform fill: {rising.round(2)}"
    spread, share = spread_and_octants(sim.world.grid, STEAM)
    assert np.all(np.abs(spread - 1) <= 0.1), f"spread at the end {spread.round(2)} of uniform"
    assert share.min() >= 0.5, f"an octant holds less than half its fair share: {share.round(2)}"
    assert (sim.world.grid == STEAM).sum() == 1000


def test_steam_flies_in_straight_runs(table):
    grid = np.zeros((40, 40, 40), np.uint8)
    grid[20, 20, 20] = STEAM
    sim = make_sim(grid, table, seed=6)
    path = []
    for _ in range(12):
        sim.step()
        path.append(np.argwhere(sim.world.grid == STEAM)[0])
    steps = np.diff(np.array(path), axis=0)
    # most steps continue the previous one (a course change now and then)
    same = (steps[1:] == steps[:-1]).all(axis=1).mean()
    assert same > 0.5
    assert np.abs(path[-1] - path[0]).max() >= 5, "steam travels, it does not rock in place"


def test_water_on_lava_turns_to_stone_at_the_contact(table):
    grid = np.zeros((10, 10, 12), np.uint8)
    grid[:, :, 0:2] = LAVA
    grid[2:8, 2:8, 6:8] = WATER
    sim = make_sim(grid, table, seed=7)
    sim.step(200)
    g = sim.world.grid
    assert (g == STONE).any()
    stone = np.argwhere(g == STONE)
    assert stone[:, 2].max() <= 3, "stone forms at the contact, low in the box"
    fired = sim.world.ledger.produced[STONE] // 2
    assert (g == STONE).sum() == 2 * fired
    assert (g == LAVA).sum() == 200 - fired and (g == WATER).sum() == 72 - fired
    assert sim.balanced()


def test_reaction_comes_before_displacement(table):
    # water directly above steam in one block: it condenses the steam, it does not sink through
    grid = np.zeros((4, 4, 4), np.uint8)
    grid[0, 0, 1], grid[0, 0, 0] = WATER, STEAM
    sim = make_sim(grid, table, seed=8)
    sim.step()
    assert (sim.world.grid == WATER).sum() == 2 and (sim.world.grid == STEAM).sum() == 0
    # lava over steam has no reaction: lava displaces it
    grid[0, 0, 1] = LAVA
    sim = make_sim(grid, table, seed=8)
    sim.step()
    assert sim.world.grid[0, 0, 0] == LAVA and sim.world.grid[0, 0, 1] == STEAM


def test_steam_meeting_water_condenses(table):
    grid = np.zeros((10, 10, 10), np.uint8)
    grid[:, :, :3] = WATER
    grid[4:6, 4:6, 7:9] = STEAM
    sim = make_sim(grid, table, seed=9)
    sim.step(600)
    assert (sim.world.grid == STEAM).sum() == 0
    assert (sim.world.grid == WATER).sum() == 308


@pytest.mark.parametrize("heavy, light", [(SAND, WATER), (STONE, LAVA), (SAND, STEAM),
                                          (LAVA, STEAM)])
def test_solids_sink_through_liquids_and_gas_liquids_through_gas(table, heavy, light):
    grid = np.zeros((8, 8, 16), np.uint8)
    grid[:, :, 0:6] = light
    grid[:, :, 6:8] = heavy
    sim = make_sim(grid, table, seed=10)
    sim.step(1500)
    g = sim.world.grid
    assert (g[:, :, :2] == heavy).all(), "the heavier element sank to the floor"
    assert (g == heavy).sum() == 128 and (g == light).sum() == 384


def test_user_element_oil_floats_on_water(oil_table):
    rng = np.random.default_rng(11)
    grid = np.zeros((10, 10, 14), np.uint8)
    grid[:, :, :8] = rng.choice([WATER, OIL], size=(10, 10, 8), p=[0.6, 0.4])
    sim = make_sim(grid, oil_table, seed=11)
    sim.step(2500)
    g = sim.world.grid
    oil_z, water_z = np.argwhere(g == OIL)[:, 2], np.argwhere(g == WATER)[:, 2]
    assert oil_z.min() >= water_z.max() - 1, "oil floats: at most a rippling shared layer"
    assert oil_z.mean() > water_z.mean() + 2


def test_nothing_hovers_once_settled_at_walls_and_corners_too(table):
    rng = np.random.default_rng(12)
    grid = np.zeros((13, 11, 15), np.uint8)  # odd sizes: partial blocks of one parity
    grid[rng.random(grid.shape) < 0.25] = STONE
    grid[rng.random(grid.shape) < 0.2] = SAND
    sim = make_sim(grid, table, seed=12)
    settle(sim)
    assert_nothing_hovers(sim.world.grid, (STONE, SAND))
    # liquids too, in a closed basin (its partial top layer ripples, but over cells, not air)
    grid = np.zeros((13, 11, 15), np.uint8)
    grid[rng.random(grid.shape) < 0.3] = SAND
    grid[rng.random(grid.shape) < 0.15] = WATER
    sim = make_sim(grid, table, seed=13)
    settle(sim)
    sim.step(800)
    assert_nothing_hovers(sim.world.grid, (SAND,))
    below = np.zeros(sim.world.grid.shape, bool)
    below[:, :, 1:] = sim.world.grid[:, :, :-1] == 0
    water_hovering = (sim.world.grid == WATER) & below
    assert water_hovering.sum() <= 2, "at most a voxel or two in the middle of a one-cell ripple"

"""The jitted kernel is bit-identical to the plain reference of rules.md, step by step."""

import numpy as np
import pytest

from cellworld_ros.core import element_table_from_dict, next_offsets
from naive_ca import Reference, next_offsets as reference_offsets
from worlds import ELEMENTS, make_sim, random_grid


@pytest.fixture(scope="module")
def self_table():
    """The default table plus self-reactions (``a + a``), whose products differ, so that which
    cell becomes which shows: the moving cell becomes the first product."""
    import yaml
    document = yaml.safe_load(ELEMENTS.read_text())
    document["reactions"] += [{"reactants": ["steam", "steam"], "products": ["water", "stone"]},
                              {"reactants": ["sand", "sand"], "products": ["stone", "lava"]}]
    return element_table_from_dict(document, source="self-reaction table")


@pytest.mark.parametrize("shape, fill, seed", [
    ((6, 6, 6), 0.5, 1),
    ((5, 7, 9), 0.4, 2),   # odd sizes: partial blocks at every wall
    ((2, 2, 2), 0.6, 3),
    ((9, 4, 11), 0.7, 4),
    ((8, 8, 8), 0.95, 5),  # crowded: displacement and reactions everywhere
])
def test_kernel_equals_reference_every_step(table, shape, fill, seed):
    assert_equals_reference_every_step(table, shape, fill, seed)


@pytest.mark.parametrize("shape, fill, seed", [((6, 6, 6), 0.5, 21), ((5, 7, 9), 0.8, 22)])
def test_self_reactions_equal_reference(self_table, shape, fill, seed):
    assert_equals_reference_every_step(self_table, shape, fill, seed)


@pytest.fixture(scope="module")
def odd_chains_table():
    """User elements whose chains start with other rules than gravity, or mix gas and liquid
    rules: none of them may take the kernel's plain-fall path."""
    import yaml
    document = yaml.safe_load(ELEMENTS.read_text())
    document["elements"] += [
        {"id": 7, "name": "gravel", "state": "solid", "density": 4.5,
         "rules": ["slide", "gravity"], "color": [90, 90, 90]},
        {"id": 8, "name": "mist", "state": "gas", "density": 0.5,
         "rules": ["gravity", "unbound"], "color": [200, 200, 200]},
        {"id": 9, "name": "slime", "state": "liquid", "density": 2.5,
         "rules": ["flow", "gravity"], "color": [20, 200, 20]}]
    return element_table_from_dict(document, source="odd chains table")


def test_odd_chains_equal_reference(odd_chains_table):
    assert_equals_reference_every_step(odd_chains_table, (7, 6, 10), 0.5, 41, steps=40)


def test_self_reaction_turns_the_moving_cell_into_the_first_product(self_table):
    # sand falls onto sand (sand + sand -> stone + lava): the falling cell becomes stone
    grid = np.zeros((2, 2, 2), np.uint8)
    grid[0, 0] = self_table.id_of("sand")
    sim = make_sim(grid, self_table, seed=3)
    sim.step()
    assert sim.world.grid[0, 0, 1] == self_table.id_of("stone")
    assert sim.world.grid[0, 0, 0] == self_table.id_of("lava")


def assert_equals_reference_every_step(table, shape, fill, seed, steps=60):
    reference = Reference(table)
    sim = make_sim(random_grid(shape, table, fill, seed), table, seed=seed)
    grid = sim.world.grid.copy()
    offsets, fired_total = (0, 0, 0), np.zeros(len(table.reactions), np.int64)
    for step in range(steps):
        assert sim.world.offsets == offsets
        grid, fired = reference.step(grid, seed, step, offsets)
        fired_total += fired
        sim.step()
        assert np.array_equal(sim.world.grid, grid), f"differs from the reference at step {step}"
        offsets = reference_offsets(seed, step + 1, offsets)
    ledger = sim.world.ledger
    # every firing consumes two reactants and makes two products
    assert ledger.consumed.sum() == 2 * fired_total.sum() == ledger.produced.sum()
    assert sim.balanced()


@pytest.fixture(scope="module")
def high_id_table():
    """The default table plus a user element of id 200: the walls' id is then 201, and words of
    cells hold bytes >= 128 (the kernel's signed 64-bit words must not care)."""
    import yaml
    document = yaml.safe_load(ELEMENTS.read_text())
    document["elements"].append({"id": 200, "name": "oil", "state": "liquid", "density": 1.5,
                                 "rules": ["gravity", "slide", "flow"], "color": [90, 70, 20]})
    return element_table_from_dict(document, source="high id table")


@pytest.mark.parametrize("shape, seed", [((9, 6, 20), 51), ((3, 5, 4), 52)])
def test_high_element_ids_equal_reference(high_id_table, shape, seed):
    # (3, 5, 4): every word of a cell column reaches past the floor or the ceiling
    assert high_id_table.wall >= 128
    assert_equals_reference_every_step(high_id_table, shape, 0.5, seed, steps=40)


def test_user_element_equals_reference(oil_table):
    reference = Reference(oil_table)
    sim = make_sim(random_grid((7, 6, 8), oil_table, 0.6, 9), oil_table, seed=9)
    grid = sim.world.grid.copy()
    for step in range(40):
        grid, _ = reference.step(grid, 9, step, sim.world.offsets)
        sim.step()
        assert np.array_equal(sim.world.grid, grid)


def test_partition_schedule():
    seed, offsets, flips = 12, (0, 0, 0), np.zeros(2)
    steps = 4000
    for step in range(1, steps + 1):
        new = next_offsets(seed, step, offsets)
        assert new == reference_offsets(seed, step, offsets)
        assert new[2] == step % 2, "z alternates every step"
        flips += [new[0] != offsets[0], new[1] != offsets[1]]
        offsets = new
    # x and y each keep their offset with probability 1/8
    assert np.all(np.abs(flips / steps - 7 / 8) < 0.02)


def test_storm_equals_reference_every_step_on_every_path(table):
    # matter in the upper part of the box, as in the benchmark's storm: most blocks are empty or
    # plain falls (the kernel's randomness-free paths), the rest take turns
    grid = random_grid((24, 9, 16), table, 0.3, 31)
    grid[:, :, :6] = 0
    grid[9:] = 0  # a third of the box stays empty: its tiles settle
    reference = Reference(table)
    for skip in (True, False):
        sim = make_sim(grid, table, seed=31, skip_settled=skip)
        expected = sim.world.grid.copy()
        for step in range(40):
            expected, _ = reference.step(expected, 31, step, sim.world.offsets)
            sim.step()
            assert np.array_equal(sim.world.grid, expected), f"differs at step {step}"
        paths = sim.block_paths()
        assert min(paths[p] for p in ("nothing", "fall", "general")) > 100, \
            f"every path is taken: {paths}"
        assert (paths["settled"] > 0) == skip, f"blocks are skipped only with skipping: {paths}"

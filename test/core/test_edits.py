"""Edit semantics and counts (interfaces.md, "Region parameters"); rejected edits change nothing."""

import numpy as np
import pytest

from cellworld_ros.core import EditError, box, cells, points, sphere
from worlds import make_sim

STONE, SAND, WATER = 1, 2, 3


@pytest.fixture
def sim(table):
    grid = np.zeros((10, 10, 10), np.uint8)  # voxel 0.1 m: the world spans [0, 1] m
    grid[:, :, 0] = STONE
    return make_sim(grid, table)


def test_box_selects_cells_whose_centre_is_inside_bounds_inclusive(sim):
    r = sim.spawn(box([0.05, 0.05, 0.15], [0.25, 0.15, 0.15]), "sand")  # centres on the bounds
    assert (r.changed, r.skipped, r.clipped) == (3 * 2, 0, 0)
    assert r.summary() == "changed=6 skipped=0 clipped=0"
    assert (sim.world.grid[0:3, 0:2, 1] == SAND).all()


def test_fill_skips_occupied_cells_replace_counts_what_it_removed(sim):
    r = sim.spawn(box([0, 0, 0], [1, 1, 0.15]), "sand")  # floor of stone plus a free layer
    assert (r.changed, r.skipped) == (100, 100)
    r = sim.spawn(box([0, 0, 0], [1, 1, 0.15]), "water", mode="replace")
    assert (r.changed, r.skipped) == (200, 0)
    ledger = sim.world.ledger
    assert ledger.removed[STONE] == 100 and ledger.removed[SAND] == 100
    r = sim.spawn(box([0, 0, 0], [1, 1, 0.05]), "water", mode="replace")
    assert (r.changed, r.skipped) == (0, 100), "already that element: skipped"
    assert sim.balanced()


def test_remove_all_or_one_element(sim):
    sim.spawn(box([0, 0, 0.1], [1, 1, 0.2]), "sand")
    # x centres 0.05 to 0.45 (bounds inclusive): 5 of 10 columns, 500 cells
    r = sim.remove(box([0, 0, 0], [0.45, 1, 1]), element="sand")
    assert (r.changed, r.skipped) == (50, 450), "another element is skipped"
    r = sim.remove(box([0, 0, 0], [0.45, 1, 1]))
    assert (r.changed, r.skipped) == (50, 450), "vacuum is skipped"
    assert sim.balanced()


def test_sphere_and_clipping(sim):
    r = sim.spawn(sphere([0.05, 0.05, 0.55], 0.2), "water")  # centred on a corner column
    # count by brute force over the lattice: centre within 0.2 m, inside or outside the world
    lattice = np.stack(np.meshgrid(*[np.arange(-5, 15)] * 3, indexing="ij"), -1).reshape(-1, 3)
    centres = (lattice + 0.5) * 0.1
    inside_ball = np.linalg.norm(centres - [0.05, 0.05, 0.55], axis=1) <= 0.2 + 1e-9
    in_world = np.all(lattice >= 0, axis=1) & np.all(lattice < 10, axis=1)
    assert r.changed == (inside_ball & in_world).sum()
    assert r.clipped == (inside_ball & ~in_world).sum()


def test_cells_and_points_count_duplicates_once(sim):
    r = sim.spawn(cells([1, 1, 5, 1, 1, 5, 2, 2, 5, 10, 0, 0, -1, 3, 3, -1, 3, 3]), "sand")
    assert (r.changed, r.skipped, r.clipped) == (2, 0, 2)
    # a point on a face belongs to the cell on its upper side
    r = sim.spawn(points([0.1, 0.1, 0.6, 0.15, 0.19, 0.65, 0.3, 0.3, 0.3, 5, 5, 5]), "water")
    assert (r.changed, r.skipped, r.clipped) == (2, 0, 1)
    assert sim.world.grid[1, 1, 6] == WATER and sim.world.grid[3, 3, 3] == WATER


@pytest.mark.parametrize("call, message", [
    (lambda s: s.spawn(box([2, 2, 2], [3, 3, 3]), "sand"), "wholly outside"),
    (lambda s: s.spawn(box([0, 0, 0], [1, 1, 1]), "vacuum"), "vacuum"),
    (lambda s: s.spawn(box([0, 0, 0], [1, 1, 1]), "unobtainium"), "unknown element"),
    (lambda s: s.spawn(box([0, 0, 0], [1, 1, 1]), "sand", mode="smash"), "unknown mode"),
    (lambda s: s.spawn(box([0, 0, 0], [1, 1, 1]), "sand", max_cells=999), "max_edit_cells=999"),
    (lambda s: s.remove(box([0, 0, 0], [1, 1, 1]), "vacuum"), "vacuum"),
    (lambda s: s.spawn(box([0.5, 0, 0], [0.4, 1, 1]), "sand"), "must not exceed"),
    (lambda s: s.spawn(box([0, 0, float("nan")], [1, 1, 1]), "sand"), "NaN or infinite"),
    (lambda s: s.spawn(sphere([0, 0, 0], float("inf")), "sand"), "NaN or infinite"),
    (lambda s: s.spawn(sphere([0, 0, 0], -1), "sand"), "radius must be >= 0"),
    (lambda s: s.spawn(cells([1, 2]), "sand"), "triples"),
    (lambda s: s.spawn(cells([1.5, 2, 3]), "sand"), "whole numbers"),
    (lambda s: s.spawn(points([]), "sand"), "triples"),
    (lambda s: s.spawn(box([0.31, 0.31, 0.31], [0.32, 0.32, 0.32]), "sand"), "selects no cell"),
    (lambda s: s.spawn(sphere([0, 0, 0], 1e6), "sand"), "too large"),
])
def test_a_rejected_edit_names_what_was_wrong_and_changes_nothing(sim, call, message):
    before_hash, before_ledger = sim.state_hash(), sim.world.ledger.copy()
    with pytest.raises(EditError, match=message):
        call(sim)
    assert sim.state_hash() == before_hash
    assert np.array_equal(sim.world.ledger.spawned, before_ledger.spawned)


def test_clear_removes_everything_and_books_it(sim):
    r = sim.clear()
    assert r.changed == 100 and not sim.world.grid.any() and sim.balanced()


def test_edits_wake_settled_regions(table):
    grid = np.zeros((24, 24, 24), np.uint8)
    grid[:, :, :4] = STONE
    sim = make_sim(grid, table)
    sim.step(64)  # everything is settled and cached as such
    sim.spawn(cells([12, 12, 20]), "sand")
    sim.step(30)
    assert sim.world.grid[12, 12, 4] == SAND, "the grain fell through a cached settled region"

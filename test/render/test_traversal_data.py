"""What the traversal derives from a grid before it casts a ray: the box of matter that rays are
clipped to and the blocks' distances to matter that rays jump by. A box that misses a cell of
matter, or a distance too large, makes rays pass through matter; a box larger than the matter
makes every ray near the ground walk further (the box is the cells', not the blocks')."""

import numpy as np
import pytest

from cellworld_ros.render.traversal import COARSE_SHIFT, MAX_SKIP, _skip_field, skip_distances


def derive(grid):
    block = 1 << COARSE_SHIFT
    field = np.empty(tuple(-(-n // block) for n in grid.shape), np.uint8)
    box = np.full(6, -7, np.int64)
    _skip_field(grid, COARSE_SHIFT, field, box)
    return field, box


def grids():
    rng = np.random.default_rng(3)
    out = []
    for shape in [(16, 16, 8), (13, 10, 7), (32, 32, 16), (5, 9, 3)]:
        for density in (0.002, 0.02, 0.3):
            out.append((rng.random(shape) < density).astype(np.uint8) * 3)
    one = np.zeros((13, 10, 7), np.uint8)
    one[6, 9, 1] = 2  # a single cell, off every block boundary
    floor = np.zeros((32, 32, 16), np.uint8)
    floor[:, :, :2] = 1
    floor[9:12, 17:20, 2:5] = 4  # a mound on a floor: the box's top is z = 5, not 8
    return [*out, one, floor]


@pytest.mark.parametrize("grid", grids(), ids=lambda g: f"{g.shape}-{int(g.astype(bool).sum())}")
def test_the_box_is_the_box_of_the_cells_holding_matter(grid):
    _, box = derive(grid)
    cells = np.argwhere(grid != 0)
    if cells.size == 0:
        assert (box == 0).all()
        return
    assert list(box) == [*cells.min(axis=0), *(cells.max(axis=0) + 1)]


def test_an_empty_grid_has_an_empty_box_and_every_block_far():
    field, box = derive(np.zeros((9, 8, 7), np.uint8))
    assert (box == 0).all() and (field == MAX_SKIP + 1).all()


@pytest.mark.parametrize("grid", grids()[:6], ids=lambda g: f"{g.shape}-{int(g.astype(bool).sum())}")
def test_each_blocks_distance_is_its_chebyshev_distance_to_matter_in_blocks(grid):
    field = skip_distances(grid)
    block = 1 << COARSE_SHIFT
    held = np.zeros(field.shape, bool)
    for i, j, k in np.argwhere(grid != 0):
        held[i // block, j // block, k // block] = True
    full = np.argwhere(held)
    for b in np.ndindex(field.shape):
        want = (MAX_SKIP + 1 if full.size == 0
                else min(MAX_SKIP + 1, int(np.abs(full - b).max(axis=1).min())))
        assert field[b] == want, b

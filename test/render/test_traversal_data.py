"""What the traversal derives from a grid before it casts a ray (the box of matter that rays are
clipped to, the blocks' distances to matter that rays jump by, a small world's summed-volume
table that a tile's rays march through air by), and the frames they give: every pixel the cell
a plain walk from the eye meets first. A box that misses a cell of matter, a distance too large
or a march past matter makes rays pass through matter; a box larger than the matter makes
every ray near the ground walk further (the box is the cells', not the blocks')."""

import math

import numba
import numpy as np
import pytest

from cellworld_ros.render import traversal
from cellworld_ros.render.camera import Intrinsics, Pose
from cellworld_ros.render.traversal import (COARSE_SHIFT, MAX_SKIP, BatchRenderer, _summed_volume,
                                            skip_distances)
from worlds import skip_data

VOXEL = 0.1


def _name(grid) -> str:
    return f"{grid.shape}-{int(grid.astype(bool).sum())}"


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


@pytest.mark.parametrize("grid", grids(), ids=_name)
def test_the_box_is_the_box_of_the_cells_holding_matter(grid):
    _, box = skip_data(grid)
    cells = np.argwhere(grid != 0)
    if cells.size == 0:
        assert (box == 0).all()
        return
    assert list(box) == [*cells.min(axis=0), *(cells.max(axis=0) + 1)]


def test_an_empty_grid_has_an_empty_box_and_every_block_far():
    field, box = skip_data(np.zeros((9, 8, 7), np.uint8))
    assert (box == 0).all() and (field == MAX_SKIP + 1).all()


@pytest.mark.parametrize("grid", grids()[:6], ids=_name)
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


@pytest.mark.parametrize("grid", grids()[:6], ids=_name)
def test_the_summed_volume_counts_the_cells_with_matter_below_each_corner(grid):
    sums = np.full(tuple(n + 1 for n in grid.shape), -1, np.int32)
    _summed_volume(grid, sums)
    want = np.zeros_like(sums)
    want[1:, 1:, 1:] = (grid != 0).cumsum(0).cumsum(1).cumsum(2)
    assert np.array_equal(sums, want)


@numba.njit
def _plain_walk(grid, eye, direction):
    """(t, element) of the first cell with matter on the ray eye + t direction, t >= 0, and the
    parameter where the ray enters it ((inf, 0): none): every cell it crosses from the eye on,
    one face at a time, without a box, a skip or a march."""
    n = grid.shape
    t0, t1 = 0.0, math.inf
    for a in range(3):
        if direction[a] != 0.0:
            ta, tb = (0 - eye[a]) / direction[a], (n[a] - eye[a]) / direction[a]
            t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
        elif not 0 <= eye[a] < n[a]:
            return math.inf, 0
    if t0 > t1:
        return math.inf, 0
    cell = np.empty(3, np.int64)
    step = np.empty(3, np.int64)
    t_next = np.empty(3)
    t_delta = np.empty(3)
    for a in range(3):
        cell[a] = min(max(int(math.floor(eye[a] + t0 * direction[a])), 0), n[a] - 1)
        step[a] = 1 if direction[a] > 0 else -1
        if direction[a] != 0.0:
            face = cell[a] + 1 if direction[a] > 0 else cell[a]
            t_next[a], t_delta[a] = (face - eye[a]) / direction[a], abs(1.0 / direction[a])
        else:
            t_next[a], t_delta[a] = math.inf, math.inf
    t = t0
    while True:
        e = grid[cell[0], cell[1], cell[2]]
        if e != 0:
            return t, e
        a = 0 if t_next[0] <= t_next[1] and t_next[0] <= t_next[2] else (
            1 if t_next[1] <= t_next[2] else 2)
        t = t_next[a]
        cell[a] += step[a]
        t_next[a] += t_delta[a]
        if not 0 <= cell[a] < n[a]:
            return math.inf, 0


def _plain_frame(grid, position, rotation, k: Intrinsics):
    """(depth, labels) of a frame by :func:`_plain_walk` (the eye in cells, the ray's
    direction in cells per unit of optical z)."""
    depth = np.full((k.height, k.width), np.inf)
    labels = np.zeros((k.height, k.width), np.uint8)
    for v in range(k.height):
        for u in range(k.width):
            d = rotation @ np.array([(u - k.cx) / k.f, (v - k.cy) / k.f, 1.0])
            depth[v, u], labels[v, u] = _plain_walk(grid, position, d)
    return depth, labels


def _worlds(table):
    rng = np.random.default_rng(8)
    stone, sand = table.id_of("stone"), table.id_of("sand")
    ground = np.zeros((32, 32, 16), np.uint8)
    ground[:, :, :2] = stone
    ground[9:14, 17:21, 2:5] = sand  # mounds on a floor, as the task worlds
    ground[22:24, 6:8, 2:4] = sand
    ground[5, 5, 9] = sand  # single cells in the air: a march must not step past them
    ground[27, 12, 3] = stone
    sparse = (rng.random((24, 20, 12)) < 0.004).astype(np.uint8) * sand
    thin = np.zeros((20, 20, 10), np.uint8)
    thin[10, :, :] = stone  # a wall one cell thick, with a hole
    thin[10, 9:11, 4:6] = 0
    odd = (rng.random((13, 10, 7)) < 0.05).astype(np.uint8) * stone  # sides of no whole block
    single = np.zeros((9, 11, 6), np.uint8)
    single[5, 2, 3] = sand
    return [ground, sparse, thin, odd, single, np.zeros((8, 8, 8), np.uint8)]


@pytest.fixture(params=["cells", "blocks"])
def tiles_march_by(request, monkeypatch):
    """The march a tile takes: by cells with a summed-volume table (the small worlds'), or by
    blocks (the large worlds', here forced on small ones)."""
    if request.param == "blocks":
        monkeypatch.setattr(traversal, "COMPARE_MAX_CELLS", 0)
    return request.param


@pytest.mark.parametrize("index", range(6))
def test_every_pixel_is_the_first_cell_a_plain_walk_from_the_eye_meets(table, index,
                                                                      tiles_march_by):
    # the eyes: on the ground and low (a task agent's), inside among the matter, above, and
    # outside looking in; off every cell plane, so that no ray runs exactly along an edge
    grid = _worlds(table)[index]
    size = np.array(grid.shape, float)
    rng = np.random.default_rng(index)
    k = Intrinsics(48, 40, 90.0)
    eyes = [size * [0.5, 0.5, 0.0] + [0.013, 0.027, 3.53], size * [0.3, 0.6, 0.5] + 0.011,
            size * [0.5, 0.5, 1.6] + 0.017, size * [-0.4, 1.3, 0.9] + 0.019]
    renderer = BatchRenderer()
    for n, eye in enumerate(eyes):
        for _ in range(4):
            look = rng.normal(size=3)
            if n == 3:
                look = size / 2 - eye + rng.normal(size=3) * 3
            pose = Pose.looking_at(eye * VOXEL, (eye + look) * VOXEL)
            rotation = pose.rotation()
            _, depth, labels = renderer.render(grid[None], (eye * VOXEL)[None], rotation[None],
                                               k, (0.0, 0.0, 0.0), VOXEL, table.colors)
            want_t, want = _plain_frame(grid, eye, rotation, k)
            wrong = np.argwhere(labels[0] != want)
            assert not wrong.size, (f"{tiles_march_by}: eye {eye}, pose {pose}: "
                                    f"{len(wrong)} labels, first {wrong[:3].tolist()}")
            hit = want != 0
            # the depth of a hit is where the ray enters its cell (metres: a cell is VOXEL)
            assert np.allclose(depth[0][hit], want_t[hit] * VOXEL, rtol=1e-5, atol=1e-7), (
                f"{tiles_march_by}: eye {eye}, pose {pose}: depths")
            assert np.isinf(depth[0][~hit]).all()

"""What the renderer keeps between frames, and the batch render: every frame bit for bit the
frame a renderer that keeps nothing gives."""

import math

import numpy as np
import pytest

from cellworld_ros.core.jit import max_threads, set_threads

from cellworld_ros.core.agents import new_row
from cellworld_ros.render.camera import Camera, Intrinsics, Pose, quaternion_from_rotation
from cellworld_ros.render.mount import (_LEVEL_OPTICAL, base_link, default_offset, mounted_pose,
                                        mounted_poses)
from cellworld_ros.render.scene import VoxelScene
from cellworld_ros.render.traversal import (FOLDED, FOLDED_FIELD, BatchRenderer,
                                            TraversalRenderer, _summed_volume, cameras_in_cells)
from worlds import make_sim, random_grid, skip_data

ORIGIN, VOXEL = (0.5, -1.0, 0.25), 0.1
SHAPE = (20, 16, 12)


def fresh_frame(grid, table, camera):
    """The frame of a renderer that has seen nothing before."""
    return TraversalRenderer().render(VoxelScene(grid.copy(), ORIGIN, VOXEL, table.colors),
                                      camera)


def assert_same(frame, rgb, depth, labels, where):
    assert np.array_equal(frame.rgb, rgb), where
    assert np.array_equal(frame.depth.view(np.uint32), depth.view(np.uint32)), where
    assert np.array_equal(frame.labels, labels), where


def sandbox(table):
    grid = np.zeros(SHAPE, np.uint8)
    grid[:, :, :2] = table.id_of("stone")
    grid[4:9, 3:12, 6:10] = table.id_of("sand")  # falls for several steps
    grid[12:15, 2:5, 2:5] = table.id_of("stone")  # (no liquid: a world that settles)
    return grid


def cameras(intrinsics):
    size = np.array(SHAPE) * VOXEL
    low = np.asarray(ORIGIN)
    return [Camera(intrinsics, Pose.looking_at(low + size * [1.3, 1.2, 1.1], low + size * 0.3)),
            Camera(intrinsics, Pose.looking_at(low + size * [0.1, 0.5, 0.4],
                                               low + size * [0.9, 0.45, 0.1]))]


def test_a_renderer_that_keeps_its_data_gives_the_frames_of_one_that_keeps_nothing(table):
    # a world that changes, then settles (same content under new versions), rendered from
    # two cameras in turn: the kept skip field, shadows and last frame must never show
    sim = make_sim(sandbox(table), table)
    sim.add_agent("digger", (14, 9, 2), yaw=math.pi)
    kept = TraversalRenderer()
    cams = cameras(Intrinsics(40, 30, 70.0))
    actions = ["forward", "dig", "noop", "turn_left", "place", "noop", "noop", "backward"]
    unchanged, last = 0, None
    for t in range(48):
        sim.act("digger", actions[t % len(actions)] if t < 28 else "noop")  # then it settles
        sim.step()
        grid = sim.world.grid
        unchanged += last is not None and np.array_equal(grid, last)
        last = grid.copy()
        # the version of the step; every fourth frame an unknown version (None)
        version = None if t % 4 == 3 else sim.world.step
        for camera in (cams[0], cams[0], cams[1], cams[0]):
            frame = kept.render(VoxelScene(grid, ORIGIN, VOXEL, table.colors, version), camera)
            want = fresh_frame(grid, table, camera)
            assert_same(want, frame.rgb, frame.depth, frame.labels, f"step {t}")
            frame.rgb[:] = 0  # the caller's arrays: the next frame does not share them
    assert unchanged >= 5, "steps that change nothing (a new version, the same grid) are seen"


def test_a_grid_changed_in_place_under_a_new_version_is_rendered_anew(table):
    grid = sandbox(table)
    renderer = TraversalRenderer()
    camera = cameras(Intrinsics(24, 18, 60.0))[0]
    renderer.render(VoxelScene(grid, ORIGIN, VOXEL, table.colors, 1), camera)
    grid[:, :, 10:] = table.id_of("stone")  # a lid over the world: shadows everywhere change
    frame = renderer.render(VoxelScene(grid, ORIGIN, VOXEL, table.colors, 2), camera)
    want = fresh_frame(grid, table, camera)
    assert_same(want, frame.rgb, frame.depth, frame.labels, "after the lid")


def test_a_frame_is_drawn_anew_when_its_colours_change_even_in_place(table):
    """The same grid and camera under other colours: new ones, the same ones as floats, and
    the caller's array changed in place between frames."""
    grid = sandbox(table)
    renderer = TraversalRenderer()
    camera = cameras(Intrinsics(24, 18, 60.0))[0]
    colors = table.colors.copy()
    sand = table.id_of("sand")
    rgb = {}
    for change in ("first", "as floats", "sand in place", "same again", "back"):
        if change == "as floats":
            colors = colors.astype(np.float64)
        if change == "sand in place":
            colors[sand] = (10, 200, 30)
        if change == "back":
            colors = table.colors
        frame = renderer.render(VoxelScene(grid, ORIGIN, VOXEL, colors, 1), camera)
        want = TraversalRenderer().render(VoxelScene(grid.copy(), ORIGIN, VOXEL, colors.copy()),
                                          camera)
        assert_same(want, frame.rgb, frame.depth, frame.labels, change)
        rgb[change] = frame.rgb.copy()
    assert not np.array_equal(rgb["sand in place"], rgb["as floats"]), "the sand is in view"
    assert np.array_equal(rgb["back"], rgb["first"])


def _derived_anew(grid):
    """The skip field, box and summed-volume table a renderer derives from ``grid``."""
    field, box = skip_data(grid)
    sums = np.zeros(tuple(n + 1 for n in grid.shape), np.int32)
    _summed_volume(grid, sums)
    return field, box, sums


def _edits(rng, grid, table):
    """Edits of a few cells each, of every kind a change can be to the derived data: matter
    that comes or goes (the box's sides, the corners, a block's last cell or first one), one
    element for another, and some larger than a few cells."""
    stone, sand = table.id_of("stone"), table.id_of("sand")
    nx, ny, nz = grid.shape
    for n in range(180):
        kind = n % 9
        if kind == 0:  # a body's step: two cells go, two come, one cell along
            x, y = int(rng.integers(0, nx - 1)), int(rng.integers(0, ny))
            z = int(rng.integers(0, nz - 1))
            if grid[x, y, z:z + 2].all() or not grid[x + 1, y, z:z + 2].any():
                grid[x + 1, y, z:z + 2], grid[x, y, z:z + 2] = grid[x, y, z:z + 2], 0
        elif kind == 1:  # the top of all matter goes (the box shrinks) or grows
            top = np.argwhere(grid)[:, 2].max() if grid.any() else 0
            cells = np.argwhere(grid[:, :, top])
            if cells.size and rng.random() < 0.7:
                x, y = cells[rng.integers(len(cells))]
                grid[x, y, top] = 0
            elif top + 1 < nz:
                grid[int(rng.integers(nx)), int(rng.integers(ny)), top + 1] = sand
        elif kind == 2:  # a corner of the grid
            grid[tuple(int(c) for c in rng.integers(0, 2, 3) * (np.array(grid.shape) - 1))] ^= stone
        elif kind == 3:  # one element for another
            cells = np.argwhere(grid)
            if cells.size:
                x, y, z = cells[rng.integers(len(cells))]
                grid[x, y, z] = sand if grid[x, y, z] != sand else stone
        elif kind == 4:  # a block's cells: all of them go, or the first comes
            bx, by, bz = (int(rng.integers(0, -(-n // 4))) for n in grid.shape)
            block = grid[4 * bx:4 * bx + 4, 4 * by:4 * by + 4, 4 * bz:4 * bz + 4]
            if block.any() and rng.random() < 0.6:
                for x, y, z in np.argwhere(block)[:30]:
                    block[x, y, z] = 0
            else:
                block[tuple(int(c) for c in rng.integers(0, block.shape))] = sand
        elif kind == 5:  # many cells at once (derived anew)
            grid[rng.random(grid.shape) < 0.01] = sand
        elif kind == 6 and grid.any():  # a spire on the top of all matter, then off it again:
            # the box's top side loses its last cell, whose block keeps matter below it
            top = np.argwhere(grid)[:, 2].max()
            cells = np.argwhere(grid[:, :, top])
            if len(cells) == 1 and top > 0 and grid[cells[0][0], cells[0][1], top - 1]:
                grid[cells[0][0], cells[0][1], top] = 0
            elif top + 1 < nz:
                x, y = cells[rng.integers(len(cells))]
                grid[x, y, top + 1] = stone
        else:  # a cell anywhere, either way
            x, y, z = (int(rng.integers(0, n)) for n in grid.shape)
            grid[x, y, z] = 0 if grid[x, y, z] else stone
        yield n


@pytest.mark.parametrize("start, shape", [("sandbox", SHAPE), ("empty", SHAPE), ("sparse", SHAPE),
                                          ("sparse", (19, 13, 11)), ("empty", (19, 13, 11))])
def test_data_kept_through_small_edits_are_the_data_derived_anew(table, start, shape):
    """A renderer that compares a small world's grid with the one it derived from folds a few
    changed cells into what it keeps (the box of matter, the blocks' distances, the
    summed-volume table) rather than deriving them anew: after every edit they must be what
    deriving gives, and so must the frames; and most edits are folded (a renderer that
    derived everything anew would pass the rest). A second shape cuts blocks at its sides and
    holds a number of cells that is not a multiple of 8."""
    rng = np.random.default_rng(32)
    grid = {"sandbox": sandbox(table), "empty": np.zeros(shape, np.uint8),
            "sparse": random_grid(shape, table, 0.01, 5)}[start]
    renderer = TraversalRenderer()
    cams = cameras(Intrinsics(24, 18, 60.0))
    resolved = []
    for n in _edits(rng, grid, table):
        camera = cams[n % 2]
        frame = renderer.render(VoxelScene(grid, ORIGIN, VOXEL, table.colors, n), camera)
        kept = renderer._batch
        resolved.append(int(kept._checks[0]))
        field, box, sums = _derived_anew(grid)
        assert np.array_equal(kept._coarse[0], field), f"edit {n}: the blocks' distances"
        assert np.array_equal(kept._boxes[0], box), f"edit {n}: the box {kept._boxes[0]} != {box}"
        assert np.array_equal(kept._sums[0], sums), f"edit {n}: the summed-volume table"
        want = fresh_frame(grid, table, camera)
        assert_same(want, frame.rgb, frame.depth, frame.labels, f"edit {n}")
    folded = sum(code in (FOLDED, FOLDED_FIELD) for code in resolved)
    assert folded >= len(resolved) // 2, f"{folded} of {len(resolved)} edits folded in"
    assert FOLDED in resolved and FOLDED_FIELD in resolved


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("side", ["low", "high"])
@pytest.mark.parametrize("plane", ["emptied", "kept"])
def test_a_side_of_the_box_shrinks_when_it_loses_its_last_cell(table, axis, side, plane):
    """Two cells of one block, next to each other across ``axis``; the one on the box's
    ``side`` goes (its block keeps the other). Where nothing else lies in its plane the box
    shrinks; where a cell of another block does, it stays."""
    grid = np.zeros(SHAPE, np.uint8)
    low, high = [8, 8, 8], [8, 8, 8]
    high[axis] += 1
    grid[tuple(low)] = grid[tuple(high)] = table.id_of("stone")
    gone = tuple(high if side == "high" else low)
    if plane == "kept":  # the same plane, another block
        other = list(gone)
        other[(axis + 1) % 3] -= 6
        grid[tuple(other)] = table.id_of("sand")
    renderer = TraversalRenderer()
    camera = cameras(Intrinsics(24, 18, 60.0))[0]
    renderer.render(VoxelScene(grid, ORIGIN, VOXEL, table.colors, 1), camera)
    grid[gone] = 0
    frame = renderer.render(VoxelScene(grid, ORIGIN, VOXEL, table.colors, 2), camera)
    field, box, sums = _derived_anew(grid)
    kept = renderer._batch
    assert np.array_equal(kept._boxes[0], box), f"the box {kept._boxes[0]}, derived {box}"
    assert np.array_equal(kept._coarse[0], field) and np.array_equal(kept._sums[0], sums)
    assert_same(fresh_frame(grid, table, camera), frame.rgb, frame.depth, frame.labels, "after")


@pytest.mark.parametrize("threads, parallel_loop", [(1, False), (2, False), (2, True)],
                         ids=["one thread", "two, a pool", "two, numba's loop"])
def test_the_batch_renders_every_world_as_its_own_renderer_would(table, threads,
                                                                 parallel_loop):
    if threads > max_threads():
        pytest.skip(f"needs {threads} threads")
    try:
        _every_world_as_its_own(table, BatchRenderer(parallel_loop), threads)
    finally:
        set_threads(max_threads())


def _every_world_as_its_own(table, batch, threads):
    """The batch on ``threads`` against each world's frame on one thread."""
    ids = [e.id for e in table.elements if e.id and e.name != "agent"]
    grids = np.stack([sandbox(table), random_grid(SHAPE, table, 0.05, seed=3, ids=ids),
                      np.zeros(SHAPE, np.uint8), random_grid(SHAPE, table, 0.3, seed=4)])
    intrinsics = Intrinsics(33, 25, 80.0)
    rng = np.random.default_rng(7)
    size = np.array(SHAPE) * VOXEL

    def pose():
        p = np.asarray(ORIGIN) + rng.random(3) * size * 1.4 - 0.2 * size
        return Pose.looking_at(p, np.asarray(ORIGIN) + size * rng.random(3))

    poses = [pose() for _ in grids]
    for round_ in range(4):
        if round_ == 1:
            grids[1, 5:9, 5:9, 3:6] = table.id_of("lava")  # one world changes
        if round_ == 2:
            poses[3] = pose()  # one camera moves
        if round_ == 3:
            grids[0] = grids[3]  # a world takes another's content
        positions = np.array([p.position for p in poses])
        rotations = np.array([p.rotation() for p in poses])
        out = (np.zeros((4, 25, 33, 3), np.uint8), np.zeros((4, 25, 33), np.float32),
               np.zeros((4, 25, 33), np.uint8))
        set_threads(threads)
        rgb, depth, labels = batch.render(grids, positions, rotations, intrinsics, ORIGIN, VOXEL,
                                          table.colors, *out)
        set_threads(1)  # the single frames on one thread: no share of theirs on another
        assert rgb is out[0] and depth is out[1] and labels is out[2]
        for b, p in enumerate(poses):
            want = fresh_frame(grids[b], table, Camera(intrinsics, p))
            assert_same(want, rgb[b], depth[b], labels[b], f"round {round_}, world {b}")


def test_the_batch_refuses_mismatched_cameras_naming_the_shapes(table):
    with pytest.raises(ValueError, match=r"one camera per world \(2\).*\(1, 3\)"):
        BatchRenderer().render(np.zeros((2, 4, 4, 4), np.uint8), np.zeros((1, 3)),
                               np.zeros((2, 3, 3)), Intrinsics(4, 4, 60.0), ORIGIN, VOXEL,
                               table.colors)
    # cameras in cells are read as they are: float64 and C-contiguous, one per world
    grids, intrinsics = np.zeros((2, 4, 4, 4), np.uint8), Intrinsics(4, 4, 60.0)
    for cams, rots in ((np.zeros((1, 3)), np.zeros((2, 3, 3))),
                       (np.zeros((2, 3), np.float32), np.zeros((2, 3, 3))),
                       (np.zeros((2, 3)), np.zeros((2, 3, 3), order="F"))):
        with pytest.raises(ValueError, match=r"one camera per world \(2\).*float64"):
            BatchRenderer().render_cells(grids, cams, rots, intrinsics, table.colors)


def reference_pose(state, voxel_size, origin):
    """The mounted pose computed from scratch (no cache): body frame, offset, orientation."""
    centre, body = base_link(state.cells[0], state.size, state.yaw, voxel_size, origin)
    offset = default_offset(state.size, state.front, state.yaw) * voxel_size
    return Pose.of(centre + body @ offset, quaternion_from_rotation(body @ _LEVEL_OPTICAL))


def test_mounted_poses_are_bit_for_bit_the_computed_ones(table):
    sim = make_sim(np.zeros((24, 24, 8), np.uint8), table)
    states = []
    for n, (yaw, size) in enumerate([(0.0, (1, 1, 2)), (math.pi / 2, (1, 1, 2)), (2.0, (2, 1, 3)),
                                     (-math.pi, (1, 2, 2)), (-math.pi / 2, (1, 1, 1)),
                                     (0.7, (2, 2, 2))]):
        states.append(sim.add_agent(f"a{n}", (2 + 3 * n, 3 + 2 * n, 1), yaw=yaw, size=size))
    rows = np.stack([new_row(s.cells[0], s.size, s.yaw, 0) for s in states])
    # the second time from the cache; then at another voxel size (the cache's key holds it)
    for voxel in (VOXEL, VOXEL, 0.25):
        positions, rotations = mounted_poses(rows, voxel, ORIGIN)
        cams, rots = mounted_poses(rows, voxel, ORIGIN, in_cells=True)
        want_cams, want_rots = cameras_in_cells(positions, rotations, ORIGIN, voxel)
        assert cams.tobytes() == want_cams.tobytes() and rots.tobytes() == want_rots.tobytes()
        for b, state in enumerate(states):
            want = reference_pose(state, voxel, ORIGIN)
            pose = mounted_pose(state, voxel, ORIGIN)
            assert pose == want
            assert positions[b].tolist() == list(want.position)
            assert np.array_equal(rotations[b], want.rotation())

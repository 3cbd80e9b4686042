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
from cellworld_ros.render.traversal import BatchRenderer, TraversalRenderer, cameras_in_cells
from worlds import make_sim, random_grid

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

"""The renderers: what a voxel at a known place looks like, the defined corner cases, and the
traversal held to the Open3D reference over scenes with every element and many poses."""

import numpy as np
import pytest

from cellworld_ros.render.camera import Camera, Intrinsics, Pose
from cellworld_ros.render.renderers import RENDERERS, make_renderer
from cellworld_ros.render.scene import VoxelScene
from cellworld_ros.render.shading import BACKGROUND

from worlds import random_grid

ORIGIN, VOXEL = (-1.0, 2.0, 0.5), 0.25


def scene_of(grid, table, version=None):
    return VoxelScene(grid, ORIGIN, VOXEL, table.colors, version)


def centre(cell):
    return np.asarray(ORIGIN) + (np.asarray(cell) + 0.5) * VOXEL


@pytest.fixture(scope="module", params=RENDERERS)
def renderer(request):
    return make_renderer(request.param)


def test_a_single_voxel_shows_where_the_camera_predicts(renderer, table):
    grid = np.zeros((16, 12, 10), np.uint8)
    cell = (11, 3, 4)
    grid[cell] = table.id_of("lava")
    scene = scene_of(grid, table)
    top = centre(cell) + [0, 0, VOXEL / 2]
    for position in ([1.7, 3.1, 3.0], [-3.0, 0.0, 4.0], [5.0, 6.0, 1.0]):
        cam = Camera(Intrinsics(81, 61, 50.0), Pose.looking_at(position, top))
        frame = renderer.render(scene, cam)
        u, v, depth = cam.project(centre(cell))
        u, v = int(round(u)), int(round(v))
        assert frame.labels[v, u] == table.id_of("lava")
        assert np.count_nonzero(frame.labels) == np.count_nonzero(np.isfinite(frame.depth))
        assert (frame.labels[0] == 0).all() and np.isinf(frame.depth[0]).all()
        assert (frame.rgb[0] == BACKGROUND).all()
        # the hit lies on the voxel's surface: within half a diagonal of its centre
        assert abs(frame.depth[v, u] - depth) <= VOXEL * np.sqrt(3) / 2


def test_depth_is_along_the_optical_axis_on_a_face_seen_square_on(renderer, table):
    grid = np.zeros((16, 16, 8), np.uint8)
    grid[:, :, :3] = table.id_of("sand")
    cam = Camera(Intrinsics(32, 24, 90.0), Pose.looking_at(centre((8, 8, 7)), centre((8, 8, 0))))
    frame = renderer.render(scene_of(grid, table), cam)
    assert (frame.labels == table.id_of("sand")).all()
    plane = ORIGIN[2] + 3 * VOXEL
    assert np.allclose(frame.depth, cam.pose.position[2] - plane, rtol=1e-6)


def test_a_camera_inside_matter_sees_that_matter_at_depth_zero(renderer, table):
    grid = random_grid((10, 10, 10), table, 0.5, seed=4)
    grid[5, 5, 5] = table.id_of("water")
    cam = Camera(Intrinsics(16, 12, 60.0), Pose.looking_at(centre((5, 5, 5)), [0, 0, 0]))
    frame = renderer.render(scene_of(grid, table), cam)
    assert (frame.labels == table.id_of("water")).all()
    assert (frame.depth == 0).all()
    assert (frame.rgb == frame.rgb[0, 0]).all()


def test_a_camera_outside_the_box_sees_its_boundary_faces(renderer, table):
    grid = np.full((6, 6, 6), table.id_of("stone"), np.uint8)
    grid[:, :, 5] = table.id_of("steam")
    position = [ORIGIN[0] - 5.0, ORIGIN[1] + 0.75, ORIGIN[2] + 0.75]
    cam = Camera(Intrinsics(40, 30, 40.0), Pose.looking_at(position, [10.0, position[1],
                                                                       position[2]]))
    frame = renderer.render(scene_of(grid, table), cam)
    hit = frame.labels != 0
    assert hit[15, 20] and not hit.all(), "the box fills the middle, not the whole view"
    assert np.allclose(frame.depth[hit], 5.0, rtol=1e-6), "the x = origin face, square on"
    assert set(np.unique(frame.labels[hit])) == {table.id_of("stone"), table.id_of("steam")}
    # looking along +x with +z up: the steam layer (top of the box) is at the top of the image
    rows = np.nonzero((frame.labels == table.id_of("steam")).any(axis=1))[0]
    assert rows.max() < np.nonzero(hit.any(axis=1))[0].mean()


@pytest.mark.parametrize("down", [True, False])
def test_looking_straight_along_z_has_world_y_up(renderer, table, down):
    grid = np.zeros((9, 9, 9), np.uint8)
    grid[8, 4, 4] = table.id_of("stone")  # +x of the centre
    grid[4, 8, 4] = table.id_of("sand")  # +y of the centre
    eye = centre((4, 4, 4)) + [0, 0, 3.0 if down else -3.0]
    cam = Camera(Intrinsics(61, 61, 90.0), Pose.looking_at(eye, centre((4, 4, 4))))
    frame = renderer.render(scene_of(grid, table), cam)
    stone = np.argwhere(frame.labels == table.id_of("stone")).mean(axis=0)  # (v, u)
    sand = np.argwhere(frame.labels == table.id_of("sand")).mean(axis=0)
    assert sand[0] < 30 and abs(sand[1] - 30) < 2, "world +y is image up"
    assert (stone[1] > 30) if down else (stone[1] < 30), "+x is right looking down, left up"


def _poses(shape, rng):
    """Poses inside and outside the box, along the axes and grazing faces (world units)."""
    size = np.array(shape) * VOXEL
    low, high = np.asarray(ORIGIN), np.asarray(ORIGIN) + size
    mid = (low + high) / 2
    poses = []
    for _ in range(6):  # inside, at random
        p = low + rng.random(3) * size
        poses.append(Pose.looking_at(p, p + rng.normal(size=3)))
    for _ in range(6):  # outside, looking in
        p = mid + rng.normal(size=3) * size * 1.5
        poses.append(Pose.looking_at(p, mid + rng.normal(size=3) * size * 0.2))
    for axis in range(3):  # along the axes, from outside and from inside
        for sign in (-1, 1):
            step = np.zeros(3)
            step[axis] = sign
            # (off cell planes and diagonals: a ray exactly along an edge may pick either face)
            p = mid - step * size * 1.2 + [0.013, 0.029, 0.041]
            poses.append(Pose.looking_at(p, p + step))
            poses.append(Pose.looking_at(mid + [0.031, 0.017, 0.007], mid + step))
    # grazing: the eye just above a cell plane, looking almost along it (an eye exactly on a
    # face of matter is degenerate: Open3D then reports a hit at distance 0 for every ray)
    p = low + np.array([0.3, 0.4, 0.0]) * size + [0.001, 0.002, 3 * VOXEL + 1e-3]
    poses.append(Pose.looking_at(p, p + [1.0, 0.7, -0.01]))
    poses.append(Pose.looking_at(low + [0, 0.5 * size[1], size[2]], high + [0, 0, -0.02]))
    return poses


def test_the_traversal_agrees_with_the_open3d_cast(table):
    rng = np.random.default_rng(11)
    ids = [e.id for e in table.elements if e.id]
    terrain = np.zeros((24, 20, 16), np.uint8)
    terrain[:, :, :4] = table.id_of("stone")
    terrain[6:18, 5:15, 4:9] = table.id_of("sand")
    terrain[:, :, 4:6][terrain[:, :, 4:6] == 0] = table.id_of("water")
    terrain[10:13, 8:11, 9:12] = table.id_of("lava")
    terrain[2:5, 2:5, 12:15] = table.id_of("steam")
    terrain[20:22, 3:5, 4:6] = table.id_of("agent")  # a body renders like any matter
    scenes = [random_grid((24, 20, 16), table, 0.08, seed=2, ids=ids), terrain,
              random_grid((13, 17, 11), table, 0.3, seed=5, ids=ids)]
    traversal, reference = make_renderer("traversal"), make_renderer("open3d")
    total = agree = rgb_agree = 0
    for number, grid in enumerate(scenes):
        assert set(ids) <= set(np.unique(grid)), "every element is in each scene"
        scene = scene_of(grid, table, version=number)
        for pose in _poses(grid.shape, rng):
            cam = Camera(Intrinsics(48, 36, 75.0), pose)
            a, b = traversal.render(scene, cam), reference.render(scene, cam)
            total += a.labels.size
            agree += int((a.labels == b.labels).sum())
            rgb_agree += int((a.rgb == b.rgb).all(axis=2).sum())
            both = (a.labels != 0) & (b.labels != 0)
            assert np.allclose(a.depth[both], b.depth[both], rtol=1e-4, atol=0), pose
            assert (np.isinf(a.depth) == (a.labels == 0)).all()
    assert agree / total >= 0.995, f"labels agree on {agree / total:.4%} of pixels"
    assert rgb_agree / total >= 0.99, f"colours agree on {rgb_agree / total:.4%} of pixels"


def test_a_changed_world_is_rendered_anew_under_a_new_version(renderer, table):
    grid = np.zeros((16, 16, 8), np.uint8)
    cam = Camera(Intrinsics(16, 16, 60.0), Pose.looking_at(centre((8, 8, 12)), centre((8, 8, 0))))
    assert not renderer.render(scene_of(grid, table, version=1), cam).labels.any()
    grid[:, :, 0] = table.id_of("sand")
    assert (renderer.render(scene_of(grid, table, version=2), cam).labels != 0).all()


def test_a_ray_leaving_the_box_beside_matter_sees_nothing(renderer, table):
    # matter along the x = 0 edge, low; the camera above it looks out through the x = 0 face:
    # every ray leaves the box above the matter, so nothing is hit (a traversal that jumps
    # through air past the box's face must not come back in onto the edge cells)
    grid = np.zeros((16, 16, 16), np.uint8)
    grid[0:2, :, 0:4] = table.id_of("stone")
    grid[15, 15, 15] = table.id_of("stone")  # the matter spans the whole box
    eye = np.asarray(ORIGIN) + np.array([1.0, 8.3, 9.0]) * VOXEL
    cam = Camera(Intrinsics(21, 21, 20.0), Pose.looking_at(eye, eye + [-1.0, 0.01, -1.2]))
    frame = renderer.render(scene_of(grid, table), cam)
    assert not frame.labels.any() and np.isinf(frame.depth).all()
    assert (frame.rgb == BACKGROUND).all()

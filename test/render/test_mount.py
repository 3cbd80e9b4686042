"""Cameras mounted on agents: the pose follows the body and looks along its yaw."""

import math

import numpy as np
import pytest

from cellworld_ros.render.camera import Camera, Intrinsics
from cellworld_ros.render.mount import base_link, mounted_pose
from cellworld_ros.render.scene import VoxelScene
from cellworld_ros.render.traversal import TraversalRenderer
from worlds import make_sim

SAND = 2


def test_the_default_mount_is_just_outside_the_top_cells_front_face_looking_along_yaw(table):
    sim = make_sim(np.zeros((10, 10, 6), np.uint8), table)
    state = sim.add_agent("eye", (3, 4, 1), yaw=0.0)
    pose = mounted_pose(state, 0.1, (0.0, 0.0, 0.0))
    x, y, z = pose.position
    assert x == pytest.approx(0.4, abs=0.002) and x > 0.4  # the face at x = 4 cells, outside
    assert (y, z) == pytest.approx((0.45, 0.25))  # the face's middle, the top cell's height
    assert np.allclose(pose.rotation()[:, 2], [1, 0, 0])  # optical z along yaw
    assert np.allclose(pose.rotation()[:, 1], [0, 0, -1])  # level: image down is world down
    state = sim.add_agent("turned", (6, 6, 1), yaw=2.0)
    turned = mounted_pose(state, 0.1, (0, 0, 0))
    # yaw is kept to 1/65536 of a turn
    assert np.allclose(turned.rotation()[:, 2], [math.cos(2.0), math.sin(2.0), 0], atol=1e-4)
    assert state.front == (0, 1)  # +y is nearest to 2 rad: the face at y = 7 cells
    assert turned.position[1] == pytest.approx(0.701) and turned.position[0] == pytest.approx(0.65)


def test_the_mount_follows_the_agent_and_sees_what_is_in_front(table):
    grid = np.zeros((12, 6, 6), np.uint8)
    grid[:, :, 0] = 1
    grid[8, :, 1:4] = SAND  # a wall of sand ahead
    sim = make_sim(grid, table)
    before = mounted_pose(sim.add_agent("walker", (2, 2, 1)), 0.1, (0, 0, 0))
    sim.act("walker", "forward")
    sim.step()
    after = mounted_pose(sim.agent("walker"), 0.1, (0, 0, 0))
    assert np.allclose(np.subtract(after.position, before.position), [0.1, 0, 0])
    camera = Camera(Intrinsics(9, 7, 60.0), after)
    frame = TraversalRenderer().render(
        VoxelScene(sim.world.grid, (0, 0, 0), 0.1, table.colors, None), camera)
    assert frame.labels[3, 4] == SAND  # the centre pixel: the sand wall, not the body
    assert frame.depth[3, 4] == pytest.approx(0.8 - after.position[0], abs=1e-6)


def test_an_offset_is_a_pose_in_the_body_frame(table):
    sim = make_sim(np.zeros((10, 10, 6), np.uint8), table)
    state = sim.add_agent("tilted", (3, 3, 1), yaw=math.pi / 2)
    origin, rotation = base_link(state.cells[0], state.size, state.yaw, 0.1, (0, 0, 0))
    assert np.allclose(origin, [0.35, 0.35, 0.1]) and np.allclose(rotation[:, 0], [0, 1, 0])
    down = [0.0, math.sin(math.pi / 8), 0.0, math.cos(math.pi / 8)]  # 45 degrees about body y
    pose = mounted_pose(state, 0.1, (0, 0, 0), offset_position=[0.1, 0.0, 0.3],
                        offset_orientation=down)
    assert np.allclose(pose.position, [0.35, 0.45, 0.4])  # 0.1 m along yaw (+y), 0.3 m up
    assert np.allclose(pose.rotation()[:, 2], [0, math.sqrt(0.5), -math.sqrt(0.5)])

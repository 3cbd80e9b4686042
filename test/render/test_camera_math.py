"""Intrinsics and poses: the pixel convention, look-at, quaternions and their errors."""

import math

import numpy as np
import pytest

from cellworld_ros.render.camera import (Camera, CameraError, Intrinsics, Pose,
                                         look_at_rotation, normalised_quaternion,
                                         quaternion_from_rotation, rotation_from_quaternion)


def test_intrinsics_follow_the_pixel_convention():
    k = Intrinsics(640, 480, 60.0)
    assert k.f == pytest.approx(320 / math.tan(math.radians(30)))
    assert (k.cx, k.cy) == (319.5, 239.5)
    assert np.array_equal(k.P()[:, :3], k.K()) and not k.P()[:, 3].any()


@pytest.mark.parametrize("width, height, fov", [(0, 10, 60.0), (10, -1, 60.0), (10, 10, 0.0),
                                                (10, 10, 180.0), (10, 10, math.nan)])
def test_bad_intrinsics_are_refused_with_their_value(width, height, fov):
    with pytest.raises(CameraError, match="size|fov_deg"):
        Intrinsics(width, height, fov)


def test_the_centre_ray_is_the_optical_axis_and_corners_span_the_field_of_view():
    cam = Camera(Intrinsics(5, 3, 90.0), Pose.looking_at([0, 0, 0], [1, 0, 0]))
    rays = cam.ray_directions()
    assert np.allclose(rays[1, 2], [1, 0, 0])
    # (width / 2) / f = tan(45 deg): the outer edge of the outer pixel is at 45 degrees
    edge = (cam.intrinsics.width / 2) / cam.intrinsics.f
    assert edge == pytest.approx(1.0)
    # looking along +x with +z up: image right is world -y, image down is world -z
    assert rays[1, 4, 1] < 0 and rays[2, 2, 2] < 0


def test_look_at_keeps_z_up_and_gives_a_proper_rotation():
    r = look_at_rotation([0, 0, 5], [3, 4, 0])
    assert np.allclose(r.T @ r, np.eye(3)) and np.linalg.det(r) == pytest.approx(1.0)
    assert np.allclose(r[:, 2], np.array([3, 4, -5]) / np.linalg.norm([3, 4, -5]))
    assert r[2, 0] == pytest.approx(0.0), "image x stays horizontal"
    assert r[2, 1] < 0, "image down points down in the world"


@pytest.mark.parametrize("down", [True, False])
def test_looking_straight_along_z_puts_world_y_up_in_the_image(down):
    target = [0, 0, -1] if down else [0, 0, 1]
    r = look_at_rotation([0, 0, 0], target)
    assert np.allclose(r[:, 1], [0, -1, 0]), "image down is world -y"
    assert np.allclose(r[:, 0], [1, 0, 0] if down else [-1, 0, 0])
    assert np.linalg.det(r) == pytest.approx(1.0)


def test_quaternions_round_trip_and_are_normalised():
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = normalised_quaternion(rng.normal(size=4))
        back = quaternion_from_rotation(rotation_from_quaternion(q))
        assert np.allclose(back, q) or np.allclose(back, -q)
    assert np.allclose(Pose.of([0, 0, 0], [0, 0, 0, 2]).orientation, [0, 0, 0, 1])


@pytest.mark.parametrize("position, orientation, match", [
    ([0, 0, math.nan], [0, 0, 0, 1], "position"),
    ([0, 0, 0], [0, 0, 0, 0], "zero quaternion"),
    ([0, 0, 0], [0, math.inf, 0, 1], "orientation"),
    ([0, 0], [0, 0, 0, 1], "position"),
])
def test_bad_poses_are_refused_naming_what_is_wrong(position, orientation, match):
    with pytest.raises(CameraError, match=match):
        Pose.of(position, orientation)


def test_look_at_the_camera_position_is_refused():
    with pytest.raises(CameraError, match="no direction"):
        Pose.looking_at([1, 2, 3], [1, 2, 3])


def test_project_inverts_the_pixel_rays():
    cam = Camera(Intrinsics(64, 48, 70.0), Pose.looking_at([1, 2, 3], [4, 1, 0]))
    rays = cam.ray_directions()
    point = np.array(cam.pose.position) + 2.5 * rays[10, 40]
    u, v, depth = cam.project(point)
    assert (u, v, depth) == (pytest.approx(40), pytest.approx(10), pytest.approx(2.5))

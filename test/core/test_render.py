"""The array views of a world: the packed point buffer and the isometric picture."""

import struct
import zlib

import numpy as np

from cellworld_ros.render.cloud import decode_points, point_buffer
from cellworld_ros.render.isometric import BACKGROUND, S, isometric, write_png


def test_point_buffer_holds_every_voxel_or_every_exposed_one(table):
    grid = np.zeros((5, 5, 5), np.uint8)
    grid[1:4, 1:4, 1:4] = 1  # a 3x3x3 cube: 26 exposed voxels around one hidden
    grid[0, 0, 0] = 5
    points = decode_points(point_buffer(grid, (1.0, 2.0, 3.0), 0.5, table.colors)[0])
    assert len(points) == 28
    steam = points[points["element"] == 5][0]
    assert (steam["x"], steam["y"], steam["z"]) == (1.25, 2.25, 3.25)
    assert steam["rgb"] == (215 << 16) | (225 << 8) | 235
    surface = decode_points(point_buffer(grid, (0, 0, 0), 1.0, table.colors, "surface")[0])
    assert len(surface) == 27 and not ((surface["x"] == 2.5) & (surface["y"] == 2.5)
                                        & (surface["z"] == 2.5)).any()


def test_isometric_picture_draws_a_voxel_in_its_colour_and_writes_a_png(tmp_path):
    image = isometric(np.array([[1, 1, 1]]), np.array([[200, 100, 50]], np.uint8), (3, 3, 3))
    drawn = np.argwhere((image != BACKGROUND).any(axis=2))
    assert len(drawn) == (2 * S) ** 2
    assert (image == [200, 100, 50]).all(axis=2).sum() == 2 * S * S, "the top face, unshaded"
    path = tmp_path / "world.png"
    write_png(path, image)
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])
    assert (height, width) == image.shape[:2]
    idat = data.index(b"IDAT")
    length = struct.unpack(">I", data[idat - 4:idat])[0]
    raw = zlib.decompress(data[idat + 4:idat + 4 + length])
    assert len(raw) == height * (1 + 3 * width)


def test_auto_points_are_all_voxels_up_to_the_limit_then_the_surface(table, monkeypatch):
    from cellworld_ros.render import cloud
    grid = np.full((6, 6, 6), table.id_of("stone"), np.uint8)
    surface = cloud.point_buffer(grid, (0, 0, 0), 1.0, table.colors, "surface")[1]
    assert surface == 6**3 - 4**3
    monkeypatch.setattr(cloud, "AUTO_ALL_MAX_VOXELS", 6**3)
    assert cloud.point_buffer(grid, (0, 0, 0), 1.0, table.colors, "auto")[1] == 6**3
    monkeypatch.setattr(cloud, "AUTO_ALL_MAX_VOXELS", 6**3 - 1)
    assert cloud.point_buffer(grid, (0, 0, 0), 1.0, table.colors, "auto")[1] == surface

"""``cellworld export``: files that load back in Open3D with the world's voxels and faces."""

from __future__ import annotations

import numpy as np
import open3d as o3d
import pytest

from cellworld_ros.client import Client, reason_counts
from cellworld_ros.core import World, load_element_table, save_snapshot

from cli_helpers import cellworld, start_node

NEIGHBOURS = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]


def naive_exposed_faces(grid: np.ndarray) -> int:
    """Faces of non-vacuum voxels on vacuum or on the world's boundary, one by one."""
    count = 0
    for i, j, k in np.argwhere(grid != 0):
        for di, dj, dk in NEIGHBOURS:
            n = (i + di, j + dj, k + dk)
            inside = all(0 <= n[a] < grid.shape[a] for a in range(3))
            count += not inside or grid[n] == 0
    return count


@pytest.fixture(scope="module")
def snapshot(tmp_path_factory):
    table = load_element_table("config/elements.yaml")
    rng = np.random.default_rng(3)
    grid = rng.choice([0, 0, 1, 2, 3, 4], size=(9, 7, 6)).astype(np.uint8)
    world = World.fresh(grid, table.size, voxel_size=0.25, origin=(1.0, -2.0, 0.5), seed=1)
    path = tmp_path_factory.mktemp("snap") / "mixed.npz"
    save_snapshot(path, world, table)
    return path, world, table


def expected_cloud(world, table):
    cells = np.argwhere(world.grid != 0)
    centres = (cells + 0.5) * world.voxel_size + np.array(world.origin)
    return centres, table.colors[world.grid[tuple(cells.T)]]


def sorted_rows(points: np.ndarray, colours: np.ndarray):
    order = np.lexsort(points.T[::-1])
    return points[order], colours[order]


def export(snapshot, tmp_path, suffix: str):
    """``cellworld export`` of the snapshot to ``world<suffix>``: (file, result, world, table)."""
    path, world, table = snapshot
    out = tmp_path / f"world{suffix}"
    result = cellworld("export", str(path), "-o", str(out))
    assert result.returncode == 0, result.stderr
    return out, result, world, table


@pytest.mark.parametrize("suffix", [".ply", ".pcd"])
def test_point_cloud_loads_back_with_every_voxel_and_colour(snapshot, tmp_path, suffix):
    out, _, world, table = export(snapshot, tmp_path, suffix)
    cloud = o3d.io.read_point_cloud(str(out))
    centres, colours = expected_cloud(world, table)
    got_points, got_colours = sorted_rows(np.asarray(cloud.points), np.asarray(cloud.colors))
    want_points, want_colours = sorted_rows(centres, colours)
    assert len(got_points) == int((world.grid != 0).sum())
    np.testing.assert_allclose(got_points, want_points, atol=1e-6)
    np.testing.assert_array_equal(np.round(got_colours * 255).astype(np.uint8), want_colours)


@pytest.mark.parametrize("suffix", [".obj", ".gltf"])
def test_mesh_has_two_triangles_per_exposed_face_in_element_colours(snapshot, tmp_path, suffix):
    out, result, world, table = export(snapshot, tmp_path, suffix)
    mesh = o3d.io.read_triangle_mesh(str(out))
    faces = naive_exposed_faces(world.grid)
    assert len(mesh.triangles) == 2 * faces
    assert f"{faces} exposed faces" in result.stdout
    colours = {tuple(c) for c in np.round(np.asarray(mesh.vertex_colors) * 255).astype(int)}
    present = {tuple(int(v) for v in table.colors[e]) for e in np.unique(world.grid) if e}
    assert colours == present
    lo, hi = np.asarray(mesh.vertices).min(axis=0), np.asarray(mesh.vertices).max(axis=0)
    np.testing.assert_allclose(lo, np.array(world.origin), atol=1e-6)
    assert np.all(hi <= np.array(world.origin) + np.array(world.shape) * 0.25 + 1e-6)


def test_export_usage_errors_and_refusals(snapshot, tmp_path):
    path, _, _ = snapshot
    assert cellworld("export", "-o", str(tmp_path / "a.ply")).returncode == 2
    result = cellworld("export", str(path), "-o", str(tmp_path / "a.glb"))
    assert result.returncode == 2 and ".ply" in result.stderr
    taken = tmp_path / "taken.ply"
    taken.write_text("keep me")
    result = cellworld("export", str(path), "-o", str(taken))
    assert result.returncode == 1 and "exists already" in result.stderr
    assert taken.read_text() == "keep me"
    result = cellworld("export", "no_such_snapshot", "--worlds-dir", str(tmp_path), "-o",
                       str(tmp_path / "b.ply"))
    assert result.returncode == 1 and "no snapshot 'no_such_snapshot'" in result.stderr


def test_live_export_is_the_running_world(tmp_path):
    with start_node(tmp_path / "worlds") as process, Client() as client:
        r = client.edit("/cellworld/spawn", box=[0.2, 0.2, 0.2, 0.5, 0.5, 0.5], element="lava")
        assert reason_counts(r.reason)[0] == 27
        out = tmp_path / "live.ply"
        result = cellworld("export", "--live", "-o", str(out))
        process.stop()
    assert result.returncode == 0, result.stderr
    cloud = o3d.io.read_point_cloud(str(out))
    assert len(cloud.points) == 3 * 3 * 3  # centres 0.25, 0.35, 0.45 on each axis
    lava = load_element_table("config/elements.yaml").colors[4]
    np.testing.assert_array_equal(
        np.unique(np.round(np.asarray(cloud.colors) * 255).astype(np.uint8), axis=0), [lava])

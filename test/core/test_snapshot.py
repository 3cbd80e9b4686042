"""Snapshots: a round trip restores the state exactly; a bad file is refused clearly."""

import json
import zipfile

import numpy as np
import pytest

from cellworld_ros.core import SnapshotError, Simulation, load_snapshot, save_snapshot, state_hash
from worlds import make_sim, random_grid


@pytest.fixture
def saved(tmp_path, table):
    sim = make_sim(random_grid((12, 10, 8), table, 0.4, 1), table, seed=5)
    sim.step(37)
    path = tmp_path / "world.npz"
    digest = save_snapshot(path, sim.world, table, scene="test")
    return sim, path, digest


def test_round_trip_restores_grid_step_seed_offsets_ledger(saved, table):
    sim, path, digest = saved
    world, loaded_table, header = load_snapshot(path)
    assert state_hash(world) == digest == sim.state_hash()
    assert (world.step, world.seed, world.offsets) == (37, 5, sim.world.offsets)
    assert loaded_table.same_as(table) and header["scene"] == "test"
    # and it continues exactly as the original would have
    resumed = Simulation(world, loaded_table)
    resumed.step(50)
    sim.step(50)
    assert resumed.state_hash() == sim.state_hash() and resumed.balanced()


def test_saving_over_a_name_replaces_it_atomically(saved, table):
    sim, path, first = saved
    sim.step(3)
    second = save_snapshot(path, sim.world, table)
    assert second != first and state_hash(load_snapshot(path)[0]) == second
    assert [p.name for p in path.parent.iterdir()] == ["world.npz"], "no temporary file left"


def _rewrite(path, **changes):
    with np.load(path) as archive:
        contents = {k: archive[k] for k in archive.files}
    header = json.loads(contents["header"].tobytes())
    for key, value in changes.items():
        if key == "grid":
            contents["grid"] = value
        else:
            header[key] = value
    contents["header"] = np.frombuffer(json.dumps(header).encode(), np.uint8)
    np.savez(path, **contents)


@pytest.mark.parametrize("damage, message", [
    (lambda p: p.write_bytes(p.read_bytes()[: len(p.read_bytes()) // 2]), "corrupt or truncated"),
    (lambda p: p.write_bytes(b"\x00" * 100), "corrupt or truncated"),
    (lambda p: p.write_text("grid: [1, 2, 3]\n"), "corrupt or truncated"),
    (lambda p: _rewrite(p, version=99), "format version 99"),
    (lambda p: _rewrite(p, format="something-else"), "not a cellworld snapshot"),
    (lambda p: _rewrite(p, step=1000), "state hash does not match"),
    (lambda p: _rewrite(p, grid=np.full((12, 10, 8), 77, np.uint8)), "element ids \\[77\\]"),
    (lambda p: _rewrite(p, elements={"elements": []}), "element table invalid"),
    (lambda p: _rewrite(p, offsets=[0, 2, 1]), "partition offsets"),
])
def test_a_damaged_snapshot_is_refused_with_a_clear_error(saved, damage, message):
    _, path, _ = saved
    damage(path)
    with pytest.raises(SnapshotError, match=message):
        load_snapshot(path)


def test_a_foreign_zip_is_refused(tmp_path):
    path = tmp_path / "foreign.npz"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("readme.txt", "hello")
    with pytest.raises(SnapshotError, match="not a"):
        load_snapshot(path)


def test_a_missing_snapshot_is_named(tmp_path):
    with pytest.raises(SnapshotError, match="no such snapshot"):
        load_snapshot(tmp_path / "nothing.npz")

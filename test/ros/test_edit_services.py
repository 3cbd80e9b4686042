"""Editing and persistence by service call, from another process (interfaces.md)."""

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterEvent
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

from cellworld_ros.client import NodeProcess, reason_counts, reason_value
from cellworld_ros.render.cloud import decode_points
from cellworld_ros.ros.node import EDITS_QOS

SAND = 2


@pytest.fixture(scope="module")
def node(tmp_path_factory):
    worlds = tmp_path_factory.mktemp("worlds")
    with NodeProcess({"scene": "empty_box", "start_paused": True, "worlds_dir": str(worlds),
                      "max_edit_cells": 50000, "points_rate_hz": 50.0}) as process:
        process.worlds = worlds
        yield process


def state_hash(client):
    reply = client.edit("/cellworld/step_simulation", stepz=0)  # refused: reads nothing
    assert not reply.successful
    diag = client.wait_for(client.collect("/diagnostics", DiagnosticArray, qos=10), timeout=5)
    return {kv.key: kv.value for kv in diag.status[0].values}


def cloud_at(client, clouds, step):
    """The first cloud of step ``step`` or later (stamps are step * 0.05 s)."""
    return client.wait_for(clouds, where=lambda c: c.header.stamp.sec * 10**9
                           + c.header.stamp.nanosec >= round(step * 0.05e9) - 1000)


def sand_heights(cloud):
    p = decode_points(np.frombuffer(bytes(cloud.data), np.uint8))
    return p["z"][p["element"] == SAND]


def test_spawn_in_mid_air_falls_then_remove_clear_reset(node, client):
    edits = client.collect("/cellworld/edits", ParameterEvent, qos=EDITS_QOS)
    clouds = client.collect("/cellworld/points", PointCloud2)
    # empty_box: 64 x 64 x 32 cells of 0.1 m
    r = client.edit("/cellworld/spawn", box=[1.0, 1.0, 2.5, 1.5, 1.5, 2.9], element="sand")
    assert r.successful, r.reason
    assert reason_counts(r.reason) == (5 * 5 * 4, 0, 0)
    r = client.edit("/cellworld/spawn", sphere=[4.0, 4.0, 2.5, 0.25], element="sand")
    assert r.successful and reason_counts(r.reason)[0] > 0
    sand = 100 + reason_counts(r.reason)[0] + 2  # the box, the sphere, a cell and a point
    r = client.edit("/cellworld/spawn", cells=[10, 10, 30, 10, 10, 30, 70, 0, 0], element="sand")
    assert reason_counts(r.reason) == (1, 0, 1), r.reason
    r = client.edit("/cellworld/spawn", points=[2.05, 2.05, 3.05, 2.05, 2.05, 3.05], element="sand")
    assert reason_counts(r.reason) == (1, 0, 0)
    # fill skips what is there; replace counts it
    r = client.edit("/cellworld/spawn", box=[1.0, 1.0, 2.5, 1.5, 1.5, 2.9], element="sand")
    assert reason_counts(r.reason) == (0, 100, 0)
    r = client.edit("/cellworld/spawn", box=[1.0, 1.0, 2.5, 1.5, 1.5, 2.9], element="water",
                    mode="replace")
    assert reason_counts(r.reason) == (100, 0, 0)
    r = client.edit("/cellworld/spawn", box=[1.0, 1.0, 2.5, 1.5, 1.5, 2.9], element="sand",
                    mode="replace")
    assert reason_counts(r.reason) == (100, 0, 0)
    before = sand_heights(client.wait_for(clouds, where=lambda c: sand_heights(c).size == sand))
    step = int(reason_value(client.edit("/cellworld/step_simulation", steps=40).reason, "step"))
    after = sand_heights(cloud_at(client, clouds, step))
    assert after.size == before.size and after.mean() < before.mean() - 1.0, "the sand fell"
    r = client.edit("/cellworld/remove", box=[0, 0, 0, 3.0, 3.0, 3.2], element="water")
    assert reason_counts(r.reason)[0] == 0
    r = client.edit("/cellworld/remove", box=[0.0, 0.0, 0.0, 2.0, 2.0, 3.2])
    removed = reason_counts(r.reason)[0]
    assert removed >= 100
    cleared = client.call("/cellworld/clear", Trigger)
    assert cleared.success and reason_counts(cleared.message)[0] == before.size - removed
    infos = client.collect("/cellworld/world_info", String)
    client.wait_for(infos)  # the latched one
    reset = client.call("/cellworld/reset_simulation", Trigger)
    assert reset.success and reason_value(reset.message, "step") == "0"
    client.wait_for(infos, count=2)  # reset republishes the world's description
    # ~/edits carries each applied change, in order, with its counts and hash
    events = client.wait_for(edits, count=11, timeout=10)
    assert [e.node for e in events] == ["spawn"] * 7 + ["remove", "remove", "clear",
                                                          "reset_simulation"]
    first = {p.name: p for p in events[0].changed_parameters}
    assert first["changed"].value.integer_value == 100 and first["step"].value.integer_value == 0
    assert len(first["state_hash"].value.string_value) == 32
    assert [p.name for p in events[0].new_parameters] == ["box", "element"]
    values = state_hash(client)
    assert values["ledger_balanced"] == "True"


def test_save_change_load_restores_the_state(node, client):
    infos = client.collect("/cellworld/world_info", String)
    client.edit("/cellworld/spawn", box=[0, 0, 0, 6.4, 6.4, 0.5], element="stone")
    saved = client.edit("/cellworld/save_world", name="flat")
    assert saved.successful, saved.reason
    digest = reason_value(saved.reason, "state_hash")
    client.edit("/cellworld/step_simulation", steps=5)
    client.edit("/cellworld/remove", box=[0, 0, 0, 3, 3, 3])
    assert "flat" in client.call("/cellworld/list_worlds", Trigger).message.splitlines()
    loaded = client.edit("/cellworld/load_world", name="flat")
    assert loaded.successful and reason_value(loaded.reason, "state_hash") == digest
    info = client.wait_for(infos, where=lambda m: "snapshot" in m.data)
    assert digest in info.data
    # saving under an existing name replaces it
    client.edit("/cellworld/step_simulation", steps=2)
    again = client.edit("/cellworld/save_world", name="flat")
    assert reason_value(again.reason, "state_hash") != digest


def _hash_now(client):
    return reason_value(client.edit("/cellworld/save_world", name="probe").reason, "state_hash")


def test_bad_snapshots_are_refused_and_change_nothing(node, client, tmp_path):
    import shutil

    import yaml

    from cellworld_ros.client import ROOT
    from cellworld_ros.core import World, element_table_from_dict, load_element_table, save_snapshot
    client.edit("/cellworld/save_world", name="good")
    good = node.worlds / "good.npz"
    corrupt = node.worlds / "corrupt.npz"
    corrupt.write_bytes(good.read_bytes()[:200])
    table = load_element_table(ROOT / "config" / "elements.yaml")
    small = np.zeros((8, 8, 8), np.uint8)
    save_snapshot(node.worlds / "small.npz", World.fresh(small, table.size), table)
    document = yaml.safe_load((ROOT / "config" / "elements.yaml").read_text())
    document["elements"].append({"id": 7, "name": "oil", "state": "liquid", "density": 1.5,
                                 "rules": ["gravity", "slide", "flow"], "color": [1, 2, 3]})
    oily = element_table_from_dict(document)
    grid = np.zeros((64, 64, 32), np.uint8)
    save_snapshot(node.worlds / "oily.npz", World.fresh(grid, oily.size), oily)
    shutil.copy(good, node.worlds / "renamed.npz")
    before = _hash_now(client)
    for name, message in (("corrupt", "corrupt or truncated"), ("small", "[8, 8, 8]"),
                          ("oily", "another element table"), ("missing", "no such snapshot"),
                          ("../etc/passwd", "invalid snapshot name"),
                          ("/tmp/x", "invalid snapshot name")):
        r = client.edit("/cellworld/load_world", name=name)
        assert not r.successful and message in r.reason, (name, r.reason)
        assert _hash_now(client) == before
    assert client.edit("/cellworld/load_world", name="renamed").successful


def test_bad_requests_get_a_reason_and_change_nothing(node, client):
    before = _hash_now(client)
    cases = [
        ("spawn", {"box": [0, 0, 0, 1, 1, 1]}, "needs element"),
        ("spawn", {"box": [0, 0, 0, 1, 1, 1], "element": "vacuum"}, "vacuum"),
        ("spawn", {"box": [0, 0, 0, 1, 1, 1], "element": "gold"}, "unknown element 'gold'"),
        ("spawn", {"box": [20, 20, 20, 21, 21, 21], "element": "sand"}, "wholly outside"),
        ("spawn", {"box": [0, 0, 0, 1, 1, 1], "sphere": [1, 1, 1, 1], "element": "sand"}, "2 regions"),
        ("spawn", {"element": "sand"}, "no region"),
        ("spawn", {"box": [0, 0, 0, 1, 1], "element": "sand"}, "box needs 6 numbers"),
        ("spawn", {"box": [0, 0, 0, 1, 1, float("nan")], "element": "sand"}, "NaN or infinite"),
        ("spawn", {"points": [0, 0, float("inf")], "element": "sand"}, "NaN or infinite"),
        ("spawn", {"box": [0, 0, 0, 6.4, 6.4, 3.2], "element": "sand"}, "max_edit_cells=50000"),
        ("spawn", {"box": [0, 0, 0, 1, 1, 1], "element": "sand", "mode": "melt"}, "unknown mode"),
        ("spawn", {"box": [0, 0, 0, 1, 1, 1], "element": "sand", "colour": "red"}, "unknown parameter 'colour'"),
        ("spawn", {"box": "everywhere", "element": "sand"}, "'box' must be double[] or integer[]"),
        ("spawn", {"cells": [1.0, 2.0, 3.0], "element": "sand"}, "'cells' must be integer[]"),
        ("remove", {"box": [0, 0, 0, 1, 1, 1], "element": "vacuum"}, "vacuum"),
        ("remove", {"cells": [1, 2]}, "triples"),
        ("save_world", {"name": "a/b"}, "invalid snapshot name"),
        ("save_world", {"name": ".."}, "invalid snapshot name"),
        ("save_world", {}, "needs name"),
        ("load_world", {"name": 5}, "'name' must be string"),
    ]
    for service, params, message in cases:
        r = client.edit(f"/cellworld/{service}", **params)
        assert not r.successful, (service, params)
        assert message in r.reason, (service, params, r.reason)
    assert _hash_now(client) == before


def test_running_node_takes_edits_between_steps(node, client):
    assert client.call("/cellworld/set_paused", SetBool, SetBool.Request(data=False)).success
    try:
        for _ in range(20):
            r = client.edit("/cellworld/spawn", cells=[5, 5, 31], element="water")
            assert r.successful
    finally:
        client.call("/cellworld/set_paused", SetBool, SetBool.Request(data=True))
    assert state_hash(client)["ledger_balanced"] == "True"

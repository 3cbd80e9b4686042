"""The benchmark command keeps what it measured when a group fails, and says where rows come from."""

import json

import pytest

from cellworld_ros.tools import bench


def _row(bench_name, group, cpu="Test CPU", date="2026-01-01", **figures):
    return {"bench": bench_name, "size": 8, "scene": "s", "threads": 2, **figures,
            "machine": {"cores": 2, "cpu": cpu, "python": "3.12"}, "date": date, "group": group}


@pytest.fixture
def results(tmp_path):
    path = tmp_path / "results.json"
    path.write_text(json.dumps([_row("step", "step", steps_per_s=1.0, date="2000-01-01"),
                                _row("step", "settled", steps_per_s=2.0, date="2000-01-01"),
                                _row("cloud", "node", ms=3.0, date="2000-01-01")]))
    return path


def test_a_failing_group_keeps_the_other_groups_rows_and_exits_1(results, monkeypatch):
    monkeypatch.setattr(bench, "step_rows", lambda sizes, table: [
        {k: v for k, v in _row("step", "step", steps_per_s=10.0).items() if k != "group"}])

    def broken(size, table):
        raise RuntimeError("the scene would not settle")
    monkeypatch.setattr(bench, "settled_rows", broken)
    code = bench.main(["cellworld_bench", "--only", "step", "--only", "settled",
                       "--output", str(results), "--no-readme"])
    assert code == 1
    rows = json.loads(results.read_text())
    by_group = {r["group"]: r for r in rows}
    assert by_group["step"]["steps_per_s"] == 10.0      # measured now
    assert by_group["settled"]["steps_per_s"] == 2.0    # the failed group's earlier row, kept
    assert by_group["node"]["ms"] == 3.0                # a group not asked for, untouched
    assert not list(results.parent.glob("*.partial"))   # written atomically, nothing left over


def test_the_table_names_every_host_and_date_its_rows_come_from():
    rows = [_row("step", "step", cpu="Host A", date="2026-12-15", steps_per_s=1.0),
            _row("step", "step", cpu="Host A", date="2026-12-15", steps_per_s=1.0),
            _row("cloud", "node", cpu="Host B", date="2026-12-16", ms=3.0)]
    first = bench.table_markdown(rows).splitlines()[0]
    assert "2 cores (Host A), 2026-12-15; 2 cores (Host B), 2026-12-16" in first

"""The benchmark command keeps what it measured when a group fails, and says where rows come from."""

import json

import pytest

from cellworld_ros.tools import bench


def _row(bench_name, group, cpu="Test CPU", cores=2, date="2026-01-01", **figures):
    return {"bench": bench_name, "size": 8, "scene": "s", "threads": 2, **figures,
            "machine": {"cores": cores, "cpu": cpu, "python": "3.12"}, "date": date,
            "group": group}


def _measured(bench_name, **figures):
    """A row as a group's runner returns it (main adds the group)."""
    row = _row(bench_name, None, **figures)
    del row["group"]
    return row


@pytest.fixture
def results(tmp_path):
    path = tmp_path / "results.json"
    path.write_text(json.dumps([_row("step", "step", steps_per_s=1.0, date="2000-01-01"),
                                _row("step", "settled", steps_per_s=2.0, date="2000-01-01"),
                                _row("cloud", "node", ms=3.0, date="2000-01-01"),
                                _row("old", "a_group_since_removed", ms=4.0)]))
    return path


def test_a_failing_group_keeps_the_other_groups_rows_and_exits_1(results, monkeypatch):
    monkeypatch.setattr(bench, "step_rows", lambda sizes, table: [_measured("step",
                                                                            steps_per_s=10.0)])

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
    assert by_group["a_group_since_removed"]["ms"] == 4.0
    assert not list(results.parent.glob("*.partial"))   # written by rename, nothing left over


def test_a_stopped_run_keeps_the_groups_it_finished(results, monkeypatch):
    monkeypatch.setattr(bench, "step_rows", lambda sizes, table: [_measured("step",
                                                                            steps_per_s=10.0)])

    def stopped(size, table):
        raise KeyboardInterrupt  # Ctrl-C during the second group
    monkeypatch.setattr(bench, "settled_rows", stopped)
    with pytest.raises(KeyboardInterrupt):
        bench.main(["cellworld_bench", "--only", "step", "--only", "settled",
                    "--output", str(results), "--no-readme"])
    by_group = {r["group"]: r for r in json.loads(results.read_text())}
    assert by_group["step"]["steps_per_s"] == 10.0
    assert by_group["settled"]["steps_per_s"] == 2.0


def test_an_unreadable_results_file_does_not_stop_a_run(tmp_path, monkeypatch):
    path = tmp_path / "results.json"
    path.write_text('[{"bench": "step", "si')  # cut short
    monkeypatch.setattr(bench, "step_rows", lambda sizes, table: [_measured("step",
                                                                            steps_per_s=10.0)])
    assert bench.main(["cellworld_bench", "--only", "step", "--output", str(path),
                       "--no-readme"]) == 0
    assert [r["steps_per_s"] for r in json.loads(path.read_text())] == [10.0]


def test_the_table_names_every_host_and_date_its_rows_come_from():
    rows = [_row("cloud", "node", cpu="AMD EPYC 7763", date="2026-12-16", ms=3.0),
            _row("step", "step", cpu="AMD EPYC", date="2026-12-15", steps_per_s=1.0),
            _row("step", "step", cpu="AMD EPYC", date="2026-12-14", steps_per_s=1.0),
            _row("step", "step", cpu="AMD EPYC", cores=4, date="2026-12-13", steps_per_s=1.0),
            _row("step", "step", cpu="AMD EPYC", cores=4, date="2026-12-13", steps_per_s=1.0),
            _row("step", "step", cpu="AMD EPYC", cores=4, date="2026-12-13", steps_per_s=1.0)]
    first = bench.table_markdown(rows).splitlines()[0]
    assert ("on 4 cores (AMD EPYC), 2026-12-13; 2 cores (AMD EPYC), 2026-12-14, 2026-12-15; "
            "2 cores (AMD EPYC 7763), 2026-12-16; target") in first


def test_a_full_run_drops_rows_of_groups_it_no_longer_has(results, monkeypatch):
    for name in bench.GROUP_ORDER:  # every group measures nothing, quickly
        monkeypatch.setattr(bench, {"step": "step_rows", "settled": "settled_rows",
                                    "large": "large_rows", "startup": "startup_rows",
                                    "node": "node_rows", "soak": "soak_rows",
                                    "camera": "camera_rows", "record": "_record_rows",
                                    "live_view": "_live_view_rows", "agents": "agents_rows",
                                    "agents_node": "agents_node_rows",
                                    "envs": "envs_rows"}[name],
                            lambda *args, **kwargs: [])
    monkeypatch.setattr(bench, "camera_node_rows", lambda: [])
    assert bench.main(["cellworld_bench", "--output", str(results), "--no-readme"]) == 0
    assert json.loads(results.read_text()) == []

"""Every node subcommand of ``cellworld`` against a live node in another process: the reply and
exit 0 on success, exit 1 with the node's reason on stderr on a refusal, exit 2 on a usage
error, exit 1 within the timeout when no node is in reach."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from cellworld_ros.client import reason_counts, reason_value

from cli_helpers import CELLWORLD, cellworld

NODE_COMMANDS = ["info", "watch", "spawn", "remove", "clear", "reset", "pause", "resume", "step",
                 "save", "load", "worlds", "param", "picture"]


def ok(*args: str) -> str:
    result = cellworld(*args)
    assert result.returncode == 0, (args, result.stdout, result.stderr)
    return result.stdout


def refused(*args: str, reason: str) -> None:
    result = cellworld(*args)
    assert result.returncode == 1, (args, result.stdout, result.stderr)
    assert reason in result.stderr, result.stderr
    assert result.stdout == ""


def test_help_lists_every_subcommand():
    text = ok("--help")
    for name in NODE_COMMANDS:
        assert f"    {name} " in text, name
    for name in NODE_COMMANDS:
        if name != "picture":
            assert "--timeout" in ok(name, "--help") or name == "param"
    assert "--timeout" in ok("param", "set", "--help")
    assert "--after-steps" in ok("picture", "--help")  # the picture tool's own parser


def test_shell_completion_offers_the_subcommands(tmp_path):
    def complete(line: str) -> list[str]:
        out = tmp_path / "completions"
        env = {**os.environ, "_ARGCOMPLETE": "1", "COMP_LINE": line,
               "COMP_POINT": str(len(line)), "_ARGCOMPLETE_STDOUT_FILENAME": str(out)}
        result = subprocess.run([str(CELLWORLD)], env=env, capture_output=True, text=True,
                                timeout=60)
        assert result.returncode == 0, result.stderr
        return sorted(out.read_text().split("\v"))

    assert set(NODE_COMMANDS) <= set(complete("cellworld "))
    assert complete("cellworld pa") == ["param", "pause"]
    assert {"list", "get", "set"} <= set(complete("cellworld param "))


@pytest.mark.parametrize("args", [
    ["spawn", "sand"],                               # no region
    ["spawn", "sand", "--box", "0", "0", "0"],       # a box of three numbers
    ["spawn", "sand", "--cells", "1", "2"],          # not a triple
    ["spawn", "sand", "--box", "0", "0", "0", "1", "1", "1", "--sphere", "1", "1", "1", "1"],
    ["spawn", "sand", "--box", "0", "0", "0", "1", "1", "1", "--mode", "melt"],
    ["remove"], ["step", "many"], ["save"], ["load", "a", "b"], ["clear", "extra"],
    ["param"], ["param", "set", "x"], ["watch", "--count", "x"], ["no-such-command"], [],
])
def test_a_usage_error_exits_2(args):
    result = cellworld(*args)
    assert result.returncode == 2, (args, result.stdout, result.stderr)
    assert "usage:" in result.stderr


UNREACHED = [
    ["info"], ["watch"], ["spawn", "sand", "--box", "0", "0", "0", "1", "1", "1"],
    ["remove", "--sphere", "1", "1", "1", "1"], ["clear"], ["reset"], ["pause"], ["resume"],
    ["step", "1"], ["save", "x"], ["load", "x"], ["worlds"], ["param", "list"],
    ["param", "get", "seed"], ["param", "set", "step_rate_hz", "5"],
]


@pytest.fixture(scope="module")
def unreached() -> dict[tuple[str, ...], tuple[subprocess.CompletedProcess, float]]:
    """Each command of UNREACHED aimed at a node nobody runs: its result and how long it took.
    Each one mostly waits (its timeout, the diagnostics), so they run three at a time."""
    def run(args: list[str]) -> tuple[subprocess.CompletedProcess, float]:
        start = time.monotonic()
        result = cellworld(*args, "--node", "/nobody_here", "--timeout", "1.5")
        return result, time.monotonic() - start
    with ThreadPoolExecutor(3) as pool:
        return dict(zip(map(tuple, UNREACHED), pool.map(run, UNREACHED)))


@pytest.mark.parametrize("args", UNREACHED)
def test_no_node_in_reach_exits_1_within_the_timeout(args, unreached):
    result, elapsed = unreached[tuple(args)]
    assert result.returncode == 1, (result.stdout, result.stderr)
    assert "no node /nobody_here in reach after 1.5 s" in result.stderr
    assert f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID')}" in result.stderr
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE=" in result.stderr
    assert elapsed < 1.5 + 2.5 + 10.0, elapsed  # the timeout (diagnostics wait 2.5 s) + start-up


def test_info_describes_the_world(node):
    ok("reset")
    text = ok("info")
    assert "16 x 16 x 16 cells of 0.1 m" in text
    assert "empty_box" in text and "paused" in text and "ledger      balanced" in text
    hash_line = [line for line in text.splitlines() if line.startswith("state hash")][0]
    assert len(hash_line.split()[-1]) == 32


def test_spawn_and_remove_print_the_reply_or_the_refusal(node):
    ok("reset")
    out = ok("spawn", "sand", "--box", "0.2", "0.2", "0.2", "0.8", "0.8", "0.8")
    assert reason_counts(out) == (6 * 6 * 6, 0, 0), out  # centres 0.25 to 0.75
    out = ok("spawn", "water", "--cells", "0", "0", "0", "1", "1", "1", "--mode", "replace")
    assert reason_counts(out) == (2, 0, 0)
    out = ok("spawn", "sand", "--points", "0.25", "0.25", "0.25", "--mode", "replace")
    assert reason_counts(out) == (0, 1, 0)  # already sand
    refused("spawn", "unobtainium", "--box", "0", "0", "0", "1", "1", "1",
            reason="unknown element 'unobtainium'")
    refused("spawn", "sand", "--box", "5", "5", "5", "6", "6", "6", reason="outside the world")
    removed = reason_counts(ok("remove", "sand", "--sphere", "0.5", "0.5", "0.5", "0.15"))[0]
    assert removed > 0
    out = ok("remove", "--box", "0", "0", "0", "1.6", "1.6", "1.6")
    assert reason_counts(out)[0] == 216 - removed + 2  # the rest of the sand, the water
    refused("remove", "unobtainium", "--box", "0", "0", "0", "1", "1", "1",
            reason="unknown element 'unobtainium'")


def test_clear_and_reset(node):
    ok("spawn", "stone", "--box", "0", "0", "0", "0.5", "0.5", "0.5")
    assert reason_counts(ok("clear"))[0] > 0
    assert "voxels      0:" in ok("info")
    ok("step", "4")
    out = ok("reset")
    assert reason_value(out, "step") == "0"


def test_step_is_refused_while_running_and_pause_resume_say_so(node):
    assert ok("resume").strip() == "stepping"
    refused("step", "2", reason="pause it first")
    assert ok("pause").strip() == "paused"
    before = int(reason_value(ok("step", "1"), "step"))
    assert int(reason_value(ok("step", "3"), "step")) == before + 3
    refused("step", "0", reason="steps must be from 1")


def test_save_load_and_worlds(node):
    ok("reset")
    saved = ok("save", "cli_world")
    assert "saved 'cli_world'" in saved
    assert "cli_world" in ok("worlds").split()
    ok("spawn", "sand", "--box", "0", "0", "0", "1", "1", "1")
    out = ok("load", "cli_world")
    assert reason_value(out, "state_hash") == reason_value(saved, "state_hash")
    refused("load", "never_saved", reason="no such snapshot")
    refused("save", "../escape", reason="invalid snapshot name")


def test_param_list_get_set(node):
    listing = ok("param", "list")
    assert "step_rate_hz: " in listing and "scene: empty_box" in listing
    assert ok("param", "get", "world_size").strip() == "[16, 16, 16]"
    assert ok("param", "set", "step_rate_hz", "7").strip() == "set step_rate_hz = 7.0"
    assert ok("param", "get", "step_rate_hz").strip() == "7.0"
    refused("param", "set", "seed", "4", reason="read-only")
    refused("param", "set", "points_mode", "sideways", reason="points_mode must be")
    refused("param", "set", "step_rate_hz", "-3", reason="step_rate_hz")
    refused("param", "get", "no_such_parameter", reason="has no parameter no_such_parameter")
    assert "cameras: (not set)" in listing  # given as [] on the command line: no value


def test_watch_piped_prints_one_line_per_update_until_interrupted(node):
    ok("spawn", "sand", "--box", "0", "0", "0", "0.3", "0.3", "0.3")
    lines = ok("watch", "--count", "3").splitlines()
    assert len(lines) == 3
    for line in lines:
        assert line.startswith("step ") and "ledger balanced" in line and "hash " in line
    proc = subprocess.Popen([str(CELLWORLD), "watch"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        lines = (line for line in proc.stdout if "RTPS_" not in line)  # Fast DDS logs here too
        first, second = next(lines), next(lines)
        assert first.startswith("step ") and second.startswith("step ")
        proc.send_signal(signal.SIGINT)
        assert proc.wait(20) == 0, proc.stderr.read()
    finally:
        proc.kill()


def test_picture_takes_over_cellworld_picture(node, tmp_path):
    ok("spawn", "lava", "--box", "0", "0", "0", "0.5", "0.5", "0.5")
    out = ok("picture", str(tmp_path / "world.png"))
    assert out.startswith("wrote ")
    assert (tmp_path / "world.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

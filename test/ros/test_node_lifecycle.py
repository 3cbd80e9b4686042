"""Start-up and shutdown: clean exits on signals, one clear message for a bad configuration,
and the colcon-installed executable."""

import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from std_msgs.msg import String

from cellworld_ros.client import NODE_COMMAND, ROOT, NodeProcess, free_port


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_during_stepping_exits_zero_without_traceback(sig):
    rng = random.Random(sig)
    for _ in range(3):
        node = NodeProcess({"scene": "island", "step_rate_hz": 1000.0, "points_rate_hz": 50.0})
        time.sleep(rng.uniform(0.5, 2.0))  # lands in a step or a publish most of the time
        code = node.stop(sig)
        out = node.output()
        assert code == 0, out
        assert "Traceback" not in out and "Error" not in out, out


def test_default_configuration_starts_without_rclpy_warnings():
    """What ./dev run starts (its agent, cameras and the live view on) logs no warning of
    rclpy's events executor about the number of timers on one clock (it warns at 8)."""
    with NodeProcess({"live_view_port": free_port()},
                     params_file=ROOT / "config" / "cellworld.yaml") as node:
        time.sleep(2.0)  # the executor takes the node's timers when it starts spinning
        out = node.output()
    assert "number of timers" not in out, out
    assert "Traceback" not in out, out


def run_node(*args, timeout=120):
    return subprocess.run([*NODE_COMMAND, "--ros-args", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize("args, message", [
    (["-p", "seed:=abc"], "parameter 'seed'"),
    (["-p", "step_rate_hz:=-5.0"], "step_rate_hz"),
    (["-p", "scene:=atlantis"], "unknown scene 'atlantis'"),
    (["-p", "world_size:=[4,4]"], "'world_size' needs 3 values"),
    (["-p", "points_mode:=fancy"], "points_mode"),
    (["-p", "colour:=red"], "unknown parameter(s) colour"),
    (["-p", "elements_file:=/nonexistent/elements.yaml"], "cannot read element table"),
])
def test_bad_configuration_stops_with_one_clear_message(args, message):
    result = run_node(*args)
    assert result.returncode != 0
    errors = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(errors) == 1, result.stderr
    assert message in errors[0] and "Traceback" not in result.stderr


def test_bad_parameter_file_stops_with_one_clear_message(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("cellworld:\n  ros__parameters:\n    scene: [unclosed\n")
    result = run_node("--params-file", str(bad))
    assert result.returncode != 0 and "Traceback" not in result.stderr
    assert "cellworld_node: cannot start" in result.stderr
    assert result.stderr.count("cellworld_node:") == 1


def test_bad_element_table_names_the_file_and_entry(tmp_path):
    table = tmp_path / "elements.yaml"
    text = (ROOT / "config" / "elements.yaml").read_text().replace("state: gas", "state: plasma")
    table.write_text(text)
    result = run_node("-p", f"elements_file:={table}")
    assert result.returncode != 0
    assert f"{table}: element 'steam': unknown state 'plasma'" in result.stderr


def test_colcon_build_installs_a_runnable_executable(tmp_path, client):
    src = tmp_path / "src" / "cellworld_ros"
    files = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"],
                           cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    for name in files:
        if (ROOT / name).is_file():
            (src / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, src / name)
    colcon = Path(sys.executable).parent / "colcon"
    build = subprocess.run([str(colcon), "build", "--base-paths", "src"], cwd=tmp_path,
                           capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    exe = tmp_path / "install/cellworld_ros/lib/cellworld_ros/cellworld_node"
    assert exe.is_file()
    assert (tmp_path / "install/cellworld_ros/share/cellworld_ros/package.xml").is_file()
    assert (tmp_path / "install/cellworld_ros/share/cellworld_ros/config/scenes/island.yaml").is_file()
    # sourced like any ROS install; the executable must then start and publish
    script = (f"source {tmp_path}/install/setup.bash && exec {exe} --ros-args "
              f"-p scene:=sand_stream -p start_paused:=true")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba_cache")
    # started and publishing is the point; its cache is empty, so waiting for the step kernel
    # would wait out a cold compile of the checkout's own kernels (minutes on two cores)
    with NodeProcess(command=["bash", "-c", script], env=env, ready_timeout=180,
                     wait_for_kernel=False) as node:
        info = client.wait_for(client.collect("/cellworld/world_info", String), timeout=30)
        assert "sand_stream" in info.data
        assert "install/cellworld_ros/share/cellworld_ros" in node.output()
        # its cache was empty: the kernels are compiling now, and a stop must not wait for them
        assert "other kernels loaded" not in node.output()
        start = time.perf_counter()
        code = node.stop(signal.SIGTERM)
        assert code == 0 and time.perf_counter() - start < 3.0, node.output()

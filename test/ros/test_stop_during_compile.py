"""A stop at any moment of a first start: SIGINT or SIGTERM while the step kernel compiles, or
while the camera's kernel does for a first subscriber, ends the node within 3 s with exit 0
(a compile takes seconds and numba cannot abort one: the node must not wait for it)."""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sensor_msgs.msg import Image

from cellworld_ros.client import NODE_COMMAND, NodeProcess
from processes import alive, children

#: What the README promises for Ctrl-C and SIGTERM.
STOP_WITHIN_S = 3.0
PARAMS = {"scene": "island", "step_rate_hz": 20.0}


#: Compiles every kernel a start needs but the camera's into NUMBA_CACHE_DIR.
_ALL_BUT_THE_CAMERA = """
from cellworld_ros.core import build_world, load_element_table, load_scene
from cellworld_ros.ros.paths import config_dir
from cellworld_ros.tools import precompile
table = load_element_table(config_dir() / "elements.yaml")
grid = build_world(load_scene(config_dir() / "scenes" / "island.yaml"), table).grid
for name, part in precompile.PARTS:
    if name != "camera":
        part(precompile.probe_grid(grid), table)
"""


@pytest.fixture(scope="module")
def cache_without_the_camera(tmp_path_factory):
    """A kernel cache that holds everything but the camera's kernel (as after a start during
    which nobody watched a camera)."""
    folder = tmp_path_factory.mktemp("cache_without_the_camera")
    subprocess.run([sys.executable, "-c", _ALL_BUT_THE_CAMERA], check=True, timeout=900,
                   env={**os.environ, "NUMBA_CACHE_DIR": str(folder)})
    return folder


def node_with_cache(cache) -> NodeProcess:
    """The node with the kernel cache ``cache``: it serves at once and compiles meanwhile."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    return NodeProcess(PARAMS, env=env, wait_for_kernel=False, ready_timeout=300)


def stop_within_deadline(node: NodeProcess, sig: int) -> None:
    start = time.perf_counter()
    code = node.stop(sig, timeout=30)
    took = time.perf_counter() - start
    out = node.output()
    assert code == 0, f"exit {code} after {took:.1f} s:\n{out}"
    assert took < STOP_WITHIN_S, f"took {took:.1f} s to stop:\n{out}"
    assert "Traceback" not in out, out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_during_the_step_kernels_first_compile_ends_the_node(tmp_path, sig):
    with node_with_cache(tmp_path / "empty_cache") as node:  # stopped even when a check fails
        time.sleep(1.0)
        assert "step kernel loaded" not in node.output(), "the compile was over before the stop"
        stop_within_deadline(node, sig)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_during_the_cameras_first_compile_ends_the_node(tmp_path, client, sig,
                                                            cache_without_the_camera):
    cache = shutil.copytree(cache_without_the_camera, tmp_path / "cache")
    images = client.collect("/cellworld/camera/main/image_raw", Image)  # makes it render
    with node_with_cache(cache) as node:  # stopped even when a check fails
        # The node serves: the camera's kernel compiles now for the subscriber (on the view
        # thread, from the start, while the loader loads the cached step kernel; a compile
        # takes several seconds). Waiting for "step kernel loaded" instead was too late on a
        # quiet host: loading the cached parallel step kernel took about as long as the
        # camera's compile.
        time.sleep(1.0)
        assert not images, "a frame came before the stop: the camera's compile was over"
        stop_within_deadline(node, sig)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_before_the_node_is_ready_ends_it_and_its_workers(tmp_path, sig):
    # the earliest moment: the compile workers run the parts the node waits for before it
    # serves (state hash, cloud); the node ends at once and the workers with it, and nothing
    # (a worker's broken pipe) prints a traceback afterwards
    log = tmp_path / "node.log"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "empty_cache")}
    with open(log, "w") as out:
        node = subprocess.Popen([*NODE_COMMAND, "--ros-args", "-p", "live_view_port:=0"],
                                stdout=out, stderr=subprocess.STDOUT, env=env)
    try:
        deadline = time.time() + 60
        while not (workers := children(node.pid)) and time.time() < deadline:
            time.sleep(0.05)
        assert workers, "the node started no compile workers"
        assert "ready in" not in log.read_text(), "the node was ready before the stop"
        node.send_signal(sig)
        start = time.perf_counter()
        code = node.wait(timeout=30)
        took = time.perf_counter() - start
    finally:
        if node.poll() is None:
            node.kill()
    assert code == 0 and took < STOP_WITHIN_S, f"exit {code} after {took:.1f} s"
    time.sleep(0.1)
    assert not [p for p in workers if alive(p)], "a worker went on after the node ended"
    time.sleep(3.0)  # a worker's first part would have ended by now
    assert "Traceback" not in log.read_text(), log.read_text()


STOPPED_WHILE_BUILT = Path(__file__).with_name("stopped_while_built_node.py")


@pytest.mark.parametrize(("moment", "sig"), [
    ("parameters", "SIGINT"), ("cameras", "SIGINT"), ("cameras", "SIGTERM"),
    ("agents", "SIGINT"), ("live_view", "SIGINT"), ("kernel_wait", "SIGTERM")])
def test_a_stop_at_any_step_of_the_nodes_construction_is_a_stop(moment, sig):
    # A stop while the node makes its entities: what it makes after the context went down is
    # refused (a parameter's declaration publishes a parameter event, and rclpy raises). That
    # is the stop, not a bad configuration: exit 0, no error printed. (On 2 cores a SIGINT
    # just after the compile workers started came during the cameras' declaration: exit 2,
    # "bad configuration".)
    start = time.perf_counter()
    done = subprocess.run([sys.executable, str(STOPPED_WHILE_BUILT), moment, sig, "--ros-args",
                           "-p", "live_view_port:=0"], capture_output=True, text=True,
                          timeout=60)
    took = time.perf_counter() - start
    out = done.stdout + done.stderr
    assert done.returncode == 0, f"exit {done.returncode}:\n{out}"
    assert "Traceback" not in out and "bad configuration" not in out, out
    assert took < 30, f"took {took:.1f} s"


def _maps(pid: int, library: str) -> bool:
    try:
        return library in (Path("/proc") / str(pid) / "maps").read_text()
    except OSError:
        return False


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_while_the_command_still_imports_the_node_is_a_stop(tmp_path, sig):
    # The earliest moment a user can press Ctrl-C: Python is still importing the node (rclpy's
    # extension is loaded, numba and the kernels' modules come after it, a second or more).
    # Before cellworld_ros.ros.start took the signals first, SIGINT there printed a
    # KeyboardInterrupt traceback (exit -2) and SIGTERM ended the process without an exit code.
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "empty_cache")}
    node = subprocess.Popen([*NODE_COMMAND, "--ros-args", "-p", "live_view_port:=0"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    try:
        deadline = time.time() + 60
        while not _maps(node.pid, "_rclpy_pybind11") and time.time() < deadline:
            time.sleep(0.002)
        node.send_signal(sig)
        start = time.perf_counter()
        out, _ = node.communicate(timeout=30)
        took = time.perf_counter() - start
    finally:
        if node.poll() is None:
            node.kill()
    assert node.returncode == 0 and took < STOP_WITHIN_S, f"exit {node.returncode}:\n{out}"
    assert "Traceback" not in out and "ready in" not in out, out

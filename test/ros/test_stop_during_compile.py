"""A stop at any moment of a first start: SIGINT or SIGTERM while the step kernel compiles, or
while the camera's kernel does for a first subscriber, ends the node within 3 s with exit 0
(a compile takes seconds and numba cannot abort one: the node must not wait for it)."""

import os
import shutil
import signal
import subprocess
import sys
import time

import pytest
from sensor_msgs.msg import Image

from cellworld_ros.client import NodeProcess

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

"""The console scripts work however the package is installed and started: by path with no ROS
environment, from an activated venv, from a non-editable install with no checkout beside it,
and beside a foreign install on AMENT_PREFIX_PATH (colcon's install space:
test_node_lifecycle.py)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from std_msgs.msg import String

from cellworld_ros.client import ROOT, NodeProcess

VENV_BIN = Path(sys.executable).parent
SCRIPTS = ("cellworld_node", "cellworld", "cellworld_bench", "cellworld_picture")
SMALL = {"scene": "sand_stream", "start_paused": True}


def bare_env(**extra) -> dict:
    """The environment of a new shell: no venv on PATH, no ROS variables but the test domain."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("AMENT_PREFIX_PATH", "VIRTUAL_ENV", "PYTHONPATH")}
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep)
                                  if Path(p) != VENV_BIN)
    return {**env, **extra}


@pytest.fixture(scope="module")
def prefix_install(tmp_path_factory):
    """A wheel built from the checkout, installed with --prefix into a scratch folder."""
    base = tmp_path_factory.mktemp("prefix_install")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps",
                    "--no-build-isolation", "--wheel-dir", str(base / "wheels"), str(ROOT)],
                   check=True, capture_output=True, cwd=base)
    wheel = next((base / "wheels").glob("cellworld_ros-*.whl"))
    prefix = base / "prefix"
    # --ignore-installed: pip would otherwise uninstall the venv's own (editable) install first
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-index",
                    "--ignore-installed",
                    "--prefix", str(prefix), str(wheel)], check=True, capture_output=True)
    site = next(prefix.glob("lib/python3.*/site-packages"))
    return prefix, site


def test_node_and_picture_by_path_with_no_ros_environment(client, tmp_path):
    env = bare_env()
    with NodeProcess(SMALL, command=[str(VENV_BIN / "cellworld_node")], env=env) as node:
        assert client.wait_for(client.collect("/cellworld/world_info", String))
        assert f"data from {ROOT / 'config'}" in node.output()
        picture = subprocess.run([str(VENV_BIN / "cellworld_picture"), str(tmp_path / "w.png")],
                                 env=env, capture_output=True, text=True, timeout=120)
        assert picture.returncode == 0, picture.stderr
        assert (tmp_path / "w.png").read_bytes()[:4] == b"\x89PNG"


def test_node_from_an_activated_venv(client):
    script = f'source {VENV_BIN / "activate"} && exec cellworld_node "$@"'
    with NodeProcess(SMALL, command=["bash", "-c", script, "bash"], env=bare_env()) as node:
        assert client.wait_for(client.collect("/cellworld/world_info", String))
        assert "Traceback" not in node.output()


def test_the_checkout_wins_over_another_install_on_ament_prefix_path(client, tmp_path):
    foreign = tmp_path / "share" / "cellworld_ros" / "config"
    foreign.mkdir(parents=True)
    (foreign / "elements.yaml").write_text((ROOT / "config" / "elements.yaml").read_text())
    with NodeProcess(SMALL, env=bare_env(AMENT_PREFIX_PATH=str(tmp_path))) as node:
        assert client.wait_for(client.collect("/cellworld/world_info", String))
        assert f"data from {ROOT / 'config'}" in node.output()


def test_a_non_editable_install_runs_on_its_own_package_data(prefix_install, client, tmp_path):
    prefix, site = prefix_install
    env = bare_env(PYTHONPATH=str(site))
    where = subprocess.run([sys.executable, "-c", "import cellworld_ros; print(cellworld_ros.__file__)"],
                           env=env, cwd=tmp_path, capture_output=True, text=True, check=True)
    assert where.stdout.startswith(str(site))  # not the checkout's code
    node_script = prefix / "bin" / "cellworld_node"
    # Serving the world is what shows the install's own code and data at work. Its kernels are
    # the checkout's, compiled again only because numba caches by source path: no waiting for
    # that compile here (the tests of the checkout's node wait for theirs).
    with NodeProcess(SMALL, command=[str(node_script)], env=env, cwd=tmp_path,
                     wait_for_kernel=False) as node:
        info = client.wait_for(client.collect("/cellworld/world_info", String), timeout=30)
        assert "sand_stream" in info.data
        assert f"data from {prefix / 'share' / 'cellworld_ros' / 'config'}" in node.output()


@pytest.mark.parametrize("script", SCRIPTS)
def test_every_console_script_answers_help_by_path_and_from_the_prefix_install(
        script, prefix_install, tmp_path):
    prefix, site = prefix_install
    for command, env in (([str(VENV_BIN / script)], bare_env()),
                         ([str(prefix / "bin" / script)], bare_env(PYTHONPATH=str(site)))):
        result = subprocess.run([*command, "--help"], env=env, cwd=tmp_path, capture_output=True,
                                text=True, timeout=120)
        assert result.returncode == 0, result.stderr
        assert "usage" in (result.stdout + result.stderr).lower()
        assert "Traceback" not in result.stderr

"""The ``cellworld`` command run as a user runs it: its own process, against a node in another."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from cellworld_ros.tools.harness import NodeProcess

CELLWORLD = Path(sys.executable).parent / "cellworld"
#: A small paused world: 16^3 cells of 0.1 m, nothing in it.
SMALL = {"scene": "empty_box", "world_size": [16, 16, 16], "start_paused": True,
         "points_rate_hz": 20.0}


def cellworld(*args: str, timeout: float = 60.0, **kwargs) -> subprocess.CompletedProcess:
    """Run ``cellworld ARGS``; its exit code, stdout and stderr."""
    return subprocess.run([str(CELLWORLD), *args], capture_output=True, text=True,
                          timeout=timeout, env=kwargs.pop("env", os.environ.copy()), **kwargs)


def start_node(worlds: Path, **params) -> NodeProcess:
    return NodeProcess({**SMALL, "worlds_dir": str(worlds), **params})


@pytest.fixture(scope="module")
def node(tmp_path_factory):
    worlds = tmp_path_factory.mktemp("worlds")
    with start_node(worlds) as process:
        process.worlds = worlds
        yield process

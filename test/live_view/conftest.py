"""The live-view tests drive the node from an independent Foxglove client written for Node.js
(``js/``: npm's ``ws`` and ``@foxglove/rosmsg2-serialization``). Its dependencies are installed
once per test session with ``npm ci`` from the committed package-lock.json."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from cellworld_ros.client import Client

JS = Path(__file__).resolve().parent / "js"


class JsClient:
    """Runs the client scripts of ``js/`` with Node.js."""

    def __init__(self) -> None:
        npm, self.node = shutil.which("npm"), shutil.which("node")
        assert npm and self.node, "the live-view tests need Node.js 20 and npm on PATH"
        subprocess.run([npm, "ci", "--no-audit", "--no-fund", "--loglevel=error"], cwd=JS,
                       check=True, capture_output=True, timeout=300)

    def run(self, script: str, *args, timeout: float = 120) -> dict:
        """Run ``script`` to its end; the JSON object it printed last."""
        result = subprocess.run([self.node, str(JS / script), *map(str, args)],
                                capture_output=True, text=True, timeout=timeout)
        assert result.returncode == 0, f"{script} failed:\n{result.stderr}\n{result.stdout}"
        return json.loads(result.stdout.strip().splitlines()[-1])

    def start(self, script: str, *args) -> subprocess.Popen:
        """``script`` in the background; its stdout is a pipe of JSON lines."""
        return subprocess.Popen([self.node, str(JS / script), *map(str, args)],
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)


@pytest.fixture(scope="session")
def js() -> JsClient:
    return JsClient()


@pytest.fixture
def client():
    with Client("cellworld_live_view_test") as c:
        yield c

"""The example agent runs from start to finish against a real node."""

import subprocess
import sys

from cellworld_ros.client import ROOT, NodeProcess


def test_dig_and_pour_agent_succeeds():
    with NodeProcess({"scene": "sandbox", "step_rate_hz": 60.0, "points_rate_hz": 5.0}) as node:
        result = subprocess.run([sys.executable, str(ROOT / "examples" / "dig_and_pour.py")],
                                capture_output=True, text=True, timeout=180)
        assert result.returncode == 0, result.stdout + result.stderr
        assert "the pit holds water" in result.stderr + result.stdout
        assert node.proc.poll() is None

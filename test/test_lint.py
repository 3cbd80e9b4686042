"""Static checks run as tests: pyflakes over the package, the tests and the examples."""

import subprocess
import sys

from cellworld_ros.client import ROOT


def test_pyflakes_finds_nothing():
    result = subprocess.run([sys.executable, "-m", "pyflakes", "cellworld_ros", "test", "examples"],
                            cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_core_imports_neither_rclpy_nor_open3d():
    code = ("import sys, cellworld_ros.core, cellworld_ros.render.cloud, "
            "cellworld_ros.render.isometric; "
            "print(sorted(m for m in ('rclpy', 'open3d') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"

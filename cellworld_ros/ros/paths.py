"""Where the package's data lives: the install share directory, or the source tree."""

from __future__ import annotations

from pathlib import Path

PACKAGE = "cellworld_ros"


def share_dir() -> Path:
    """``share/cellworld_ros`` of a colcon install, else the checkout (a pip/venv install)."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        try:
            return Path(get_package_share_directory(PACKAGE))
        except (PackageNotFoundError, KeyError, ValueError):
            pass
    except ImportError:
        pass
    return Path(__file__).resolve().parents[2]


def config_dir() -> Path:
    return share_dir() / "config"

"""Where the package's data (config/, scenes, msg_conventions/) lives, however it was installed.

Looked up in this order, so that a checkout never silently runs another install's config:

1. the checkout this code was imported from (an editable install, ``./dev``, tests);
2. the install prefix the code was installed into: ``<prefix>/share/cellworld_ros`` beside
   ``<prefix>/lib/python3.X/site-packages/cellworld_ros`` (``pip install .``, a wheel, a
   ``--prefix`` install, colcon's install space);
3. the ament index (``AMENT_PREFIX_PATH``), as a full ROS install resolves packages.

No ROS import here: the tools use it without rclpy.
"""

from __future__ import annotations

import os
from functools import cache
from pathlib import Path

PACKAGE = "cellworld_ros"
#: A file every data directory holds: how a candidate is recognised.
_MARKER = Path("config") / "elements.yaml"


class DataNotFoundError(RuntimeError):
    """The package's data directory cannot be found (a broken install)."""


def _candidates() -> list[tuple[str, Path]]:
    package_dir = Path(__file__).resolve().parents[1]  # cellworld_ros/
    checkout = package_dir.parent
    found = []
    if (checkout / "package.xml").is_file() and (checkout / "setup.py").is_file():
        found.append(("checkout", checkout))
    # site-packages -> python3.X -> lib -> prefix
    if len(package_dir.parents) > 3:
        found.append(("install prefix", package_dir.parents[3] / "share" / PACKAGE))
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        found.append(("AMENT_PREFIX_PATH", Path(prefix) / "share" / PACKAGE))
    return found


@cache
def share_dir() -> Path:
    """The directory holding ``config/`` (the checkout, or ``share/cellworld_ros``)."""
    candidates = _candidates()
    for _, path in candidates:
        if (path / _MARKER).is_file():
            return path
    looked = "; ".join(f"{kind}: {path}" for kind, path in candidates) or "nowhere"
    msg = f"cannot find the data of {PACKAGE} ({_MARKER} in the checkout or share/{PACKAGE}); looked in {looked}"
    raise DataNotFoundError(msg)


def config_dir() -> Path:
    return share_dir() / "config"

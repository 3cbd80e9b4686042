"""Shared fixtures. Each test run gets its own ROS domain (``./dev test`` picks one; a plain
``python -m pytest`` in the venv gets one here); nothing here starts ROS."""

from __future__ import annotations

import importlib.util
import os
import random
import sys

import pytest

# The environment ./dev gives, for a plain `python -m pytest` in the venv: a ROS domain of this
# run's own, discovery on this machine only (set before any node starts).
os.environ.setdefault("ROS_DOMAIN_ID", str(random.randrange(10, 210)))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
if importlib.util.find_spec("rclpy") is None:  # the ROS 2 Jazzy wheels: Python 3.12, the venv
    pytest.exit(f"these tests need the project's venv (Python 3.12 with the ROS 2 wheels); "
                f"{sys.executable} cannot import rclpy: run them with ./dev test", returncode=2)

from worlds import ELEMENTS  # noqa: E402 (after the environment is set)

from cellworld_ros.core import element_table_from_dict, load_element_table  # noqa: E402


@pytest.fixture(scope="session")
def table():
    return load_element_table(ELEMENTS)


@pytest.fixture(scope="session")
def oil_table():
    """The default table plus a user element: oil, a liquid lighter than water."""
    import yaml
    document = yaml.safe_load(ELEMENTS.read_text())
    document["elements"].append({"id": 7, "name": "oil", "state": "liquid", "density": 1.5,
                                 "rules": ["gravity", "slide", "flow"], "color": [90, 70, 20]})
    return element_table_from_dict(document, source="oil table")



"""Shared fixtures. Each test run gets its own ROS domain (``./dev test`` picks one; a plain
``python -m pytest`` in the venv gets one here); nothing here starts ROS."""

from __future__ import annotations

import importlib.util
import os
import random
import sys
from pathlib import Path

import pytest

# The environment ./dev gives, for a plain `python -m pytest` in the venv: a ROS domain of this
# run's own, discovery on this machine only (set before any node starts).
os.environ.setdefault("ROS_DOMAIN_ID", str(random.randrange(10, 210)))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
if importlib.util.find_spec("rclpy") is None:  # the ROS 2 Jazzy wheels: Python 3.12, the venv
    pytest.exit(f"these tests need the project's venv (Python 3.12 with the ROS 2 wheels); "
                f"{sys.executable} cannot import rclpy: run them with ./dev test", returncode=2)

import numpy as np

from cellworld_ros.core import Simulation, World, element_table_from_dict, load_element_table

ROOT = Path(__file__).resolve().parents[1]
ELEMENTS = ROOT / "config" / "elements.yaml"


@pytest.fixture(scope="session")
def table():
    return load_element_table(ELEMENTS)


@pytest.fixture(scope="session")
def oil_table():
    """The default table plus a user element: oil, a liquid lighter than water."""
    import yaml
    document = yaml.safe_load(ELEMENTS.read_text())
    document["elements"].append({"id": 6, "name": "oil", "state": "liquid", "density": 1.5,
                                 "rules": ["gravity", "slide", "flow"], "color": [90, 70, 20]})
    return element_table_from_dict(document, source="oil table")


def make_world(grid: np.ndarray, table, seed: int = 1, voxel_size: float = 0.1) -> World:
    grid = np.array(grid, dtype=np.uint8, order="C")  # a copy: worlds never share a grid
    return World.fresh(grid, table.size, voxel_size=voxel_size, seed=seed)


def make_sim(grid: np.ndarray, table, seed: int = 1, skip_settled: bool = True) -> Simulation:
    return Simulation(make_world(grid, table, seed), table, skip_settled=skip_settled)


def random_grid(shape, table, fill: float, seed: int, ids=None) -> np.ndarray:
    rng = np.random.default_rng(seed)
    ids = ids if ids is not None else [e.id for e in table.elements if e.id]
    grid = rng.choice(ids, size=shape).astype(np.uint8)
    grid[rng.random(shape) >= fill] = 0
    return grid

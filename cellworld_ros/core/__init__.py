"""The automaton: a library of its own (no rclpy, no open3d).

>>> from cellworld_ros.core import load_element_table, load_scene, build_world, Simulation
>>> table = load_element_table("config/elements.yaml")
>>> sim = Simulation(build_world(load_scene("config/scenes/island.yaml"), table), table)
>>> sim.step(100); sim.balanced()
True
"""

# jit first: it fixes numba's threading layer and cache directory before numba loads
from .jit import set_threads, threading_layer  # isort: skip
from .agents import ACTIONS, TARGETS, AgentState, ToolResult
from .edits import EditResult, Region, box, cells, points, sphere
from .elements import Element, ElementTable, Reaction, element_table_from_dict, load_element_table
from .errors import CellworldError, EditError, ElementTableError, SceneError, SnapshotError
from .ledger import Ledger, count_elements
from .partition import next_offsets
from .scenes import Scene, build_world, find_scene, load_scene, scene_from_dict
from .simulation import Simulation
from .snapshot import load_snapshot, save_snapshot
from .world import World, state_hash

__all__ = [
    "ACTIONS", "TARGETS", "AgentState", "ToolResult", "CellworldError", "EditError", "EditResult", "Element", "ElementTable", "ElementTableError",
    "Ledger", "Reaction", "Region", "Scene", "SceneError", "Simulation", "SnapshotError", "World",
    "box", "build_world", "cells", "count_elements", "element_table_from_dict", "find_scene",
    "load_element_table", "load_scene", "load_snapshot", "next_offsets", "points",
    "save_snapshot", "scene_from_dict", "set_threads", "sphere", "state_hash", "threading_layer",
]

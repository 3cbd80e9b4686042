"""The node's parameters: declared with descriptors, read once into a typed config.

An explicit ``world_size``, ``voxel_size``, ``origin`` or ``seed`` overrides the scene; their
defaults (empty, 0, empty, -1) mean "as the scene says".
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType)
from rclpy.node import Node

from ..render.cloud import MODES as POINTS_MODES
from .paths import config_dir

_P = ParameterType


@dataclass(frozen=True)
class Spec:
    default: object
    type: int
    description: str
    read_only: bool = False
    low: float | None = None
    high: float | None = None


SPECS: dict[str, Spec] = {
    "scene": Spec("island", _P.PARAMETER_STRING, "a scene name in config/scenes/ or a path to one",
                  read_only=True),
    "world_size": Spec([0], _P.PARAMETER_INTEGER_ARRAY,
                       "world size in cells [nx, ny, nz]; [] or [0] = the scene's", read_only=True),
    "voxel_size": Spec(0.0, _P.PARAMETER_DOUBLE, "metres per cell; 0 = the scene's",
                       read_only=True, low=0.0, high=1000.0),
    "origin": Spec([0.0], _P.PARAMETER_DOUBLE_ARRAY,
                   "metres, the corner of cell (0, 0, 0); [] or [0.0] = the scene's",
                   read_only=True),
    "seed": Spec(-1, _P.PARAMETER_INTEGER, "seed of the counter-based generator; -1 = the scene's",
                 read_only=True, low=-1, high=2**62),
    "frame_id": Spec("world", _P.PARAMETER_STRING, "the world frame (REP-103: z up, metres)",
                     read_only=True),
    "elements_file": Spec("", _P.PARAMETER_STRING,
                          "element and reaction table (YAML); '' = config/elements.yaml",
                          read_only=True),
    "step_rate_hz": Spec(20.0, _P.PARAMETER_DOUBLE, "steps per wall-clock second",
                         low=0.1, high=10000.0),
    "step_period_s": Spec(0.05, _P.PARAMETER_DOUBLE,
                          "simulation time of one step (fixed: /clock never runs backwards)",
                          read_only=True, low=1e-6, high=3600.0),
    "start_paused": Spec(False, _P.PARAMETER_BOOL, "start with stepping paused", read_only=True),
    "points_rate_hz": Spec(5.0, _P.PARAMETER_DOUBLE,
                           "at most this many ~/points a second (only when the world changed)",
                           low=0.0, high=1000.0),
    "points_mode": Spec("auto", _P.PARAMETER_STRING,
                        "'all' voxels, 'surface': those with an exposed face, or 'auto': all up "
                        "to 1 000 000 voxels, surface above"),
    "markers_rate_hz": Spec(1.0, _P.PARAMETER_DOUBLE, "at most this many ~/markers a second",
                            low=0.0, high=100.0),
    "markers_max_voxels": Spec(300000, _P.PARAMETER_INTEGER,
                               "above this many voxels markers are deleted; 0 turns them off",
                               low=0, high=2**31 - 1),
    "worlds_dir": Spec("", _P.PARAMETER_STRING,
                       "snapshot folder; '' = $ROS_HOME/cellworld/worlds (~/.ros/...)",
                       read_only=True),
    "max_edit_cells": Spec(1_000_000, _P.PARAMETER_INTEGER,
                           "most cells one spawn or remove may cover (after clipping)",
                           low=1, high=2**31 - 1),
    "max_steps_per_call": Spec(1000, _P.PARAMETER_INTEGER,
                               "most steps one ~/step_simulation call may ask for",
                               low=1, high=10_000_000),
    "threads": Spec(0, _P.PARAMETER_INTEGER, "kernel threads; 0 = every core", read_only=True,
                    low=0, high=1024),
    "executor": Spec("single_threaded", _P.PARAMETER_STRING,
                     "the rclpy executor that spins the node: 'single_threaded' or 'events' "
                     "(rclpy.experimental.EventsExecutor)", read_only=True),
    # the live view (Foxglove WebSocket) and the /clicked_point brush
    "live_view_host": Spec("127.0.0.1", _P.PARAMETER_STRING,
                           "address the live view listens on; 0.0.0.0 = every interface "
                           "(whoever reaches it can edit the world)", read_only=True),
    "live_view_port": Spec(8765, _P.PARAMETER_INTEGER, "port of the live view; 0 = off",
                           read_only=True, low=0, high=65535),
    "brush_element": Spec("sand", _P.PARAMETER_STRING,
                          "what a /clicked_point stroke spawns; 'vacuum' removes matter there"),
    "brush_radius": Spec(0.3, _P.PARAMETER_DOUBLE, "radius of a /clicked_point stroke, metres",
                         low=0.001, high=1000.0),
}
EXECUTORS = ("single_threaded", "events")


class ConfigError(Exception):
    """A parameter, scene or element table the node cannot start with."""


@dataclass(frozen=True)
class NodeConfig:
    scene: str
    world_size: tuple[int, int, int] | None
    voxel_size: float | None
    origin: tuple[float, float, float] | None
    seed: int | None
    frame_id: str
    elements_file: Path
    step_rate_hz: float
    step_period_s: float
    start_paused: bool
    points_rate_hz: float
    points_mode: str
    markers_rate_hz: float
    markers_max_voxels: int
    worlds_dir: Path
    max_edit_cells: int
    max_steps_per_call: int
    threads: int
    executor: str
    live_view_host: str
    live_view_port: int
    brush_element: str
    brush_radius: float


def descriptor(name: str, spec: Spec) -> ParameterDescriptor:
    d = ParameterDescriptor(name=name, type=spec.type, description=spec.description,
                            read_only=spec.read_only)
    if spec.low is not None:
        if spec.type == _P.PARAMETER_INTEGER:
            d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                            step=0)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                         to_value=float(spec.high), step=0.0)]
    return d


def declare(node: Node) -> NodeConfig:
    """Declare every parameter and read the config; ConfigError names what is wrong."""
    overrides = set(node._parameter_overrides)  # noqa: SLF001 (rclpy has no public accessor)
    unknown = sorted(overrides - set(SPECS) - {"use_sim_time"})
    if unknown:
        msg = f"unknown parameter(s) {', '.join(unknown)}; known: {', '.join(sorted(SPECS))}"
        raise ConfigError(msg)
    for name, spec in SPECS.items():
        try:
            node.declare_parameter(name, spec.default, descriptor(name, spec))
        except Exception as exc:  # rclpy raises several types for a bad value
            msg = f"parameter {name!r}: {exc}"
            raise ConfigError(msg) from None
    value = {name: node.get_parameter(name).value for name in SPECS}
    return config_from_values(value)


def config_from_values(v: dict) -> NodeConfig:
    def optional_vector(name, length, kind):
        raw = list(v[name])
        if raw in ([], [0], [0.0]):
            return None
        if len(raw) != length:
            msg = f"parameter {name!r} needs {length} values (or [] for the scene's), got {raw}"
            raise ConfigError(msg)
        return tuple(kind(x) for x in raw)

    world_size = optional_vector("world_size", 3, int)
    if world_size is not None and (min(world_size) < 2 or max(world_size) > 4096):
        msg = f"parameter 'world_size' needs three sizes from 2 to 4096 cells, got {list(world_size)}"
        raise ConfigError(msg)
    origin = optional_vector("origin", 3, float)
    if v["points_mode"] not in POINTS_MODES:
        msg = f"parameter 'points_mode' must be one of {', '.join(POINTS_MODES)}, got {v['points_mode']!r}"
        raise ConfigError(msg)
    if v["executor"] not in EXECUTORS:
        msg = f"parameter 'executor' must be one of {', '.join(EXECUTORS)}, got {v['executor']!r}"
        raise ConfigError(msg)
    if not v["frame_id"]:
        raise ConfigError("parameter 'frame_id' must not be empty")
    elements = Path(v["elements_file"]) if v["elements_file"] else config_dir() / "elements.yaml"
    ros_home = Path(os.environ.get("ROS_HOME", Path.home() / ".ros"))
    worlds = Path(v["worlds_dir"]) if v["worlds_dir"] else ros_home / "cellworld" / "worlds"
    return NodeConfig(
        scene=v["scene"], world_size=world_size,
        voxel_size=v["voxel_size"] or None, origin=origin,
        seed=None if v["seed"] < 0 else v["seed"], frame_id=v["frame_id"],
        elements_file=elements, step_rate_hz=v["step_rate_hz"], step_period_s=v["step_period_s"],
        start_paused=v["start_paused"], points_rate_hz=v["points_rate_hz"],
        points_mode=v["points_mode"], markers_rate_hz=v["markers_rate_hz"],
        markers_max_voxels=v["markers_max_voxels"], worlds_dir=worlds,
        max_edit_cells=v["max_edit_cells"], max_steps_per_call=v["max_steps_per_call"],
        threads=v["threads"], executor=v["executor"], live_view_host=v["live_view_host"],
        live_view_port=v["live_view_port"], brush_element=v["brush_element"],
        brush_radius=v["brush_radius"])


#: Parameters that may change while the node runs, and how each is checked.
RUNTIME = ("step_rate_hz", "points_rate_hz", "points_mode", "markers_rate_hz",
           "markers_max_voxels", "max_edit_cells", "max_steps_per_call", "brush_element",
           "brush_radius")

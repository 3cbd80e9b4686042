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
from rclpy.parameter import Parameter as RclpyParameter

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
    "executor": Spec("events", _P.PARAMETER_STRING,
                     "the rclpy executor that spins the node: 'events' "
                     "(rclpy.experimental.EventsExecutor) or 'single_threaded'", read_only=True),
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
    "agent_cmd_timeout_s": Spec(0.5, _P.PARAMETER_DOUBLE,
                                "an agent whose last cmd_vel is older than this (wall clock) "
                                "stops", low=0.001, high=3600.0),
}
EXECUTORS = ("single_threaded", "events")


def default_worlds_dir() -> Path:
    """Where snapshots go when ``worlds_dir`` is '' (``$ROS_HOME/cellworld/worlds``)."""
    return Path(os.environ.get("ROS_HOME", Path.home() / ".ros")) / "cellworld" / "worlds"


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
    agent_cmd_timeout_s: float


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
    unknown = sorted(overrides - set(SPECS) - {"use_sim_time"}
                     - camera_parameter_names(node, camera_names_requested(node))
                     - agent_parameter_names(agent_names_requested(node)))
    if unknown:
        msg = (f"unknown parameter(s) {', '.join(unknown)}; known: {', '.join(sorted(SPECS))}, "
               f"cameras, cameras.<name>.{{{','.join(CAMERA_FIELDS)}}} for each name in "
               f"cameras, qos_overrides.<camera topic>.publisher.<policy>, agents, "
               f"agents.<name>.{{{','.join(AGENT_FIELDS)}}} for each name in agents")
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
    worlds = Path(v["worlds_dir"]) if v["worlds_dir"] else default_worlds_dir()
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
        brush_radius=v["brush_radius"], agent_cmd_timeout_s=v["agent_cmd_timeout_s"])


#: Parameters that may change while the node runs, and how each is checked.
RUNTIME = ("step_rate_hz", "points_rate_hz", "points_mode", "markers_rate_hz",
           "markers_max_voxels", "max_edit_cells", "max_steps_per_call", "brush_element",
           "brush_radius", "agent_cmd_timeout_s")


# -- cameras ----------------------------------------------------------------------------------
# Declared after the world is built (a camera's default pose frames the world): ``cameras``
# names them, then each has ``cameras.<name>.<field>``. Vectors take integers or doubles
# (rclpy makes ``[1, 2, 3]`` an integer array), so they are dynamically typed and checked by
# the camera settings; an unset ``orientation`` or ``look_at`` is NOT_SET.

DEFAULT_CAMERAS = ["main"]
CAMERAS_SPEC = Spec(DEFAULT_CAMERAS, _P.PARAMETER_STRING_ARRAY,
                    "camera names ([] = none); each has cameras.<name>.* parameters",
                    read_only=True)
#: Per camera field: its spec (a None default is filled in per camera: the framing pose).
CAMERA_FIELDS: dict[str, Spec] = {
    "width": Spec(640, _P.PARAMETER_INTEGER, "image width, pixels", low=1, high=8192),
    "height": Spec(480, _P.PARAMETER_INTEGER, "image height, pixels", low=1, high=8192),
    "fov_deg": Spec(60.0, _P.PARAMETER_DOUBLE, "horizontal field of view, degrees",
                    low=1.0, high=179.0),
    "position": Spec(None, _P.PARAMETER_NOT_SET,
                     "[x, y, z] metres, world frame: the optical frame's origin"),
    "orientation": Spec(None, _P.PARAMETER_NOT_SET,
                        "[x, y, z, w] of the optical frame (z forward, x right, y down); "
                        "unset, or look_at unset"),
    "look_at": Spec(None, _P.PARAMETER_NOT_SET,
                    "[x, y, z] metres the camera looks at (+z up; along +-z, +y is image up); "
                    "unset, or orientation unset"),
    "rate_hz": Spec(10.0, _P.PARAMETER_DOUBLE, "at most this many frames a second",
                    low=0.01, high=1000.0),
    "renderer": Spec("traversal", _P.PARAMETER_STRING, "'traversal' (default) or 'open3d'"),
    "mount": Spec("", _P.PARAMETER_STRING,
                  "the agent the camera rides on ('' = none): its pose follows the agent's "
                  "eyes after every step, and set_pose is ignored", read_only=True),
    "mount_offset": Spec(None, _P.PARAMETER_NOT_SET,
                         "a mounted camera's pose in the agent's body frame (x along yaw, z "
                         "up): [x, y, z] metres, or [x, y, z, qx, qy, qz, qw]; unset = the "
                         "eyes' default", read_only=True),
}
#: Camera topics whose QoS may be overridden (qos_overrides.<topic>.publisher.<policy>).
CAMERA_QOS_TOPICS = ("image_raw", "depth/image_raw", "labels/image_raw", "camera_info",
                     "depth/camera_info", "labels/camera_info", "pose")


def camera_parameter(name: str, field: str) -> str:
    return f"cameras.{name}.{field}"


def camera_names_requested(node: Node) -> list[str]:
    """The camera names given as an override (``cameras: []`` arrives as no value), else the
    default."""
    override = node._parameter_overrides.get("cameras")  # noqa: SLF001
    if override is None:
        return list(DEFAULT_CAMERAS)
    value = override.value
    return [] if value is None else [str(v) for v in value] if isinstance(value, list) else []


def camera_parameter_names(node: Node, names: list[str]) -> set[str]:
    """Every parameter name the cameras ``names`` accept, QoS overrides included."""
    out = {"cameras"}
    prefix = f"{node.get_namespace().rstrip('/')}/{node.get_name()}"
    for name in names:
        out |= {camera_parameter(name, field) for field in CAMERA_FIELDS}
        for topic in CAMERA_QOS_TOPICS:
            for policy in ("history", "depth", "reliability"):  # with_default_policies()
                out.add(f"qos_overrides.{prefix}/camera/{name}/{topic}.publisher.{policy}")
    return out


def declare_cameras(node: Node, defaults: dict[str, object]) -> dict[str, dict[str, object]]:
    """Declare ``cameras`` and each camera's fields; their values, by camera and field.

    ``defaults`` fills the fields whose spec has no default (position, look_at). A camera
    given an ``orientation`` has no default ``look_at`` (both set is an error)."""
    try:
        value = node.declare_parameter("cameras", CAMERAS_SPEC.default,
                                       descriptor("cameras", CAMERAS_SPEC)).value
    except Exception as exc:  # rclpy raises several types for a bad value
        msg = f"parameter 'cameras': {exc}"
        raise ConfigError(msg) from None
    names = [] if value is None else list(value)
    bad = [n for n in names if not n or not n.replace("_", "a").isalnum() or n[0].isdigit()]
    if bad or len(set(names)) != len(names):
        msg = (f"parameter 'cameras' must be distinct names of letters, digits and '_' "
               f"(not starting with a digit), got {names}")
        raise ConfigError(msg)
    overrides = node._parameter_overrides  # noqa: SLF001
    out: dict[str, dict[str, object]] = {}
    for name in names:
        given_orientation = camera_parameter(name, "orientation") in overrides
        out[name] = {}
        for field, spec in CAMERA_FIELDS.items():
            full = camera_parameter(name, field)
            default = spec.default if spec.default is not None else defaults.get(field)
            if field == "look_at" and given_orientation:
                default = None
            d = descriptor(full, spec)
            if spec.type == _P.PARAMETER_NOT_SET:
                d.dynamic_typing = True
            try:
                out[name][field] = node.declare_parameter(full, default, d).value
            except Exception as exc:  # rclpy raises several types for a bad value
                msg = f"parameter {full!r}: {exc}"
                raise ConfigError(msg) from None
    return out


# -- agents -----------------------------------------------------------------------------------
# ``agents`` names them, then each has ``agents.<name>.<field>`` (read at start; a reset brings
# them back at these poses). ``position`` is dynamically typed (integers or doubles).

AGENTS_SPEC = Spec([], _P.PARAMETER_STRING_ARRAY,
                   "agents added at start and at every reset ([] = none); each has "
                   "agents.<name>.* parameters", read_only=True)
AGENT_FIELDS: dict[str, Spec] = {
    "position": Spec(None, _P.PARAMETER_NOT_SET,
                     "[x, y, z] metres, world frame: the centre of the body's bottom face",
                     read_only=True),
    "yaw": Spec(0.0, _P.PARAMETER_DOUBLE, "heading, radians (0 = +x, counter-clockwise)",
                read_only=True),
    "size": Spec([1, 1, 2], _P.PARAMETER_INTEGER_ARRAY, "body size in cells [w, d, h]",
                 read_only=True),
    "capacity": Spec(1000, _P.PARAMETER_INTEGER, "most cells it can carry",
                     read_only=True, low=0, high=1_000_000),
}


def agent_parameter(name: str, field: str) -> str:
    return f"agents.{name}.{field}"


def agent_names_requested(node: Node) -> list[str]:
    """The agent names given as an override (``agents: []`` arrives as no value)."""
    override = node._parameter_overrides.get("agents")  # noqa: SLF001
    value = None if override is None else override.value
    return [str(v) for v in value] if isinstance(value, list) else []


def agent_parameter_names(names: list[str]) -> set[str]:
    return {"agents"} | {agent_parameter(n, f) for n in names for f in AGENT_FIELDS}


def declare_agents(node: Node) -> dict[str, dict[str, object]]:
    """Declare ``agents`` and each agent's fields; their values, by agent and field.
    ConfigError for a missing position (names are checked when the agent is added)."""
    try:
        # declared by type: rclpy takes an empty list for a byte array
        value = node.declare_parameter("agents", RclpyParameter.Type.STRING_ARRAY,
                                       descriptor("agents", AGENTS_SPEC)).value
    except Exception as exc:  # rclpy raises several types for a bad value
        msg = f"parameter 'agents': {exc}"
        raise ConfigError(msg) from None
    names = [] if value is None else list(value)
    if len(set(names)) != len(names):
        msg = f"parameter 'agents' must be distinct names, got {names}"
        raise ConfigError(msg)
    out: dict[str, dict[str, object]] = {}
    for name in names:
        out[name] = {}
        for field, spec in AGENT_FIELDS.items():
            full = agent_parameter(name, field)
            d = descriptor(full, spec)
            if spec.type == _P.PARAMETER_NOT_SET:
                d.dynamic_typing = True
            try:
                out[name][field] = node.declare_parameter(full, spec.default, d).value
            except Exception as exc:  # rclpy raises several types for a bad value
                msg = f"parameter {full!r}: {exc}"
                raise ConfigError(msg) from None
        if out[name]["position"] is None:
            msg = (f"agent {name!r} needs {agent_parameter(name, 'position')} [x, y, z] "
                   f"(metres, the centre of the body's bottom face)")
            raise ConfigError(msg)
    return out

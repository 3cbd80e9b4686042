"""Scenes: small YAML descriptions of an initial world (size, voxel size, seed, fills).

Fill coordinates are fractions of the world's size (0 to 1 on each axis), so a scene keeps its
look when ``world_size`` overrides its size. Fills run in order; each is one of

- ``terrain``: columns of ``element`` up to a height map: ``base`` + a central ``peak`` that falls
  to 0 at ``radius`` (fraction of x) + rolling ``noise`` of ``wavelength``; with ``on_top`` the
  heights are measured from the current top of each column (a layer over the terrain);
- ``box``: ``min`` and ``max`` corners;
- ``sphere``: ``centre`` and ``radius`` (fraction of x);

with ``mode`` ``fill`` (vacuum only, the default) or ``replace``.

A scene may also list ``agents`` (docs/agents.md), placed after the fills: each a mapping with
``name``, ``cell`` (the body's lowest cell ``[i, j, k]``, or ``[i, j]``: standing on the highest
solid of its footprint), and optionally ``yaw`` (radians), ``size`` and ``capacity``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from . import agents as bodies
from .elements import ElementTable
from .errors import EditError, SceneError
from .rules import TILE
from .world import World

FILL_KINDS = ("terrain", "box", "sphere")
_FILL_KEYS = {
    "terrain": {"element", "base", "peak", "radius", "noise", "wavelength", "seed", "on_top", "mode"},
    "box": {"element", "min", "max", "mode"},
    "sphere": {"element", "centre", "radius", "mode"},
}
_SCENE_KEYS = {"description", "size", "voxel_size", "origin", "seed", "fills", "agents"}
_AGENT_KEYS = {"name", "cell", "yaw", "size", "capacity"}
#: Sinusoids summed for terrain noise.
NOISE_WAVES = 4


@dataclass(frozen=True)
class Scene:
    name: str
    text: str
    size: tuple[int, int, int]
    voxel_size: float
    origin: tuple[float, float, float]
    seed: int
    fills: tuple[dict, ...]
    agents: tuple[dict, ...] = ()


def find_scene(name_or_path: str, scenes_dir: Path) -> Path:
    """A scene name in ``scenes_dir`` (without .yaml) or a path to a YAML file."""
    candidate = Path(name_or_path)
    if candidate.suffix in (".yaml", ".yml") or "/" in name_or_path:
        if candidate.is_file():
            return candidate
        msg = f"scene file {name_or_path!r} does not exist"
        raise SceneError(msg)
    path = scenes_dir / f"{name_or_path}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in scenes_dir.glob("*.yaml"))
        msg = f"unknown scene {name_or_path!r}; scenes in {scenes_dir}: {', '.join(known)}"
        raise SceneError(msg)
    return path


def load_scene(path: str | Path) -> Scene:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
        document = yaml.safe_load(text)
    except (OSError, yaml.YAMLError) as exc:
        msg = f"{path}: cannot read scene: {exc}"
        raise SceneError(msg) from None
    return scene_from_dict(document, name=path.stem, text=text, source=str(path))


def scene_from_dict(document: Any, name: str, text: str = "", source: str = "<memory>") -> Scene:
    def fail(what: str) -> SceneError:
        return SceneError(f"{source}: {what}")

    if not isinstance(document, dict):
        raise fail("a scene must be a mapping with size, voxel_size, seed and fills")
    unknown = set(document) - _SCENE_KEYS
    if unknown:
        raise fail(f"unknown keys {sorted(unknown)}; allowed: {', '.join(sorted(_SCENE_KEYS))}")
    size = document.get("size")
    if not (isinstance(size, list) and len(size) == 3
            and all(isinstance(n, int) and not isinstance(n, bool) and n >= 2 for n in size)):
        raise fail(f"size must be three integers >= 2, got {size!r}")
    voxel = document.get("voxel_size", 0.1)
    if not isinstance(voxel, (int, float)) or not math.isfinite(voxel) or voxel <= 0:
        raise fail(f"voxel_size must be a positive number of metres, got {voxel!r}")
    origin = document.get("origin", [0.0, 0.0, 0.0])
    if not (isinstance(origin, list) and len(origin) == 3 and all(
            isinstance(v, (int, float)) and math.isfinite(v) for v in origin)):
        raise fail(f"origin must be three finite numbers, got {origin!r}")
    seed = document.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise fail(f"seed must be an integer from 0 to 2**63-1, got {seed!r}")
    fills = document.get("fills", []) or []
    if not isinstance(fills, list):
        raise fail("fills must be a list")
    for index, fill in enumerate(fills):
        if not (isinstance(fill, dict) and len(fill) == 1 and next(iter(fill)) in FILL_KINDS):
            raise fail(f"fills[{index}] must be one of {', '.join(FILL_KINDS)}, got {fill!r}")
        kind, body = next(iter(fill.items()))
        if not isinstance(body, dict) or "element" not in body:
            raise fail(f"fills[{index}] ({kind}) must be a mapping with an element")
        extra = set(body) - _FILL_KEYS[kind]
        if extra:
            raise fail(f"fills[{index}] ({kind}): unknown keys {sorted(extra)}; "
                       f"allowed: {', '.join(sorted(_FILL_KEYS[kind]))}")
        if body.get("mode", "fill") not in ("fill", "replace"):
            raise fail(f"fills[{index}] ({kind}): mode must be fill or replace")
    agents = document.get("agents", []) or []
    if not isinstance(agents, list):
        raise fail("agents must be a list")
    for index, agent in enumerate(agents):
        if not (isinstance(agent, dict) and {"name", "cell"} <= set(agent) <= _AGENT_KEYS):
            raise fail(f"agents[{index}] must be a mapping with name and cell (and optionally "
                       f"yaw, size, capacity), got {agent!r}")
        cell = agent["cell"]
        if not (isinstance(cell, list) and len(cell) in (2, 3) and all(
                isinstance(v, int) and not isinstance(v, bool) for v in cell)):
            raise fail(f"agents[{index}]: cell must be [i, j, k] or [i, j] (whole numbers), "
                       f"got {cell!r}")
    return Scene(name=name, text=text, size=tuple(size), voxel_size=float(voxel),
                 origin=tuple(float(v) for v in origin), seed=seed,
                 fills=tuple(fills), agents=tuple(agents))


def build_world(scene: Scene, table: ElementTable, size: tuple[int, int, int] | None = None,
                voxel_size: float | None = None, origin: tuple[float, float, float] | None = None,
                seed: int | None = None) -> World:
    """The scene's initial world; explicit arguments override the scene's own values.

    Each fill is applied slab by slab (one x-plane at a time) on the cells it can touch, so a
    512³ world needs no temporary array of the whole grid's size."""
    shape = tuple(int(n) for n in (size or scene.size))
    grid = np.zeros(shape, dtype=np.uint8)
    for index, fill in enumerate(scene.fills):
        kind, body = next(iter(fill.items()))
        try:
            element = table.id_of(body["element"])
        except KeyError as exc:
            msg = f"scene {scene.name!r}: fills[{index}]: {exc.args[0]}"
            raise SceneError(msg) from None
        try:
            slabs = _FILL_SLABS[kind](grid, body)
            only_vacuum = body.get("mode", "fill") == "fill"
            for i, (ys, zs), mask in slabs:
                region = grid[i, ys, zs]
                if only_vacuum:
                    mask &= region == 0
                region[mask] = element
        except (TypeError, ValueError, KeyError) as exc:
            msg = f"scene {scene.name!r}: fills[{index}] ({kind}): invalid values: {exc}"
            raise SceneError(msg) from None
    world = World.fresh(grid, table.size,
                        voxel_size=voxel_size if voxel_size is not None else scene.voxel_size,
                        origin=origin if origin is not None else scene.origin,
                        seed=seed if seed is not None else scene.seed)
    if scene.agents:
        _place_agents(world, table, scene)
    return world


def _place_agents(world: World, table: ElementTable, scene: Scene) -> None:
    """The scene's agents, in the order listed (a refusal names the agent)."""
    tables = bodies.agent_tables(table)
    stable = np.zeros(tuple(-(-n // TILE) for n in world.shape), dtype=np.uint8)
    for index, agent in enumerate(scene.agents):
        size = agent.get("size", list(bodies.DEFAULT_SIZE))
        cell = list(agent["cell"])
        try:
            if len(cell) == 2:
                cell.append(standing_height(world.grid, tables.solid, cell, size))
            bodies.add(world, tables, stable, agent["name"], cell, agent.get("yaw", 0.0), size,
                       agent.get("capacity", bodies.DEFAULT_CAPACITY))
        except EditError as exc:
            msg = f"scene {scene.name!r}: agents[{index}]: {exc}"
            raise SceneError(msg) from None


def standing_height(grid: np.ndarray, solid: np.ndarray, column, size) -> int:
    """The lowest k at which a body of ``size`` over ``column`` (i, j) stands above every
    solid of its footprint (0 on an empty floor)."""
    try:
        i, j = (int(v) for v in column)
        w, d = int(size[0]), int(size[1])
    except (TypeError, ValueError, IndexError):
        msg = f"cell {column!r} and size {size!r} must be whole numbers"
        raise EditError(msg) from None
    footprint = grid[max(i, 0):max(i + w, 0), max(j, 0):max(j + d, 0)]
    solid_cells = solid[footprint]
    if not solid_cells.size or not solid_cells.any():
        return 0
    k = np.arange(grid.shape[2])
    return int((np.where(solid_cells, k, -1)).max()) + 1


def _centres(n: int) -> np.ndarray:
    """Cell centres along an axis of ``n`` cells, as fractions of the world."""
    return (np.arange(n) + 0.5) / n


def _span(selected: np.ndarray) -> slice:
    """The cells [first, last] selected along an axis (an empty slice if none)."""
    hits = np.nonzero(selected)[0]
    return slice(int(hits[0]), int(hits[-1]) + 1) if hits.size else slice(0, 0)


def _terrain(grid: np.ndarray, body: dict):
    """Columns from ``base`` to the height map (``on_top``: measured from each column's top)."""
    nx, ny, nz = grid.shape
    x2, y2 = _centres(nx)[:, None], _centres(ny)[None, :]
    height = np.full((nx, ny), float(body.get("base", 0.0)))
    peak, radius = float(body.get("peak", 0.0)), float(body.get("radius", 0.5))
    if peak:
        r = np.hypot(x2 - 0.5, y2 - 0.5) / radius
        height += peak * np.clip(1 - r * r, 0, None)
    noise, wavelength = float(body.get("noise", 0.0)), float(body.get("wavelength", 0.25))
    if noise:
        rng = np.random.default_rng(int(body.get("seed", 0)))
        for _ in range(NOISE_WAVES):
            angle, phase = rng.uniform(0, 2 * np.pi, size=2)
            along = x2 * np.cos(angle) + y2 * np.sin(angle)
            height += noise / NOISE_WAVES * np.sin(2 * np.pi * along / wavelength + phase)
    top = np.round(height * nz).astype(np.int64)
    on_top = body.get("on_top", False)
    k = np.arange(nz).reshape(1, -1)
    everything = (slice(None), slice(None))
    for i in range(nx):
        base = np.zeros(ny, dtype=np.int64)
        column_top = top[i]
        if on_top:
            occupied = grid[i] != 0
            base = np.where(occupied.any(axis=1), nz - np.argmax(occupied[:, ::-1], axis=1), 0)
            column_top = base + np.maximum(column_top, 0)
        yield i, everything, (k >= base[:, None]) & (k < column_top[:, None])


def _box(grid: np.ndarray, body: dict):
    """Cells whose centre lies in [min, max] (fractions, inclusive)."""
    lo, hi = (np.asarray(body[key], dtype=float) for key in ("min", "max"))
    if lo.shape != (3,) or hi.shape != (3,):
        raise ValueError("min and max need three fractions each")
    xs, ys, zs = (_span((c >= lo[a]) & (c <= hi[a]))
                  for a, c in enumerate(_centres(n) for n in grid.shape))
    for i in range(grid.shape[0])[xs]:
        yield i, (ys, zs), np.ones((ys.stop - ys.start, zs.stop - zs.start), dtype=bool)


def _sphere(grid: np.ndarray, body: dict):
    """Cells whose centre lies within ``radius`` (a fraction of x) of ``centre``."""
    nx, ny, nz = grid.shape
    c = np.asarray(body["centre"], dtype=float)
    if c.shape != (3,):
        raise ValueError("centre needs three fractions")
    r = float(body["radius"]) * nx  # in cells
    dx2, dy2, dz2 = (((_centres(n) - c[a]) * n) ** 2 for a, n in enumerate(grid.shape))
    xs, ys, zs = (_span(d2 <= r * r) for d2 in (dx2, dy2, dz2))
    for i in range(nx)[xs]:
        yield i, (ys, zs), dx2[i] + dy2[ys, None] + dz2[None, zs] <= r * r


_FILL_SLABS = {"terrain": _terrain, "box": _box, "sphere": _sphere}

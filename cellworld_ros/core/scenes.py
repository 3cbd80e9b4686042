"""Scenes: small YAML descriptions of an initial world (size, voxel size, seed, fills).

Fill coordinates are fractions of the world's size (0 to 1 on each axis), so a scene keeps its
look when ``world_size`` overrides its size. Fills run in order; each is one of

- ``terrain``: columns of ``element`` up to a height map: ``base`` + a central ``peak`` that falls
  to 0 at ``radius`` (fraction of x) + rolling ``noise`` of ``wavelength``; with ``on_top`` the
  heights are measured from the current top of each column (a layer over the terrain);
- ``box``: ``min`` and ``max`` corners;
- ``sphere``: ``centre`` and ``radius`` (fraction of x);

with ``mode`` ``fill`` (vacuum only, the default) or ``replace``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .elements import ElementTable
from .errors import SceneError
from .world import World

FILL_KINDS = ("terrain", "box", "sphere")
_FILL_KEYS = {
    "terrain": {"element", "base", "peak", "radius", "noise", "wavelength", "seed", "on_top", "mode"},
    "box": {"element", "min", "max", "mode"},
    "sphere": {"element", "centre", "radius", "mode"},
}
_SCENE_KEYS = {"description", "size", "voxel_size", "origin", "seed", "fills"}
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
    return Scene(name=name, text=text, size=tuple(size), voxel_size=float(voxel),
                 origin=tuple(float(v) for v in origin), seed=seed,
                 fills=tuple(fills))


def build_world(scene: Scene, table: ElementTable, size: tuple[int, int, int] | None = None,
                voxel_size: float | None = None, origin: tuple[float, float, float] | None = None,
                seed: int | None = None) -> World:
    """The scene's initial world; explicit arguments override the scene's own values."""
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
            mask = _FILL_MASKS[kind](grid, body)
        except (TypeError, ValueError, KeyError) as exc:
            msg = f"scene {scene.name!r}: fills[{index}] ({kind}): invalid values: {exc}"
            raise SceneError(msg) from None
        if body.get("mode", "fill") == "fill":
            mask &= grid == 0
        grid[mask] = element
    return World.fresh(grid, table.size,
                       voxel_size=voxel_size if voxel_size is not None else scene.voxel_size,
                       origin=origin if origin is not None else scene.origin,
                       seed=seed if seed is not None else scene.seed)


def _centres(grid: np.ndarray) -> list[np.ndarray]:
    """Cell centres as fractions of the world, per axis, broadcastable."""
    nx, ny, nz = grid.shape
    return [((np.arange(n) + 0.5) / n).reshape(shape)
            for n, shape in ((nx, (-1, 1, 1)), (ny, (1, -1, 1)), (nz, (1, 1, -1)))]


def _terrain(grid: np.ndarray, body: dict) -> np.ndarray:
    nx, ny, nz = grid.shape
    x, y, z = _centres(grid)
    x2, y2 = x[:, :, 0], y[:, :, 0]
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
    if body.get("on_top", False):
        occupied = grid != 0
        ground = np.where(occupied.any(axis=2), nz - np.argmax(occupied[:, :, ::-1], axis=2), 0)
        top = ground + np.maximum(top, 0)
        base = ground
    else:
        base = np.zeros_like(top)
    k = np.arange(nz).reshape(1, 1, -1)
    return (k >= base[:, :, None]) & (k < top[:, :, None])


def _box(grid: np.ndarray, body: dict) -> np.ndarray:
    x, y, z = _centres(grid)
    lo, hi = (np.asarray(body[key], dtype=float) for key in ("min", "max"))
    if lo.shape != (3,) or hi.shape != (3,):
        raise ValueError("min and max need three fractions each")
    return ((x >= lo[0]) & (x <= hi[0]) & (y >= lo[1]) & (y <= hi[1])
            & (z >= lo[2]) & (z <= hi[2]))


def _sphere(grid: np.ndarray, body: dict) -> np.ndarray:
    nx, ny, nz = grid.shape
    x, y, z = _centres(grid)
    c = np.asarray(body["centre"], dtype=float)
    if c.shape != (3,):
        raise ValueError("centre needs three fractions")
    r = float(body["radius"]) * nx  # in cells
    return ((x - c[0]) * nx) ** 2 + ((y - c[1]) * ny) ** 2 + ((z - c[2]) * nz) ** 2 <= r * r


_FILL_MASKS = {"terrain": _terrain, "box": _box, "sphere": _sphere}

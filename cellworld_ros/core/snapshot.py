"""Snapshots: one file holding a whole world and its element table.

The file is a NumPy ``.npz`` archive (zip, with CRCs) of the grid, the ledger terms and one JSON
header (format version, voxel size, origin, seed, step, offsets, element table, agents, state
hash). Version 2 added the agents; a version 1 file (no agents) still loads.
It is written to a temporary file beside the target, flushed to disk and renamed over it, so a
reader sees the old snapshot or the new one, never half of one. Loading checks everything and
raises :class:`SnapshotError` before anything is returned.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from .agents import Agents
from .elements import ElementTable, element_table_from_dict
from .errors import ElementTableError, SnapshotError
from .ledger import FIELDS, Ledger, undefined_ids
from .world import World, state_hash

FORMAT = "cellworld-snapshot"
FORMAT_VERSION = 2
#: Versions this build reads (1: before agents).
READABLE_VERSIONS = (1, 2)


def save_snapshot(path: str | Path, world: World, table: ElementTable, scene: str = "") -> str:
    """Write ``world`` atomically to ``path``; returns its state hash."""
    path = Path(path)
    digest = state_hash(world)
    header = {
        "format": FORMAT, "version": FORMAT_VERSION, "voxel_size": world.voxel_size,
        "origin": list(world.origin), "seed": world.seed, "step": world.step,
        "offsets": list(world.offsets), "elements": table.to_dict(), "state_hash": digest,
        "scene": scene, "agents": world.agents.to_dict(),
    }
    arrays = {"grid": world.grid, "header": np.frombuffer(json.dumps(header).encode(), np.uint8)}
    arrays.update({f"ledger_{f}": getattr(world.ledger, f) for f in FIELDS})
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            np.savez_compressed(handle, **arrays)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        msg = f"{path}: cannot write snapshot: {exc.strerror or exc}"
        raise SnapshotError(msg) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return digest


def load_snapshot(path: str | Path) -> tuple[World, ElementTable, dict]:
    """Read and check a snapshot: the world, its element table and the header."""
    path = Path(path)

    def fail(what: str) -> SnapshotError:
        return SnapshotError(f"{path}: {what}")

    try:
        with np.load(path, allow_pickle=False) as archive:
            contents = {name: archive[name] for name in archive.files}
    except FileNotFoundError:
        raise fail("no such snapshot") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise fail(f"not a readable snapshot (corrupt or truncated?): {exc}") from None
    expected = {"grid", "header", *(f"ledger_{f}" for f in FIELDS)}
    if set(contents) != expected:
        raise fail(f"not a cellworld snapshot: holds {sorted(contents)}")
    try:
        header = json.loads(contents["header"].tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise fail(f"header is not valid JSON: {exc}") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise fail("not a cellworld snapshot (format tag missing)")
    if header.get("version") not in READABLE_VERSIONS:
        raise fail(f"snapshot format version {header.get('version')!r} is not supported "
                   f"(this build reads versions {', '.join(map(str, READABLE_VERSIONS))})")
    try:
        table = element_table_from_dict(header["elements"], source=f"{path} (element table)")
    except (KeyError, ElementTableError) as exc:
        raise fail(f"element table invalid: {exc}") from None
    grid = contents["grid"]
    if grid.dtype != np.uint8 or grid.ndim != 3 or min(grid.shape) < 2:
        raise fail(f"grid must be a 3D uint8 array with every size >= 2, got {grid.dtype} "
                   f"{grid.shape}")
    unknown = undefined_ids(grid, (e.id for e in table.elements))
    if unknown:
        raise fail(f"grid holds element ids {unknown} that its table does not define")
    try:
        ledger = Ledger(*(np.asarray(contents[f"ledger_{f}"], dtype=np.int64) for f in FIELDS))
        offsets = tuple(int(v) for v in header["offsets"])
        agents = Agents.none(table.size)
        if header["version"] >= 2:
            agents = Agents.from_dict(header["agents"], table.size)
        world = World(grid=np.ascontiguousarray(grid), voxel_size=float(header["voxel_size"]),
                      origin=tuple(float(v) for v in header["origin"]), seed=int(header["seed"]),
                      step=int(header["step"]), offsets=offsets, ledger=ledger, agents=agents)
    except (KeyError, TypeError, ValueError) as exc:
        raise fail(f"header incomplete or invalid: {exc}") from None
    if len(agents) and not _bodies_in_grid(world, table):
        raise fail("the agents' bodies do not match the agent cells of the grid")
    if len(offsets) != 3 or any(o not in (0, 1) for o in offsets):
        raise fail(f"partition offsets must be three 0/1 values, got {header['offsets']!r}")
    if any(getattr(ledger, f).shape != (table.size,) for f in FIELDS):
        raise fail("ledger does not match the element table")
    if state_hash(world) != header.get("state_hash"):
        raise fail("state hash does not match the contents (the file was altered)")
    if not ledger.balanced(grid, world.carried()):
        raise fail("ledger does not balance against the grid and what agents carry")
    return world, table, header


def _bodies_in_grid(world: World, table: ElementTable) -> bool:
    """Whether the grid's agent cells are exactly the agents' bodies, inside the world."""
    try:
        agent_id = table.id_of("agent")
    except KeyError:
        return False
    bodies = np.zeros(world.shape, dtype=bool)
    for a in range(len(world.agents)):
        lo, hi = world.agents.box(a)
        hi = hi + 1
        if (lo < 0).any() or (hi > np.array(world.shape)).any() or bodies[
                lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]].any():
            return False
        bodies[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]] = True
    return bool(np.array_equal(bodies, world.grid == agent_id))

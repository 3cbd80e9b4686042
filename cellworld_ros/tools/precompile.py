"""Compile the kernels into numba's cache ahead of a first start: ``./dev setup`` runs it
(``python -m cellworld_ros.tools.precompile``), and the node's kernel loader runs the same parts
on a thread of its own while the node already serves.

Each part calls a public entry point on a tiny input of the types the node uses, so that numba
compiles (or loads from its cache) exactly the specialisations a start needs: the step kernel
with the settled-tile pass, the agents' step where the element table has agents, the state hash
and the cell counts, the cloud, the foxglove voxel grid, and a small camera frame.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator

import numpy as np

from ..core import ElementTable, Simulation, World, count_elements, state_hash

#: The parts stepping waits for (a step of a world with agents runs both kernels), first.
STEP, AGENTS = "step kernel", "agents' step"
STEPPING = (STEP, AGENTS)


def _step(grid: np.ndarray, table: ElementTable) -> None:
    Simulation(World.fresh(grid.copy(), table.size), table).step(2)


def _agents(grid: np.ndarray, table: ElementTable) -> None:
    empty = np.zeros_like(grid)  # room for a body, whatever the probe holds
    sim = Simulation(World.fresh(empty, table.size), table)
    if not hasattr(sim, "add_agent") or "agent" not in {e.name for e in table.elements}:
        return  # no agents in this version or in this table: nothing to compile
    sim.add_agent("precompile", (1, 1, 0))
    sim.act("precompile", "forward")
    sim.step(1)
    sim.agent("precompile")


def _summaries(grid: np.ndarray, table: ElementTable) -> None:
    world = World.fresh(grid.copy(), table.size)
    state_hash(world)
    count_elements(world.grid, table.size)


def _cloud(grid: np.ndarray, table: ElementTable) -> None:
    from ..render.cloud import point_buffer
    point_buffer(grid, (0.0, 0.0, 0.0), 0.1, table.colors, "auto")


def _voxel_grid(grid: np.ndarray, table: ElementTable) -> None:
    from ..render.voxel_grid import voxel_bytes
    voxel_bytes(grid, table.colors)


def _camera(grid: np.ndarray, table: ElementTable) -> None:
    from ..render.camera import Camera, Intrinsics, Pose
    from ..render.scene import VoxelScene
    from ..render.traversal import TraversalRenderer
    scene = VoxelScene(grid, (0.0, 0.0, 0.0), 0.1, table.colors, 0)
    high = np.array(grid.shape) * 0.1
    camera = Camera(Intrinsics(8, 8, 60.0), Pose.looking_at(high * 2.0, high * 0.5))
    TraversalRenderer().render(scene, camera)


#: (name, part), in the order a start needs them.
PARTS: tuple[tuple[str, Callable[[np.ndarray, ElementTable], None]], ...] = (
    (STEP, _step), (AGENTS, _agents), ("state hash", _summaries), ("cloud", _cloud),
    ("voxel grid", _voxel_grid), ("camera", _camera))


def probe_grid(grid: np.ndarray) -> np.ndarray:
    """A corner of ``grid`` (at most 8 cells a side), a copy of the same type: compiling is
    the cost, not the work."""
    return np.ascontiguousarray(grid[:8, :8, :8]).copy()


def compile_parts(grid: np.ndarray, table: ElementTable,
                  ) -> Iterator[tuple[str, float, Exception | None]]:
    """Run every part on a probe of ``grid``: (name, seconds, error or None) as each ends. A
    part that fails does not stop the others."""
    probe = probe_grid(grid)
    for name, part in PARTS:
        start = time.perf_counter()
        try:
            part(probe, table)
        except Exception as exc:  # noqa: BLE001 - reported; the node compiles it again at need
            yield name, time.perf_counter() - start, exc
            continue
        yield name, time.perf_counter() - start, None


def main() -> int:
    """Compile the kernels on the default scene (island) and table; 1 if a part failed."""
    from ..core import build_world, load_element_table, load_scene
    from ..core.jit import CACHE_DIR
    from ..ros.paths import config_dir
    table = load_element_table(config_dir() / "elements.yaml")
    grid = build_world(load_scene(config_dir() / "scenes" / "island.yaml"), table).grid
    print(f"compiling the kernels into {CACHE_DIR or 'no cache (not writable)'}", flush=True)
    failed = []
    started = time.perf_counter()
    for name, seconds, error in compile_parts(grid, table):
        if error is None:
            print(f"  {name}: {seconds:.1f} s", flush=True)
        else:
            print(f"  {name}: FAILED after {seconds:.1f} s: {type(error).__name__}: {error}",
                  flush=True)
            failed.append(name)
    print(f"kernels compiled in {time.perf_counter() - started:.1f} s"
          + (f"; failed: {', '.join(failed)}" if failed else ""), flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

"""The world state: all there is (rules.md), and its digest."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np

from .agents import Agents
from .kernels.summary import CHUNK_WORDS, chunk_digests
from .ledger import Ledger


@dataclass
class World:
    """A box of cells and everything its future depends on.

    ``grid[i, j, k]`` is the element id of cell (i, j, k); the cell spans
    ``origin + [i, i+1) x [j, j+1) x [k, k+1) * voxel_size`` metres, +z up. ``offsets`` is the
    partition the next step uses; ``step`` counts the steps done; ``agents`` are the bodies in
    it (none by default: then the world is exactly what it was before agents existed).
    """

    grid: np.ndarray
    voxel_size: float
    origin: tuple[float, float, float]
    seed: int
    step: int
    offsets: tuple[int, int, int]
    ledger: Ledger
    agents: Agents = field(default=None)

    def __post_init__(self) -> None:
        if self.agents is None:
            self.agents = Agents.none(self.ledger.initial.size)

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.grid.shape  # NumPy's: a tuple of Python ints already

    @classmethod
    def fresh(cls, grid: np.ndarray, table_size: int, voxel_size: float = 0.1,
              origin: tuple[float, float, float] = (0.0, 0.0, 0.0), seed: int = 0) -> World:
        """A world at step 0 on ``grid``, its ledger opened on the grid's counts."""
        return cls(grid=grid, voxel_size=float(voxel_size), origin=tuple(origin), seed=int(seed),
                   step=0, offsets=(0, 0, 0), ledger=Ledger.opened_on(grid, table_size))

    def copy(self) -> World:
        return World(self.grid.copy(), self.voxel_size, self.origin, self.seed, self.step,
                     self.offsets, self.ledger.copy(), self.agents.copy())

    def carried(self) -> np.ndarray:
        """Cells the agents carry, per element id: on the ledger beside the grid."""
        return self.agents.carried_counts()


def state_hash(world: World) -> str:
    """Digest of grid, shape, step, seed, partition offsets and agents (hex, 128 bits).

    The grid goes through fast parallel chunk digests (fixed chunks: the same whatever the
    thread count), which BLAKE2b then folds with the header and the tail bytes.
    """
    flat = np.ascontiguousarray(world.grid).reshape(-1)
    whole = flat.size // 8 * 8
    words = flat[:whole].view(np.uint64)
    chunks = np.empty((max(1, -(-words.size // CHUNK_WORDS)), 2), dtype=np.uint64)
    chunk_digests(words, chunks)
    digest = hashlib.blake2b(digest_size=16)
    header = np.array([*world.shape, world.step, world.seed, *world.offsets], dtype=np.int64)
    digest.update(header.tobytes())
    digest.update(chunks.tobytes())
    digest.update(flat[whole:].tobytes())
    if len(world.agents):  # a world without agents keeps the digest it had before agents
        digest.update(world.agents.digest_bytes())
    return digest.hexdigest()

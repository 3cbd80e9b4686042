"""The partition schedule of the Margolus blocks (rules.md, "The step").

The offsets used by step ``s`` are part of the world state. They start at (0, 0, 0); z alternates
every step (a falling voxel falls every step); x and y flip every step, except that each axis, on
its own, keeps its offset with probability 1/8 at a step picked by the counter-based generator
(so a resting voxel meets every position of its block, and a gas voxel flies in straight runs
that now and then change course).
"""

from __future__ import annotations

import numpy as np

from .jit import jit
from .rng import DOMAIN_PARTITION, keyed_bits, step_key

#: An axis keeps its offset when these low bits of its hash are all zero: probability 1/8.
KEEP_MASK = 7


@jit
def _keeps(seed: int, step: int, axis: int) -> bool:
    bits = keyed_bits(step_key(seed, step, DOMAIN_PARTITION), axis, 0, 0)
    return (bits & np.uint64(KEEP_MASK)) == 0


def next_offsets(seed: int, step: int, offsets: tuple[int, int, int]) -> tuple[int, int, int]:
    """The offsets of step ``step`` given those of step ``step - 1``."""
    ox, oy, _ = offsets
    x = ox if _keeps(seed, step, 0) else 1 - ox
    y = oy if _keeps(seed, step, 1) else 1 - oy
    return (x, y, step % 2)


def describe() -> dict:
    """The schedule as ``~/world_info`` documents it."""
    return {
        "block": [2, 2, 2],
        "start": [0, 0, 0],
        "z": "alternates every step",
        "x_y": f"flip every step, except each axis keeps its offset with probability "
               f"1/{KEEP_MASK + 1} (counter-based generator keyed by seed, step, axis)",
    }

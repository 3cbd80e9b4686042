"""The counter-based generator: a pure function of (seed, step, key), no state.

SplitMix64 (its finaliser over ``key * GAMMA``). Every random choice of the automaton comes from
here, so a world is a function of its seed, its initial grid and its edits, whatever the number
of threads, the order in which blocks are processed, or which settled regions are skipped.
"""

from __future__ import annotations

import numpy as np

from .jit import jit, jit_inline

#: Domains keep the streams of different uses apart.
DOMAIN_BLOCK = 0x426C6F636B  # "Block": turn and candidate order within a block
DOMAIN_PARTITION = 0x5061727469  # "Parti": whether an axis keeps its offset

GAMMA = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31 = np.uint64(30), np.uint64(27), np.uint64(31)
#: Bits per block coordinate in a block's key (2**21 blocks per axis is far beyond any world).
_KEY_BITS_Y, _KEY_BITS_Z = np.uint64(21), np.uint64(42)


@jit_inline
def mix64(z: np.uint64) -> np.uint64:
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@jit
def step_key(seed: int, step: int, domain: int) -> np.uint64:
    """The key of one (seed, step, domain): every block's bits of that step derive from it."""
    return mix64(mix64(np.uint64(seed) ^ np.uint64(domain)) ^ np.uint64(step))


@jit_inline
def keyed_bits(key: np.uint64, a: int, b: int, c: int) -> np.uint64:
    """64 random bits for (a, b, c) under ``key``; a, b, c are non-negative and < 2**21."""
    counter = np.uint64(a) | (np.uint64(b) << _KEY_BITS_Y) | (np.uint64(c) << _KEY_BITS_Z)
    return mix64(key + counter * GAMMA)

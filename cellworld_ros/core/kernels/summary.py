"""Whole-grid summaries in parallel: cells per element, and the chunk digests of the state hash.

Both split the grid into fixed chunks, so the result does not depend on the thread count.
"""

from __future__ import annotations

import numpy as np
from numba import prange

from ..jit import jit_parallel

#: Words (8 bytes) per chunk of the digest.
CHUNK_WORDS = 8192
#: Cells per chunk of the count.
COUNT_CHUNK = 1 << 16
_M1 = np.uint64(0x9E3779B97F4A7C15)
_M2 = np.uint64(0xC2B2AE3D27D4EB4F)
_S29, _S31 = np.uint64(29), np.uint64(31)


@jit_parallel
def chunk_digests(words, out) -> None:
    """Two 64-bit lanes per chunk of ``words`` (uint64); ``out`` is (chunks, 2) uint64."""
    n = words.size
    for c in prange(out.shape[0]):
        h1 = _M2 ^ np.uint64(c)
        h2 = _M1 + np.uint64(c)
        for i in range(c * CHUNK_WORDS, min(n, (c + 1) * CHUNK_WORDS)):
            w = words[i]
            h1 = (h1 ^ w) * _M1
            h1 ^= h1 >> _S29
            h2 = (h2 + w) * _M2
            h2 ^= h2 >> _S31
        out[c, 0] = h1
        out[c, 1] = h2


@jit_parallel
def count_ids(flat, size, out) -> None:
    """Cells per id of ``flat`` (uint8) into ``out`` (int64, ``size``)."""
    chunks = (flat.size + COUNT_CHUNK - 1) // COUNT_CHUNK
    # four interleaved histograms per chunk: runs of one id do not wait on one counter
    partial = np.zeros((chunks, 4, 256), dtype=np.int64)
    for c in prange(chunks):
        for i in range(c * COUNT_CHUNK, min(flat.size, (c + 1) * COUNT_CHUNK)):
            partial[c, i & 3, flat[i]] += 1
    for e in range(size):
        total = 0
        for c in range(chunks):
            for lane in range(4):
                total += partial[c, lane, e]
        out[e] = total

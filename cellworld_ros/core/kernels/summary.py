"""Whole-grid summaries in parallel: cells per element, and the chunk digests of the state hash.

Both split the grid into fixed chunks, so the result does not depend on the thread count.
"""

from __future__ import annotations

import numpy as np
from numba import prange

from ..jit import jit, jit_inline, jit_parallel

#: Words (8 bytes) per chunk of the digest.
CHUNK_WORDS = 8192
#: Cells per chunk of the count.
COUNT_CHUNK = 1 << 16
_M1 = np.uint64(0x9E3779B97F4A7C15)
_M2 = np.uint64(0xC2B2AE3D27D4EB4F)
_S29, _S31 = np.uint64(29), np.uint64(31)


#: Chunks digested side by side by one thread: each chunk's digest is a chain of dependent
#: multiplies, so one chain at a time leaves the core waiting on each; four keep it busy (the
#: loop of chunk_digests is written out for four).
CHUNKS_AT_ONCE = 4


@jit_inline
def _start(c):
    """Chunk c's two lanes before its first word."""
    return _M2 ^ np.uint64(c), _M1 + np.uint64(c)


@jit_inline
def _mix(h1, h2, w):
    """One word into a chunk's two lanes."""
    h1 = (h1 ^ w) * _M1
    h2 = (h2 + w) * _M2
    return h1 ^ (h1 >> _S29), h2 ^ (h2 >> _S31)


@jit_parallel
def chunk_digests(words, out) -> None:
    """Two 64-bit lanes per chunk of ``words`` (uint64); ``out`` is (chunks, 2) uint64.

    Chunk c's lanes start from c and take its words in order; four whole chunks go through
    one loop together (the same digests, computed four at a time)."""
    n = words.size
    chunks = out.shape[0]
    for g in prange((chunks + CHUNKS_AT_ONCE - 1) // CHUNKS_AT_ONCE):
        c = g * CHUNKS_AT_ONCE
        if (c + CHUNKS_AT_ONCE) * CHUNK_WORDS <= n:  # four whole chunks
            a1, a2 = _start(c)
            b1, b2 = _start(c + 1)
            c1, c2 = _start(c + 2)
            d1, d2 = _start(c + 3)
            base = c * CHUNK_WORDS
            for i in range(base, base + CHUNK_WORDS):
                a1, a2 = _mix(a1, a2, words[i])
                b1, b2 = _mix(b1, b2, words[i + CHUNK_WORDS])
                c1, c2 = _mix(c1, c2, words[i + 2 * CHUNK_WORDS])
                d1, d2 = _mix(d1, d2, words[i + 3 * CHUNK_WORDS])
            out[c, 0], out[c, 1] = a1, a2
            out[c + 1, 0], out[c + 1, 1] = b1, b2
            out[c + 2, 0], out[c + 2, 1] = c1, c2
            out[c + 3, 0], out[c + 3, 1] = d1, d2
        else:  # the last, partial group: a chunk at a time
            for k in range(c, min(chunks, c + CHUNKS_AT_ONCE)):
                h1, h2 = _start(k)
                for i in range(k * CHUNK_WORDS, min(n, (k + 1) * CHUNK_WORDS)):
                    h1, h2 = _mix(h1, h2, words[i])
                out[k, 0], out[k, 1] = h1, h2


@jit_inline
def _count_run(flat, lo: int, hi: int, lanes) -> None:
    """Add the ids of ``flat[lo:hi]`` to ``lanes`` (4, 256): four interleaved histograms, so
    that runs of one id do not wait on one counter."""
    for i in range(lo, hi):
        lanes[i & 3, flat[i]] += 1


@jit_inline
def _total_ids(partial, size: int, out) -> None:
    """``out[e]``: the counts of id e over every chunk and lane of ``partial``."""
    for e in range(size):
        total = 0
        for c in range(partial.shape[0]):
            for lane in range(4):
                total += partial[c, lane, e]
        out[e] = total


@jit_parallel
def count_ids(flat, size, out) -> None:
    """Cells per id of ``flat`` (uint8) into ``out`` (int64, ``size``)."""
    chunks = (flat.size + COUNT_CHUNK - 1) // COUNT_CHUNK
    partial = np.zeros((chunks, 4, 256), dtype=np.int64)
    for c in prange(chunks):
        _count_run(flat, c * COUNT_CHUNK, min(flat.size, (c + 1) * COUNT_CHUNK), partial[c])
    _total_ids(partial, size, out)


@jit
def count_ids_serial(flat, size, out) -> None:
    """:func:`count_ids` on the calling thread: for a grid of one chunk, where starting the
    parallel loop costs more than the count (an env's reset counts its new world)."""
    partial = np.zeros((1, 4, 256), dtype=np.int64)
    _count_run(flat, 0, flat.size, partial[0])
    _total_ids(partial, size, out)


@jit_inline
def _book_reactions(counts, consumes, produces, consumed, produced) -> None:
    """A step's reactions on the ledger: ``counts[g, r]`` firings of reaction r by group g,
    each turning the cells ``consumes[r]`` (per id) into ``produces[r]``, added to
    ``consumed`` and ``produced`` in place (in integers: ``fired @ consumes``)."""
    for r in range(consumes.shape[0]):
        fired = 0
        for g in range(counts.shape[0]):
            fired += counts[g, r]
        if fired:
            for e in range(consumes.shape[1]):
                consumed[e] += fired * consumes[r, e]
                produced[e] += fired * produces[r, e]


@jit
def book_reactions(counts, consumes, produces, consumed, produced) -> None:
    """:func:`_book_reactions` from Python (one call: a small world's step is tens of
    microseconds, and summing the counts with NumPy first cost several)."""
    _book_reactions(counts, consumes, produces, consumed, produced)

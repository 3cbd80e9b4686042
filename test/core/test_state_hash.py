"""The state hash: its chunk digests are the documented chain, however the kernel computes them."""

import numba
import numpy as np
import pytest

from cellworld_ros.core import set_threads
from cellworld_ros.core.kernels.summary import CHUNK_WORDS, chunk_digests

M1, M2 = 0x9E3779B97F4A7C15, 0xC2B2AE3D27D4EB4F
MASK = (1 << 64) - 1


def reference_digests(words: np.ndarray) -> np.ndarray:
    """Chunk c's two lanes start from c and take its words one by one, in order."""
    chunks = max(1, -(-words.size // CHUNK_WORDS))
    out = np.empty((chunks, 2), dtype=np.uint64)
    for c in range(chunks):
        h1, h2 = M2 ^ c, (M1 + c) & MASK
        for w in words[c * CHUNK_WORDS:(c + 1) * CHUNK_WORDS].tolist():
            h1 = ((h1 ^ w) * M1) & MASK
            h1 ^= h1 >> 29
            h2 = ((h2 + w) * M2) & MASK
            h2 ^= h2 >> 31
        out[c] = h1, h2
    return out


# whole groups of four chunks, a partial group, a partial last chunk, and fewer than four chunks
@pytest.mark.parametrize("chunks", [4, 5, 7.5, 2.25, 0.5])
@pytest.mark.parametrize("threads", [1, 2])
def test_chunk_digests_follow_the_chain_chunk_by_chunk(chunks, threads):
    words = np.random.default_rng(3).integers(0, 2**63, int(chunks * CHUNK_WORDS),
                                               dtype=np.uint64)
    out = np.empty((max(1, -(-words.size // CHUNK_WORDS)), 2), dtype=np.uint64)
    before = numba.get_num_threads()
    set_threads(threads)
    try:
        chunk_digests(words, out)
    finally:
        set_threads(before)
    np.testing.assert_array_equal(out, reference_digests(words))

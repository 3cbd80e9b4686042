"""The Margolus step kernel: every 2x2x2 block of the current partition, in parallel.

Local cell index within a block: ``lx + 2*ly + 4*lz``, so every candidate target of a rule is the
mover's index XOR a mask (bit 0 flips x, bit 1 flips y, bit 2 flips z). Cells outside the box are
read as ``wall``, which never acts and never yields.

Random choices (rules.md): for each block, the counter-based generator keyed by the block's index
gives 64 bits; ``r = bits >> 1`` fixes (bit layout shared with the reference in test/naive_ca.py)
- the turn order: the top layer before the bottom one (what falls moves first); within a layer
  the four cells go round the square (Gray code order of ``lx + 2*ly``) from start ``r & 3``
  (top; ``(r >> 3) & 3`` bottom), backwards when bit 2 (bottom: bit 5) is set;
- the order of equivalent candidates: ``(r >> 8) % 1296`` holds four base-6 digits, the
  permutations of Slide, Flow and Unbound's two-axis and one-axis tiers.
They only order candidates: whether a block can change does not depend on them, so a block that
cannot change is skipped exactly (the settled-tile cache below).

Settled-tile cache: ``stable[tile]`` has bit ``p`` set when every block of partition ``p`` that
touches the tile is known not to change. Such blocks are skipped. A change of any cell clears
the bits of every tile within one cell of it (through ``dirty``, applied after the step).
"""

from __future__ import annotations

import numpy as np
from numba import prange

from ..jit import jit, jit_inline, jit_parallel
from ..rng import keyed_bits

NOTHING, MOVE, REACT, SWAP = 0, 1, 2, 3
GRAVITY, SLIDE, FLOW, UNBOUND = 1, 2, 3, 4
#: Cells per tile edge of the settled-tile cache (even, so a tile holds whole blocks).
TILE = 8
_HALF_TILE = TILE // 2
#: Interleaved groups of tile columns: balances threads whatever the matter's layout.
GROUPS = 64


@jit_inline
def _perm3(p: int, k: int) -> int:
    """The k-th item of permutation p (0..5) of (0, 1, 2)."""
    first = p >> 1
    if k == 0:
        return first
    s = p & 1
    if k == 1:
        return (first + 1 + s) % 3
    return (first + 2 - s) % 3


@jit_inline
def _mask(rule: int, tier: int, p: int, k: int) -> int:
    """XOR mask of the k-th candidate of a rule tier under permutation p."""
    m = _perm3(p, k)
    if rule == SLIDE:
        return 5 + m  # down and across: 4|1, 4|2, 4|3
    if rule == FLOW:
        return 1 + m  # across on the same level: 1, 2, 3
    if tier == 1:
        return 7 ^ (4 >> m)  # two axes: 3, 5, 6
    return 1 << m  # one axis: 1, 2, 4


@jit_inline
def _transact(cells, c, t, used, action, product_mover, product_target, reaction_index,
              counts, g) -> int:
    """Try mover ``c`` on target ``t``; the new ``used`` mask, or -1 if nothing happened."""
    if used & (1 << t):
        return -1
    a = cells[c]
    b = cells[t]
    act = action[a, b]
    if act == NOTHING:
        return -1
    if act == MOVE or act == SWAP:
        cells[t] = a
        cells[c] = b
    else:
        cells[c] = product_mover[a, b]
        cells[t] = product_target[a, b]
        counts[g, reaction_index[a, b]] += 1
    return used | (1 << c) | (1 << t)


@jit_inline
def _turn(cells, c, used, perm_code, chains, action, product_mover, product_target,
          reaction_index, counts, g) -> int:
    """Run cell c's rule chain; the new ``used`` mask (unchanged if nothing happened).

    ``perm_code`` (0..1295) holds four base-6 digits: the permutations of Slide, Flow and
    Unbound's two-axis and one-axis tiers."""
    a = cells[c]
    for ri in range(chains.shape[1]):
        rule = chains[a, ri]
        if rule == 0:
            break
        if rule == GRAVITY:
            if c & 4:
                r = _transact(cells, c, c ^ 4, used, action, product_mover, product_target,
                              reaction_index, counts, g)
                if r >= 0:
                    return r
        elif rule == SLIDE or rule == FLOW:
            if rule == SLIDE and not (c & 4):
                continue
            p = perm_code % 6 if rule == SLIDE else (perm_code // 6) % 6
            for k in range(3):
                r = _transact(cells, c, c ^ _mask(rule, 0, p, k), used, action, product_mover,
                              product_target, reaction_index, counts, g)
                if r >= 0:
                    return r
        else:  # UNBOUND: the opposite corner, then two axes, then one
            r = _transact(cells, c, c ^ 7, used, action, product_mover, product_target,
                          reaction_index, counts, g)
            if r >= 0:
                return r
            for tier in range(1, 3):
                p = (perm_code // (36 if tier == 1 else 216)) % 6
                for k in range(3):
                    r = _transact(cells, c, c ^ _mask(rule, tier, p, k), used, action,
                                  product_mover, product_target, reaction_index, counts, g)
                    if r >= 0:
                        return r
    return used


@jit_inline
def _block(cells, rbits, chains, action, product_mover, product_target, reaction_index,
           wall, counts, g) -> bool:
    """Process one gathered block in place; True if any cell changed."""
    r = np.int64(rbits >> np.uint64(1))  # 63 random bits, as a signed integer
    perm_code = (r >> 8) % 1296
    used = 0
    for layer in range(1, -1, -1):
        shift = 0 if layer == 1 else 3
        start = (r >> shift) & 3
        step_dir = 1 if ((r >> (shift + 2)) & 1) == 0 else 3
        for k in range(4):
            i = (start + k * step_dir) & 3
            c = (i ^ (i >> 1)) + 4 * layer  # Gray code: round the square
            if used & (1 << c):
                continue
            a = cells[c]
            if a == 0 or a == wall:
                continue
            used = _turn(cells, c, used, perm_code, chains, action, product_mover, product_target,
                         reaction_index, counts, g)
    return used != 0


@jit_inline
def _tile_blocks(t, half, offset, nblocks):
    """The blocks [lo, hi) along one axis whose home tile is ``t``."""
    lo = 0 if t == 0 else t * half + offset
    hi = min(nblocks, (t + 1) * half + offset)
    return lo, hi


@jit_parallel
def step_world(grid, ox, oy, oz, key, chains, action, product_mover, product_target,
               reaction_index, inert_uniform, wall, stable, dirty, use_stable, counts) -> None:
    """One step of the whole world under partition (ox, oy, oz), in place.

    ``key`` is the step's block key (rng.step_key); ``counts[g, r]`` accumulates the reactions
    fired by group g; ``dirty`` receives the tiles to invalidate (see module doc).
    """
    nx, ny, nz = grid.shape
    ntx, nty, ntz = stable.shape
    nbx, nby, nbz = (nx + ox + 1) // 2, (ny + oy + 1) // 2, (nz + oz + 1) // 2
    pbit = np.uint8(1 << (ox + 2 * oy + 4 * oz))
    ncols = ntx * nty
    for g in prange(GROUPS):
        cells = np.empty(8, dtype=np.uint8)
        for col in range(g, ncols, GROUPS):
            tx = col // nty
            ty = col % nty
            bx0, bx1 = _tile_blocks(tx, _HALF_TILE, ox, nbx)
            by0, by1 = _tile_blocks(ty, _HALF_TILE, oy, nby)
            for tz in range(ntz):
                if use_stable and (stable[tx, ty, tz] & pbit):
                    continue
                bz0, bz1 = _tile_blocks(tz, _HALF_TILE, oz, nbz)
                for bx in range(bx0, bx1):
                    x0 = 2 * bx - ox
                    for by in range(by0, by1):
                        y0 = 2 * by - oy
                        for bz in range(bz0, bz1):
                            z0 = 2 * bz - oz
                            inside = (x0 >= 0 and y0 >= 0 and z0 >= 0 and x0 + 1 < nx
                                      and y0 + 1 < ny and z0 + 1 < nz)
                            if inside:
                                first = grid[x0, y0, z0]
                                same = True
                                for lc in range(8):
                                    v = grid[x0 + (lc & 1), y0 + ((lc >> 1) & 1), z0 + (lc >> 2)]
                                    cells[lc] = v
                                    same = same and v == first
                                if same and inert_uniform[first]:
                                    continue
                            else:
                                nonempty = False
                                for lc in range(8):
                                    x = x0 + (lc & 1)
                                    y = y0 + ((lc >> 1) & 1)
                                    z = z0 + (lc >> 2)
                                    if 0 <= x < nx and 0 <= y < ny and 0 <= z < nz:
                                        v = grid[x, y, z]
                                        nonempty = nonempty or v != 0
                                    else:
                                        v = wall
                                    cells[lc] = v
                                if not nonempty:
                                    continue
                            rbits = keyed_bits(key, bx, by, bz)
                            if not _block(cells, rbits, chains, action, product_mover,
                                          product_target, reaction_index, wall, counts, g):
                                continue
                            for lc in range(8):
                                x = x0 + (lc & 1)
                                y = y0 + ((lc >> 1) & 1)
                                z = z0 + (lc >> 2)
                                if 0 <= x < nx and 0 <= y < ny and 0 <= z < nz:
                                    grid[x, y, z] = cells[lc]
                            _mark_dirty(dirty, x0, y0, z0, nx, ny, nz)


@jit_inline
def _mark_dirty(dirty, x0, y0, z0, nx, ny, nz) -> None:
    """Flag every tile within one cell of the block at (x0, y0, z0)."""
    for tx in range(max(x0 - 1, 0) // TILE, min(x0 + 2, nx - 1) // TILE + 1):
        for ty in range(max(y0 - 1, 0) // TILE, min(y0 + 2, ny - 1) // TILE + 1):
            for tz in range(max(z0 - 1, 0) // TILE, min(z0 + 2, nz - 1) // TILE + 1):
                dirty[tx, ty, tz] = 1


@jit
def settle_tiles(stable, dirty, pbit: int) -> None:
    """After a step under partition bit ``pbit``: dirty tiles forget, the others learn ``pbit``."""
    flat_s = stable.ravel()
    flat_d = dirty.ravel()
    for i in range(flat_s.size):
        if flat_d[i]:
            flat_s[i] = 0
            flat_d[i] = 0
        else:
            flat_s[i] |= pbit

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
  permutations of Slide, Flow and Unbound's two-axis and one-axis tiers;
- scatter (Unbound): when ``(r >> SCATTER_SHIFT) & 7`` is 0 (probability 1/8), every gas voxel
  of the block first tries the cell ``c ^ m``, ``m = 1 + ((r >> SCATTER_SHIFT + 3) & 0xFFF) % 7``,
  then its usual list. Without it every gas voxel reverses on the same (global) steps and a
  puff of steam flies as one rigid clump.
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
#: Where scatter's bits start in ``r``: above every bit the turn and candidate orders use much.
SCATTER_SHIFT = 48
#: Cells per tile edge of the settled-tile cache (even, so a tile holds whole blocks).
TILE = 8
_HALF_TILE = TILE // 2
#: Interleaved groups of tile columns: balances threads whatever the matter's layout.
GROUPS = 64


def _perm3(p: int) -> tuple[int, int, int]:
    """Permutation p (0..5) of (0, 1, 2): first p // 2, then the other two, swapped if p is odd."""
    first = p >> 1
    rest = [(first + 1) % 3, (first + 2) % 3]
    if p & 1:
        rest.reverse()
    return (first, *rest)


def candidate_masks() -> np.ndarray:
    """XOR masks of every rule's candidates, by permutation: ``[rule_row, perm, k]``.

    Row 0: Slide under permutation p (down and across: 4|1, 4|2, 4|3); row 1: Flow (1, 2, 3);
    row 2: Unbound under p = two_axis + 6 * one_axis: the opposite corner 7, then the two-axis
    flips (3, 5, 6), then the one-axis flips (1, 2, 4), each tier in its permutation's order.
    """
    masks = np.zeros((3, 36, 7), dtype=np.uint8)
    for p in range(6):
        perm = _perm3(p)
        masks[0, p, :3] = [5 + m for m in perm]
        masks[1, p, :3] = [1 + m for m in perm]
    for two in range(6):
        for one in range(6):
            masks[2, two + 6 * one] = [7, *[7 ^ (4 >> m) for m in _perm3(two)],
                                       *[1 << m for m in _perm3(one)]]
    masks.setflags(write=False)
    return masks



@jit_inline
def _transact(cells, c, t, used, action, product_mover, product_target, reaction_index, size,
              counts, g) -> int:
    """Try mover ``c`` on target ``t``; the new ``used`` mask, or -1 if nothing happened."""
    if used & (1 << t):
        return -1
    a = cells[c]
    b = cells[t]
    pair = np.int64(a) * size + b
    act = action[pair]
    if act == NOTHING:
        return -1
    if act == REACT:
        cells[c] = product_mover[pair]
        cells[t] = product_target[pair]
        counts[g, reaction_index[pair]] += 1
    else:  # MOVE or SWAP: the two cells trade places
        cells[t] = a
        cells[c] = b
    return used | (1 << c) | (1 << t)


@jit_inline
def _turn(cells, c, used, chains, masks, r, action, product_mover, product_target,
          reaction_index, size, counts, g) -> int:
    """Run cell c's rule chain; the new ``used`` mask (unchanged if nothing happened).

    ``r`` holds the block's random bits; ``(r >> 8) % 1296`` gives four base-6 digits, the
    permutations of Slide, Flow and Unbound's two tiers (read only when a rule needs them:
    a falling voxel never does)."""
    a = cells[c]
    nrules = chains.shape[1]
    for ri in range(nrules):
        rule = chains[a, ri]
        if rule == 0:
            break
        if rule == GRAVITY or rule == SLIDE:
            if not (c & 4):
                continue  # the cells below lie outside this block
            if rule == GRAVITY:
                t = _transact(cells, c, c ^ 4, used, action, product_mover, product_target,
                              reaction_index, size, counts, g)
                if t >= 0:
                    return t
                continue
        if rule == UNBOUND and ((r >> SCATTER_SHIFT) & 7) == 0:
            # scatter: one other cell of the block first (every other cell is on Unbound's list,
            # so this only reorders it)
            m = 1 + ((r >> (SCATTER_SHIFT + 3)) & 0xFFF) % 7
            t = _transact(cells, c, c ^ m, used, action, product_mover, product_target,
                          reaction_index, size, counts, g)
            if t >= 0:
                return t
        perm_code = (r >> 8) % 1296
        if rule == SLIDE:
            row, p, n = 0, perm_code % 6, 3
        elif rule == FLOW:
            row, p, n = 1, (perm_code // 6) % 6, 3
        else:
            row, p, n = 2, perm_code // 36, 7  # two-axis tier + 6 * one-axis tier
        for k in range(n):
            t = _transact(cells, c, c ^ masks[row, p, k], used, action, product_mover,
                          product_target, reaction_index, size, counts, g)
            if t >= 0:
                return t
    return used


@jit_inline
def _block(cells, rbits, chains, masks, action, product_mover, product_target, reaction_index,
           size, wall, counts, g) -> bool:
    """Process one gathered block in place; True if any cell changed.

    Only cells holding matter take a turn: their positions, in turn order, are collected as a
    bit mask first, which costs fewer unpredictable branches than testing each cell."""
    r = np.int64(rbits >> np.uint64(1))  # 63 random bits, as a signed integer
    occupied = 0
    for lc in range(8):
        v = cells[lc]
        occupied |= np.int64((v != 0) & (v != wall)) << lc
    used = 0
    for layer in range(1, -1, -1):
        shift = 0 if layer == 1 else 3
        start = (r >> shift) & 3
        step_dir = 1 if ((r >> (shift + 2)) & 1) == 0 else 3
        in_layer = occupied >> (4 * layer)
        turns = 0  # bit k: the k-th cell of this layer's turn order holds matter
        for k in range(4):
            i = (start + k * step_dir) & 3
            turns |= ((in_layer >> (i ^ (i >> 1))) & 1) << k  # Gray code: round the square
        while turns:
            low = turns & -turns
            k = (low >> 1) - (low >> 3)  # index of the lowest set bit (1, 2, 4, 8 -> 0..3)
            turns ^= low
            i = (start + k * step_dir) & 3
            c = (i ^ (i >> 1)) + 4 * layer
            if used & (1 << c):
                continue
            used = _turn(cells, c, used, chains, masks, r, action, product_mover,
                         product_target, reaction_index, size, counts, g)
    return used != 0


@jit_inline
def _tile_blocks(t, half, offset, nblocks):
    """The blocks [lo, hi) along one axis whose home tile is ``t``."""
    lo = 0 if t == 0 else t * half + offset
    hi = min(nblocks, (t + 1) * half + offset)
    return lo, hi


@jit_inline
def _mark_dirty(dirty, x0, y0, z0, nx, ny, nz) -> None:
    """Flag every tile within one cell of the block at (x0, y0, z0)."""
    tx0, tx1 = max(x0 - 1, 0) // TILE, min(x0 + 2, nx - 1) // TILE
    ty0, ty1 = max(y0 - 1, 0) // TILE, min(y0 + 2, ny - 1) // TILE
    tz0, tz1 = max(z0 - 1, 0) // TILE, min(z0 + 2, nz - 1) // TILE
    if tx0 == tx1 and ty0 == ty1 and tz0 == tz1:  # the common case: one tile
        dirty[tx0, ty0, tz0] = 1
        return
    for tx in range(tx0, tx1 + 1):
        for ty in range(ty0, ty1 + 1):
            for tz in range(tz0, tz1 + 1):
                dirty[tx, ty, tz] = 1


@jit_parallel
def step_world(grid, ox, oy, oz, key, chains, masks, action, product_mover, product_target,
               reaction_index, inert_uniform, wall, stable, dirty, use_stable, counts) -> None:
    """One step of the whole world under partition (ox, oy, oz), in place.

    ``key`` is the step's block key (rng.step_key); the pair tables are flat
    (``[mover * size + target]``); ``counts[g, r]`` accumulates the reactions fired by group g;
    ``dirty`` receives the tiles to invalidate (see module doc).
    """
    nx, ny, nz = grid.shape
    flat = grid.reshape(-1)
    sx, sy = ny * nz, nz
    size = np.int64(chains.shape[0])
    ntx, nty, ntz = stable.shape
    nbx, nby, nbz = (nx + ox + 1) // 2, (ny + oy + 1) // 2, (nz + oz + 1) // 2
    pbit = np.uint8(1 << (ox + 2 * oy + 4 * oz))
    ncols = ntx * nty
    for g in prange(GROUPS):
        cells = np.empty(8, dtype=np.uint8)
        for col in range(g, ncols, GROUPS):  # a column of tiles, bottom to top
            tx = col // nty
            ty = col % nty
            bx0, bx1 = _tile_blocks(tx, _HALF_TILE, ox, nbx)
            by0, by1 = _tile_blocks(ty, _HALF_TILE, oy, nby)
            tz = 0
            while tz < ntz:  # runs of tiles that may change; settled tiles are skipped whole
                if use_stable and (stable[tx, ty, tz] & pbit):
                    tz += 1
                    continue
                run_end = tz + 1
                while run_end < ntz and not (use_stable and (stable[tx, ty, run_end] & pbit)):
                    run_end += 1
                bz0 = _tile_blocks(tz, _HALF_TILE, oz, nbz)[0]
                bz1 = _tile_blocks(run_end - 1, _HALF_TILE, oz, nbz)[1]
                tz = run_end
                for bx in range(bx0, bx1):
                    x0 = 2 * bx - ox
                    for by in range(by0, by1):
                        y0 = 2 * by - oy
                        inside_xy = x0 >= 0 and y0 >= 0 and x0 + 1 < nx and y0 + 1 < ny
                        for bz in range(bz0, bz1):
                            z0 = 2 * bz - oz
                            if inside_xy and z0 >= 0 and z0 + 1 < nz:
                                b0 = x0 * sx + y0 * sy + z0
                                b1 = b0 + sx
                                b2 = b0 + sy
                                b3 = b2 + sx
                                c0, c4 = flat[b0], flat[b0 + 1]
                                c1, c5 = flat[b1], flat[b1 + 1]
                                c2, c6 = flat[b2], flat[b2 + 1]
                                c3, c7 = flat[b3], flat[b3 + 1]
                                if (c0 == c1 and c0 == c2 and c0 == c3 and c0 == c4
                                        and c0 == c5 and c0 == c6 and c0 == c7
                                        and inert_uniform[c0]):
                                    continue
                                cells[0], cells[1], cells[2], cells[3] = c0, c1, c2, c3
                                cells[4], cells[5], cells[6], cells[7] = c4, c5, c6, c7
                                if not _block(cells, keyed_bits(key, bx, by, bz), chains, masks,
                                              action, product_mover, product_target,
                                              reaction_index, size, wall, counts, g):
                                    continue
                                flat[b0], flat[b0 + 1] = cells[0], cells[4]
                                flat[b1], flat[b1 + 1] = cells[1], cells[5]
                                flat[b2], flat[b2 + 1] = cells[2], cells[6]
                                flat[b3], flat[b3 + 1] = cells[3], cells[7]
                            else:
                                nonempty = False
                                for lc in range(8):
                                    x = x0 + (lc & 1)
                                    y = y0 + ((lc >> 1) & 1)
                                    z = z0 + (lc >> 2)
                                    if 0 <= x < nx and 0 <= y < ny and 0 <= z < nz:
                                        v = grid[x, y, z]
                                        nonempty |= v != 0
                                    else:
                                        v = wall
                                    cells[lc] = v
                                if not nonempty:
                                    continue
                                if not _block(cells, keyed_bits(key, bx, by, bz), chains, masks,
                                              action, product_mover, product_target,
                                              reaction_index, size, wall, counts, g):
                                    continue
                                for lc in range(8):
                                    x = x0 + (lc & 1)
                                    y = y0 + ((lc >> 1) & 1)
                                    z = z0 + (lc >> 2)
                                    if 0 <= x < nx and 0 <= y < ny and 0 <= z < nz:
                                        grid[x, y, z] = cells[lc]
                            if use_stable:
                                _mark_dirty(dirty, x0, y0, z0, nx, ny, nz)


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

"""The Margolus step kernel: every 2x2x2 block of the step's partition, in parallel.

What each rule tries is the rule table of ``..rules``; what a mover does to a target (move,
react, swap) is the element table's ``action``, compiled from ``rules.outcome``. This module
walks the blocks and runs the turns:

    step_world: for each column of tiles, for each run of tiles that may change
        (settled tiles are skipped whole), for each block of the run:
        gather its eight cells, work out the block, scatter them back if it changed.

A block takes one of three paths (``paths`` counts them, for the benchmark):

- NOTHING: no matter, or eight equal cells of an element that does not react with itself;
- FALL: every top-layer voxel falls straight into the vacuum below it and no bottom-layer voxel
  can act afterwards. The turn and candidate orders cannot change that result, so it needs no
  random bits: the common case of a storm;
- GENERAL: the voxels take turns (``_block``), in the order the block's random bits give.

Settled-tile cache: ``stable[tile]`` has bit ``p`` set when every block of partition ``p`` that
touches the tile is known not to change. Such blocks are skipped. A change of any cell clears
the bits of every tile within one cell of it (through ``dirty``, applied after the step). This is
exact because random bits only order turns and candidates, never decide whether a block can
change.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import prange

from .. import rules
from ..elements import ElementTable
from ..jit import jit, jit_inline, jit_parallel
from ..rng import keyed_bits
from ..rules import (NOTHING, PERM_CODES, PERM_SHIFT, REACT, SCATTER_SHIFT, SCATTERS, TILE,
                     TOP_ONLY, TURN_SHIFT_BOTTOM, TURN_SHIFT_TOP, Z)

_HALF_TILE = TILE // 2
#: Interleaved groups of tile columns: balances threads whatever the matter's layout.
GROUPS = 64
#: Block paths, as indices of ``paths``.
PATH_NOTHING, PATH_FALL, PATH_GENERAL = 0, 1, 2
#: Columns of ``paths`` per group (a cache line of int64: groups do not share lines).
PATH_SLOTS = 8
#: Bits of ``KernelTables.traits``: holds matter (not vacuum, not a wall); its chain starts with
#: gravity.
MATTER, FALLS_FIRST = 1, 2
_TOP, _BOTTOM = 0xF0, 0x0F


class KernelTables(NamedTuple):
    """Everything the kernel reads about an element table, in one structure.

    Pair tables are flat, ``[mover * size + target]``; ``wall`` is the id that stands for the
    cells outside the box."""
    action: np.ndarray          # outcome code (rules.NOTHING, MOVE, REACT, SWAP)
    product_mover: np.ndarray   # after REACT: what the mover's cell becomes
    product_target: np.ndarray  # after REACT: what the target's cell becomes
    reaction_index: np.ndarray  # after REACT: which reaction fired (for the ledger)
    chains: np.ndarray          # [element, k]: k-th rule code of its chain, 0 ends it
    orders: np.ndarray          # [rule, order code, k]: k-th candidate mask (rules.candidate_orders)
    order_counts: np.ndarray    # [rule]: candidates of the rule
    rule_flags: np.ndarray      # [rule]: rules.TOP_ONLY, rules.SCATTERS
    traits: np.ndarray          # [element]: MATTER, FALLS_FIRST
    reach_bottom: np.ndarray    # [element]: masks it can try from the bottom layer (bit set)
    inert_uniform: np.ndarray   # [element]: a block of eight such cells cannot change
    size: int
    wall: int


def kernel_tables(table: ElementTable) -> KernelTables:
    """Compile an element table for the kernel."""
    orders, counts = rules.candidate_orders()
    traits = np.zeros(table.size, dtype=np.uint8)
    reach_bottom = np.zeros(table.size, dtype=np.uint8)
    for e in table.elements:
        if e.id == 0:
            continue
        traits[e.id] = MATTER | (FALLS_FIRST if e.rules[:1] == ("gravity",) else 0)
        for name in e.rules:
            if not rules.BY_NAME[name].top_only:
                reach_bottom[e.id] |= rules.reach(rules.BY_NAME[name])
    return KernelTables(
        action=table.action.ravel(), product_mover=table.product_mover.ravel(),
        product_target=table.product_target.ravel(), reaction_index=table.reaction_index.ravel(),
        chains=table.chains, orders=orders, order_counts=counts, rule_flags=rules.rule_flags(),
        traits=traits, reach_bottom=reach_bottom, inert_uniform=table.inert_uniform,
        size=table.size, wall=table.wall)

# -- bit helpers -------------------------------------------------------------------------------


@jit_inline
def _bit(mask, i):
    """Bit i of mask, as 0 or 1."""
    return (mask >> i) & 1


@jit_inline
def _index_of_single_bit(low):
    """The index of the one bit set in ``low`` (1, 2, 4, 8 -> 0, 1, 2, 3)."""
    return (low >> 1) - (low >> 3)


@jit_inline
def _square(i):
    """The cell (``lx + 2*ly``) at position i (0..3) of a walk round the square of a layer:
    (0,0) -> (1,0) -> (1,1) -> (0,1) (the Gray code of i)."""
    return i ^ (i >> 1)

# -- one block: three paths --------------------------------------------------------------------


@jit_inline
def _transact(cells, c, t, used, tables, counts, g):
    """Try mover ``c`` on target ``t``; the new ``used`` mask, or -1 if nothing happened."""
    if _bit(used, t):
        return -1
    a = cells[c]
    b = cells[t]
    pair = np.int64(a) * tables.size + b
    act = tables.action[pair]
    if act == NOTHING:
        return -1
    if act == REACT:
        cells[c] = tables.product_mover[pair]
        cells[t] = tables.product_target[pair]
        counts[g, tables.reaction_index[pair]] += 1
    else:  # MOVE or SWAP: the two cells trade places
        cells[t] = a
        cells[c] = b
    return used | (1 << c) | (1 << t)


@jit_inline
def _turn(cells, c, used, r, tables, counts, g):
    """Run cell c's rule chain; the new ``used`` mask (unchanged if nothing happened).

    The first rule that moves or reacts ends the turn; each rule tries its candidates in the
    order the block's order code gives (rules.candidate_orders)."""
    a = cells[c]
    order = (r >> PERM_SHIFT) % PERM_CODES
    for k in range(tables.chains.shape[1]):
        rule = tables.chains[a, k]
        if rule == 0:
            break
        flags = tables.rule_flags[rule]
        if (flags & TOP_ONLY) and not (c & Z):
            continue  # its cells lie below this block
        if (flags & SCATTERS) and ((r >> SCATTER_SHIFT) & 7) == 0:
            # scatter: one other cell of the block first (it is on the rule's list too, so
            # this only reorders the list)
            t = _transact(cells, c, c ^ (1 + ((r >> (SCATTER_SHIFT + 3)) & 0xFFF) % 7), used,
                          tables, counts, g)
            if t >= 0:
                return t
        for n in range(tables.order_counts[rule]):
            t = _transact(cells, c, c ^ tables.orders[rule, order, n], used, tables, counts, g)
            if t >= 0:
                return t
    return used


@jit_inline
def _block(cells, rbits, tables, counts, g) -> bool:
    """The general path: the voxels take turns; True if any cell changed.

    Turn order: the top layer first (what falls moves first), each layer round the square from
    a random start, forwards or backwards; only cells holding matter take a turn, and a cell
    already part of a transaction skips its turn."""
    r = np.int64(rbits >> np.uint64(1))  # 63 random bits, as a signed integer
    occupied = 0
    for lc in range(8):
        occupied |= np.int64(tables.traits[cells[lc]] & MATTER) << lc
    used = 0
    for layer in range(1, -1, -1):
        shift = TURN_SHIFT_TOP if layer == 1 else TURN_SHIFT_BOTTOM
        start = (r >> shift) & 3
        step = 3 if _bit(r, shift + 2) else 1  # 3 = -1 round the square
        in_layer = occupied >> (4 * layer)
        turns = 0  # bit k: the k-th cell of this layer's turn order holds matter
        for k in range(4):
            turns |= _bit(in_layer, _square((start + k * step) & 3)) << k
        while turns:
            low = turns & -turns
            turns ^= low
            c = _square((start + _index_of_single_bit(low) * step) & 3) + 4 * layer
            if not _bit(used, c):
                used = _turn(cells, c, used, r, tables, counts, g)
    return used != 0


@jit_inline
def _falls(cells, tables) -> int:
    """The FALL path's test: the columns (bit q: column q) whose top voxel falls, if every
    top-layer voxel falls straight into vacuum and no bottom-layer voxel can act afterwards;
    -1 otherwise (0: nothing to do at all).

    Exact whatever the turn order: each falling voxel's first rule, gravity, finds its own empty
    cell below, which no other top voxel can take (they fall too); a bottom-layer voxel then has
    only cells that a fall used or whose outcome is NOTHING."""
    matter = 0
    falls = 0
    empty = 0
    for lc in range(8):
        t = tables.traits[cells[lc]]
        matter |= np.int64(t & MATTER) << lc
        falls |= np.int64((t >> 1) & 1) << lc
        empty |= np.int64(cells[lc] == 0) << lc
    top = matter >> 4
    if top & ~((falls >> 4) & empty):
        return -1  # a top voxel that does not start with gravity, or is held up
    used = top | (top << 4)
    bottom = matter & _BOTTOM
    while bottom:
        low = bottom & -bottom
        bottom ^= low
        c = _index_of_single_bit(low)
        a = np.int64(cells[c])
        reach = tables.reach_bottom[a]
        for m in range(1, 8):
            if _bit(reach, m) and not _bit(used, c ^ m) and \
                    tables.action[a * tables.size + cells[c ^ m]] != NOTHING:
                return -1
    return top


@jit_inline
def _fall(cells, columns) -> None:
    """Each top voxel of ``columns`` trades places with the vacuum below it."""
    for q in range(4):
        if _bit(columns, q):
            cells[q] = cells[q + 4]
            cells[q + 4] = 0


@jit_inline
def _work_out(cells, key, bx, by, bz, tables, counts, paths, g) -> bool:
    """One gathered block, in place: True if it changed."""
    c0 = cells[0]
    uniform = True
    for lc in range(1, 8):
        uniform &= cells[lc] == c0
    if uniform and tables.inert_uniform[c0]:
        paths[g, PATH_NOTHING] += 1
        return False
    columns = _falls(cells, tables)
    if columns >= 0:
        paths[g, PATH_FALL if columns else PATH_NOTHING] += 1
        _fall(cells, columns)
        return columns != 0
    paths[g, PATH_GENERAL] += 1
    return _block(cells, keyed_bits(key, bx, by, bz), tables, counts, g)

# -- moving cells between the grid and a block -------------------------------------------------


@jit_inline
def _cell_index(x0, y0, z0, lc, nx, ny, nz):
    """Flat index of the block's cell ``lc`` whose corner is (x0, y0, z0), or -1 outside."""
    x = x0 + (lc & 1)
    y = y0 + ((lc >> 1) & 1)
    z = z0 + (lc >> 2)
    if 0 <= x < nx and 0 <= y < ny and 0 <= z < nz:
        return (x * ny + y) * nz + z
    return -1


@jit_inline
def _gather(flat, cells, x0, y0, z0, nx, ny, nz, inside, wall) -> None:
    """The block's eight cells into ``cells``; outside the box, ``wall``."""
    if inside:  # the common case, without bounds checks
        base = (x0 * ny + y0) * nz + z0
        for lc in range(8):
            cells[lc] = flat[base + ((lc & 1) * ny + ((lc >> 1) & 1)) * nz + (lc >> 2)]
        return
    for lc in range(8):
        i = _cell_index(x0, y0, z0, lc, nx, ny, nz)
        cells[lc] = flat[i] if i >= 0 else wall


@jit_inline
def _scatter(flat, cells, x0, y0, z0, nx, ny, nz, inside) -> None:
    """The block's cells back into the grid (those inside the box)."""
    if inside:
        base = (x0 * ny + y0) * nz + z0
        for lc in range(8):
            flat[base + ((lc & 1) * ny + ((lc >> 1) & 1)) * nz + (lc >> 2)] = cells[lc]
        return
    for lc in range(8):
        i = _cell_index(x0, y0, z0, lc, nx, ny, nz)
        if i >= 0:
            flat[i] = cells[lc]

# -- walking the world -------------------------------------------------------------------------


@jit_inline
def _tile_blocks(t, offset, nblocks):
    """The blocks [lo, hi) along one axis whose home tile is ``t``."""
    lo = 0 if t == 0 else t * _HALF_TILE + offset
    hi = min(nblocks, (t + 1) * _HALF_TILE + offset)
    return lo, hi


@jit_inline
def _next_run(stable, tx, ty, tz, pbit, use_stable):
    """The next run [start, end) of tiles of column (tx, ty), from tz up, that may change."""
    ntz = stable.shape[2]
    while tz < ntz and use_stable and (stable[tx, ty, tz] & pbit):
        tz += 1
    end = tz
    while end < ntz and not (use_stable and (stable[tx, ty, end] & pbit)):
        end += 1
    return tz, end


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
def step_world(grid, offsets, key, tables, stable, dirty, use_stable, counts, paths) -> None:
    """One step of the whole world under partition ``offsets`` (ox, oy, oz), in place.

    ``key`` is the step's block key (rng.step_key); ``counts[g, r]`` accumulates the reactions
    fired by group g, ``paths[g, p]`` the blocks that took path p; ``dirty`` receives the tiles
    to invalidate (see the module doc)."""
    nx, ny, nz = grid.shape
    ox, oy, oz = offsets
    flat = grid.reshape(-1)
    ntx, nty, ntz = stable.shape
    nbx, nby, nbz = (nx + ox + 1) // 2, (ny + oy + 1) // 2, (nz + oz + 1) // 2
    pbit = np.uint8(1 << (ox + 2 * oy + 4 * oz))
    ncols = ntx * nty
    for g in prange(GROUPS):
        cells = np.empty(8, dtype=np.uint8)
        for col in range(g, ncols, GROUPS):  # a column of tiles, bottom to top
            tx, ty = col // nty, col % nty
            bx0, bx1 = _tile_blocks(tx, ox, nbx)
            by0, by1 = _tile_blocks(ty, oy, nby)
            tz = 0
            while tz < ntz:
                tz, run_end = _next_run(stable, tx, ty, tz, pbit, use_stable)
                if tz == run_end:
                    break
                bz0 = _tile_blocks(tz, oz, nbz)[0]
                bz1 = _tile_blocks(run_end - 1, oz, nbz)[1]
                tz = run_end
                for bx in range(bx0, bx1):
                    x0 = 2 * bx - ox
                    for by in range(by0, by1):
                        y0 = 2 * by - oy
                        inside_xy = x0 >= 0 and y0 >= 0 and x0 + 1 < nx and y0 + 1 < ny
                        for bz in range(bz0, bz1):
                            z0 = 2 * bz - oz
                            inside = inside_xy and z0 >= 0 and z0 + 1 < nz
                            _gather(flat, cells, x0, y0, z0, nx, ny, nz, inside, tables.wall)
                            if _work_out(cells, key, bx, by, bz, tables, counts, paths, g):
                                _scatter(flat, cells, x0, y0, z0, nx, ny, nz, inside)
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

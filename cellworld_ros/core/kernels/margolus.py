"""The Margolus step kernel: every 2x2x2 block of the step's partition, in parallel.

What each rule tries is the rule table of ``..rules``; what a mover does to a target (move,
react, swap) is the element table's ``action``, compiled from ``rules.outcome``. This module
walks the blocks and runs the turns:

    step_world: each worker (step_worker, a thread) steps its own share of the groups of
    columns of tiles, then helps with what the others have left (_share); _step_group:
        for each column of tiles of the group, for each run of tiles that may change
        (settled tiles are skipped whole), for each column of blocks of the run
        (_step_block_column; the cells of the next one on x are prefetched meanwhile, as
        _prefetch_blocks says why), two passes:
        1. four blocks at a time (_step_four): class them from their columns and do the
           empty, resting and plain-fall ones on the words themselves, without a branch per
           block; note the others;
        2. the noted blocks one by one (_step_block): read the block's cells, work it out,
           write back what changed. Kept out of the first loop, the branchy general path
           does not slow the common case down.

z is the grid's contiguous axis, so a block is four cell columns (q = lx + 2*ly) of two
z-adjacent bytes each; one unaligned 64-bit word per cell column holds the z-pairs of four
blocks stacked on z, at any partition offset. Cells outside the box read as the table's
``wall`` id, which never acts and never yields: a cell column beyond the x or y walls is a
word of walls, and a word that reaches past the floor or the ceiling is read byte by byte.
So blocks at the walls take the same two passes as the others.

A block takes one of three paths (``paths`` counts them, for the benchmark):

- NOTHING: every column empty or resting (at the bottom, a voxel that cannot act from there;
  on the floor, a voxel whose rules try only cells below), or eight equal cells of an element
  that does not react with itself;
- FALL: each of its columns is empty, resting, or a voxel straight above vacuum whose chain
  starts with gravity, and one at least falls (``column_class``). Each voxel's first rule finds
  its own empty cell below, so the turn and candidate orders cannot change the result: it needs
  no random bits. The common case of a storm;
- GENERAL: the voxels take turns (``_block``), in the order the block's random bits give; a
  voxel that acts on none of the elements the block holds skips its turn.

Settled-tile cache: ``stable[tile]`` has bit ``p`` set when every block of partition ``p`` that
touches the tile is known not to change. Such blocks are skipped. A change of any cell clears
the bits of every tile within one cell of it (noted per column of tiles in ``touched``, then
flagged in ``dirty``, applied after the step). This is
exact because random bits only order turns and candidates, never decide whether a block can
change.
"""

from __future__ import annotations

from typing import NamedTuple

import threading
import time

import numpy as np

from .. import rules
from ..elements import ElementTable
from ..jit import jit, jit_inline, jit_step, max_threads
from ..rng import keyed_bits
from ..shares import PerProcess
from .words import (fetch_add, load_acquire, load_word, prefetch, store_release,
                    store_word)
from ..rules import (NOTHING, PERM_CODES, PERM_SHIFT, REACT, SCATTER_SHIFT, TILE,
                     TURN_SHIFT_BOTTOM, TURN_SHIFT_TOP)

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
#: Classes of a block's column (``KernelTables.column_class``): its top voxel falls straight into
#: the vacuum below (a fall needs no random bits); it may take part in anything else (the block
#: goes the slow way). 0: empty (vacuum or walls), a voxel at the bottom that cannot act from
#: there, or a voxel on the floor that tries only the cells below it.
#: (Bits 0 and 4, so that four columns' classes pack into one byte: see _word_classes.)
COLUMN_FALLS, COLUMN_SLOW = 1, 0x10


class KernelTables(NamedTuple):
    """Everything the kernel reads about an element table, in one structure.

    Pair tables are flat, ``[mover * size + target]``; ``wall`` is the id that stands for the
    cells outside the box."""
    action: np.ndarray          # outcome code (rules.NOTHING, MOVE, REACT, SWAP)
    product_mover: np.ndarray   # after REACT: what the mover's cell becomes
    product_target: np.ndarray  # after REACT: what the target's cell becomes
    reaction_index: np.ndarray  # after REACT: which reaction fired (for the ledger)
    turn_rows: np.ndarray       # [element, layer]: its row of the turn lists (turn_lists)
    turn_words: np.ndarray      # [order code, row]: a turn's candidates, four bits each
    traits: np.ndarray          # [element]: MATTER (FALLS_FIRST only builds column_class)
    inert_uniform: np.ndarray   # [element]: a block of eight such cells cannot change
    column_class: np.ndarray    # [bottom | top << 8]: COLUMN_FALLS, COLUMN_SLOW or 0 (resting)
    element_bits: np.ndarray    # [element]: its bit in a set of elements (_element_sets)
    acts_on: np.ndarray         # [element]: the set of targets it moves into, swaps or reacts with
    size: int
    wall: int


#: The masks (as a bit set, like rules.reach) of the cells in a voxel's own layer.
_SAME_LAYER = sum(1 << m for m in range(8) if not m & rules.Z)


def kernel_tables(table: ElementTable) -> KernelTables:
    """Compile an element table for the kernel."""
    turn_rows, turn_words = turn_lists(table.chains)
    traits = np.zeros(table.size, dtype=np.uint8)
    reach_bottom = np.zeros(table.size, dtype=np.uint8)  # masks it can try from the bottom layer
    only_down = np.zeros(table.size, dtype=np.bool_)  # from the top layer it tries only cells below
    for e in table.elements:
        if e.id == 0:
            continue
        # the fall path holds for an element whose first rule tries just the cell below
        first = rules.BY_NAME[e.rules[0]] if e.rules else None
        falls_first = first is not None and first.tiers == ((rules.Z,),)
        traits[e.id] = MATTER | (FALLS_FIRST if falls_first else 0)
        for name in e.rules:
            if not rules.BY_NAME[name].top_only:
                reach_bottom[e.id] |= rules.reach(rules.BY_NAME[name])
        only_down[e.id] = not any(rules.reach(rules.BY_NAME[name]) & _SAME_LAYER
                                  for name in e.rules)
    column_class = np.full(1 << 16, COLUMN_SLOW, dtype=np.uint8)
    # a wall cell (outside the box) holds no matter, never acts and is never a target: in a
    # column it counts as vacuum that nothing falls into, so an edge block can take the fast way
    no_matter = (0, table.wall)
    for bottom in range(table.size):
        for top in range(table.size):
            if top in no_matter and (bottom in no_matter or (
                    traits[bottom] & MATTER and not reach_bottom[bottom])):
                column_class[bottom | top << 8] = 0
            elif bottom == 0 and traits[top] & FALLS_FIRST:
                column_class[bottom | top << 8] = COLUMN_FALLS
            elif bottom == table.wall and only_down[top]:
                # a wall below a voxel is the floor, so the whole bottom layer is walls: a
                # voxel that tries only cells below rests there (sand on the floor)
                column_class[bottom | top << 8] = 0
    element_bits, acts_on = _element_sets(table)
    return KernelTables(
        action=table.action.ravel(), product_mover=table.product_mover.ravel(),
        product_target=table.product_target.ravel(), reaction_index=table.reaction_index.ravel(),
        turn_rows=turn_rows, turn_words=turn_words,
        traits=traits, inert_uniform=table.inert_uniform, column_class=column_class,
        element_bits=element_bits, acts_on=acts_on, size=table.size, wall=table.wall)


def _element_bit(element: int) -> int:
    """An element's bit in a set of elements (one int64): bit ``id``; ids from 63 up share bit
    63 (a shared bit only makes a set larger, which is safe: see _element_sets)."""
    return 1 << min(element, 63)


def _element_sets(table: ElementTable) -> tuple[np.ndarray, np.ndarray]:
    """Per element, its bit (_element_bit) and the set of targets it acts on (moves into, swaps
    or reacts with). A voxel that acts on none of the elements its block holds skips its turn:
    trying every candidate would find nothing (water among sand and water, for one). The
    block's set is read once, before the turns: a cell that took part in a transaction is used,
    so it is never a target again, and every cell that may still be one holds what it held at
    the start."""
    element_bits = np.array([_element_bit(e) for e in range(table.size)], dtype=np.uint64)
    acts_on = np.zeros(table.size, dtype=np.uint64)
    for mover in range(table.size):
        for target in range(table.size):
            if table.action[mover, target] != NOTHING:
                acts_on[mover] |= element_bits[target]
    return element_bits.view(np.int64), acts_on.view(np.int64)


#: In a turn list, the place of the scatter cell: 8 is no mask (masks are 1 .. 7, and 0 ends a
#: list).
SCATTER_HERE = 8
#: Bits per candidate in a turn's word (the longest chain, every rule once, has 15 candidates).
CANDIDATE_BITS = 4


def turn_lists(chains: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every candidate a voxel's turn tries, its rule chain flattened: the chain's rules in
    order, each rule's candidates in the block's order (rules.candidate_orders), a scattering
    rule's preceded by SCATTER_HERE; in the bottom layer without the top-only rules. The first
    candidate that moves or reacts ends the turn, as the first rule that does ends the chain.

    Elements with the same chain share a row: ``rows[element, layer]`` (layer 0 bottom, 1 top)
    is its row of ``words[order code, row]``, the list as one word: candidate k in bits
    4k .. 4k + 3 (CANDIDATE_BITS), the first in the lowest bits, 0 after the last. A turn
    shifts its candidates out of a register instead of loading each one; the turns of a block
    (one order code) read one stretch of the table, one or two cache lines."""
    orders, counts = rules.candidate_orders()
    flags = rules.rule_flags()
    rows = np.zeros((chains.shape[0], 2), dtype=np.int64)
    lists: dict[tuple[int, ...], int] = {}
    for element in range(chains.shape[0]):
        chain = []
        for code in chains[element]:
            if code == 0:
                break
            chain.append(int(code))
        for layer in (0, 1):
            key = tuple(c for c in chain if layer == 1 or not flags[c] & rules.TOP_ONLY)
            rows[element, layer] = lists.setdefault(key, len(lists))
    parts_of = {}
    for key, row in lists.items():
        parts = []
        for code in key:
            if flags[code] & rules.SCATTERS:
                parts.append(np.full((rules.PERM_CODES, 1), SCATTER_HERE, dtype=np.uint8))
            parts.append(orders[code, :, :counts[code]])
        parts_of[row] = np.concatenate(parts, axis=1) if parts else np.zeros(
            (rules.PERM_CODES, 0), dtype=np.uint8)
    words = np.zeros((rules.PERM_CODES, len(lists)), dtype=np.int64)
    for row, part in parts_of.items():
        if part.shape[1] * CANDIDATE_BITS >= 64:  # the top bit would shift the sign in
            msg = f"a turn of {part.shape[1]} candidates does not fit one word"
            raise ValueError(msg)
        for k in range(part.shape[1]):
            words[:, row] |= part[:, k].astype(np.int64) << (CANDIDATE_BITS * k)
    return rows, words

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
def _at(table, i):
    """``table[i]`` for an index known to be >= 0 (as unsigned: numba adds no code for a
    negative index, which would lie in the chain of dependent loads of a turn)."""
    return table[np.uint64(i)]


@jit_inline
def _cell(cells, c):
    """Cell c of a block's word (byte c)."""
    return (cells >> (8 * c)) & 0xFF


@jit_inline
def _with_cell(cells, c, value):
    """The block's word with cell c set to ``value``."""
    return (cells & ~(np.int64(0xFF) << (8 * c))) | (np.int64(value) << (8 * c))


@jit_inline
def _transact(cells, c, t, used, tables, counts, g):
    """Try mover ``c`` on target ``t``: the block's new word and ``used`` mask, or the word and
    -1 if nothing happened."""
    if _bit(used, t):
        return cells, -1
    a = _cell(cells, c)
    b = _cell(cells, t)
    pair = a * tables.size + b
    act = _at(tables.action, pair)
    if act == NOTHING:
        return cells, -1
    if act == REACT:
        cells = _with_cell(_with_cell(cells, c, _at(tables.product_mover, pair)), t,
                           _at(tables.product_target, pair))
        counts[g, _at(tables.reaction_index, pair)] += 1
    else:  # MOVE or SWAP: the two cells trade places
        cells = _with_cell(_with_cell(cells, c, b), t, a)
    return cells, used | (1 << c) | (1 << t)


@jit_inline
def _scatter_mask(r):
    """Scatter: in one block in eight a gas voxel first tries the cell ``c ^ mask`` (mask 1..7,
    one other cell of the block: it is on Unbound's list too, so this only reorders the list);
    0 in the other blocks."""
    if (r >> SCATTER_SHIFT) & 7:
        return 0
    return 1 + ((r >> (SCATTER_SHIFT + 3)) & 0xFFF) % 7


@jit_inline
def _turn(cells, c, used, order, scatter, tables, counts, g):
    """Run cell c's rule chain: the block's new word and ``used`` mask (unchanged if nothing
    happened).

    The chain is the cell's turn list (turn_lists) under the block's order code ``order``;
    ``scatter`` is the block's scatter cell mask (0: none)."""
    # unsigned indices, as in _at
    row = tables.turn_rows[np.uint64(_cell(cells, c)), np.uint64(c >> 2)]
    candidates = tables.turn_words[np.uint64(order), np.uint64(row)]
    while candidates:
        m = candidates & ((1 << CANDIDATE_BITS) - 1)
        candidates >>= CANDIDATE_BITS
        if m == SCATTER_HERE:
            if scatter == 0:
                continue
            m = scatter
        cells, now_used = _transact(cells, c, c ^ m, used, tables, counts, g)
        if now_used >= 0:
            return cells, now_used
    return cells, used


@jit_inline
def _block(cells, rbits, tables, counts, g):
    """The general path: the voxels take turns; the block's new word, and whether a
    transaction took place (a reaction may give back the cells it took: the block then fired
    a reaction without changing, and its tiles must stay awake).

    Turn order: the top layer first (what falls moves first), each layer round the square from
    a random start, forwards or backwards; only cells holding matter take a turn, and a cell
    already part of a transaction skips its turn, as does a voxel that acts on none of the
    elements the block holds (_element_sets).

    ``cells`` is the block as one word (_block_word): its cells stay in a register."""
    r = np.int64(rbits >> np.uint64(1))  # 63 random bits, as a signed integer
    occupied = 0
    holds = 0  # the set of the block's elements
    for lc in range(8):
        e = _cell(cells, lc)
        occupied |= np.int64(_at(tables.traits, e) & MATTER) << lc
        holds |= _at(tables.element_bits, e)
    used = 0
    order = (r >> PERM_SHIFT) % PERM_CODES
    scatter = _scatter_mask(r)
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
            if not _bit(used, c) and _at(tables.acts_on, _cell(cells, c)) & holds:
                cells, used = _turn(cells, c, used, order, scatter, tables, counts, g)
    return cells, used != 0


@jit_inline
def _work_out(cells, key, bx, by, bz, tables, counts, paths, g):
    """One block that the four-block pass left over, as a word: its new word, and whether a
    transaction took place (see _block)."""
    c0 = cells & 0xFF
    if cells == _every_byte(c0) and tables.inert_uniform[c0]:
        paths[g, PATH_NOTHING] += 1
        return cells, False
    paths[g, PATH_GENERAL] += 1
    return _block(cells, keyed_bits(key, bx, by, bz), tables, counts, g)

# -- moving cells between the grid and a block -------------------------------------------------
# A column of blocks is four cell columns (q = lx + 2*ly). Each is given by ``starts[q]``, the
# flat index of its cell z = 0, or OUTSIDE for a column beyond the x or y walls, which reads as
# walls and is never written. In a cell column one block's two cells are one value,
# ``bottom | top << 8``, and four blocks' cells one 64-bit word; cells below and above the box
# read as ``wall``.

#: ``starts[q]`` of a cell column outside the box.
OUTSIDE = -1


@jit_inline
def _cell_column(x, y, nx, ny, nz):
    """``starts[q]`` of the cell column at (x, y)."""
    if 0 <= x < nx and 0 <= y < ny:
        return (x * ny + y) * nz
    return OUTSIDE


@jit_inline
def _column_starts(x0, y0, nx, ny, nz):
    """The four cell columns of the column of blocks whose corner is (x0, y0)."""
    return (_cell_column(x0, y0, nx, ny, nz), _cell_column(x0 + 1, y0, nx, ny, nz),
            _cell_column(x0, y0 + 1, nx, ny, nz), _cell_column(x0 + 1, y0 + 1, nx, ny, nz))


@jit_inline
def _every_byte(byte):
    """A word with ``byte`` in each of its eight bytes (shifts: a multiply would overflow the
    signed word for a byte >= 128)."""
    word = np.int64(byte) | (np.int64(byte) << 8)
    word |= word << 16
    return word | (word << 32)


@jit_inline
def _read_cell(flat, start, z, nz, wall):
    """Cell z of a cell column; ``wall`` outside the box."""
    if start == OUTSIDE or not 0 <= z < nz:
        return np.int64(wall)
    return np.int64(flat[start + z])


@jit_inline
def _write_cell(flat, start, z, nz, value) -> None:
    """Write the low byte of ``value`` into cell z of a cell column, if it lies inside the box."""
    if start != OUTSIDE and 0 <= z < nz:
        flat[start + z] = value & 0xFF


@jit_inline
def _load_pair(flat, start, z0, nz, wall):
    """Cells z0 and z0 + 1 of a cell column (one block's column), as ``bottom | top << 8``."""
    return _read_cell(flat, start, z0, nz, wall) | (_read_cell(flat, start, z0 + 1, nz, wall) << 8)


@jit_inline
def _store_pair(flat, start, z0, nz, pair) -> None:
    """Write a block's column back (its cells inside the box)."""
    _write_cell(flat, start, z0, nz, pair)
    _write_cell(flat, start, z0 + 1, nz, pair >> 8)


@jit_inline
def _read_word(flat, start, z0, nz, wall, at_floor_or_ceiling):
    """Cells z0 .. z0 + 7 of a cell column (four blocks' columns) as one word, the lowest z in
    the lowest byte: one unaligned load, or byte by byte where the word reaches past the box's
    floor or ceiling (the caller says which, so that the common case has no test of z)."""
    if start == OUTSIDE:
        return _every_byte(wall)
    if not at_floor_or_ceiling:
        return load_word(flat, start + z0)
    word = np.int64(0)
    for k in range(8):
        word |= _read_cell(flat, start, z0 + k, nz, wall) << (8 * k)
    return word


@jit_inline
def _write_word(flat, start, z0, nz, word, at_floor_or_ceiling) -> None:
    """Write a word of ``_read_word`` back (its cells inside the box)."""
    if start == OUTSIDE:
        return
    if not at_floor_or_ceiling:
        store_word(flat, start + z0, word)
        return
    for k in range(8):
        _write_cell(flat, start, z0 + k, nz, word >> (8 * k))


@jit_inline
def _block_word(c0, c1, c2, c3):
    """Four columns (``bottom | top << 8``) as a block's word: byte lc is cell lc (local index
    lx + 2*ly + 4*lz), the bottom layer in the low four bytes."""
    return ((c0 & 0xFF) | ((c1 & 0xFF) << 8) | ((c2 & 0xFF) << 16) | ((c3 & 0xFF) << 24)
            | ((c0 >> 8) << 32) | ((c1 >> 8) << 40) | ((c2 >> 8) << 48) | ((c3 >> 8) << 56))


@jit_inline
def _column_of(cells, q):
    """Column q of a block's word, as ``bottom | top << 8``."""
    return _cell(cells, q) | (_cell(cells, q + 4) << 8)


@jit_inline
def _step_block(flat, starts, z0, nz, key, bx, by, bz, tables, counts, paths, g) -> bool:
    """Read, work out and write back the block from z0 of a column of blocks: True if a
    transaction took place (its tiles must stay awake)."""
    wall = tables.wall
    cells = _block_word(_load_pair(flat, starts[0], z0, nz, wall),
                        _load_pair(flat, starts[1], z0, nz, wall),
                        _load_pair(flat, starts[2], z0, nz, wall),
                        _load_pair(flat, starts[3], z0, nz, wall))
    after, changed = _work_out(cells, key, bx, by, bz, tables, counts, paths, g)
    if not changed:
        return False
    for q in range(4):
        _store_pair(flat, starts[q], z0, nz, _column_of(after, q))
    return True


@jit_inline
def _column_in(word, j):
    """The j-th 16-bit column of a word (block j of the four)."""
    return (word >> (16 * j)) & 0xFFFF


@jit_inline
def _word_classes(word, column_class):
    """The classes of a word's four columns, packed in one byte: bit j is COLUMN_FALLS of
    column j, bit 4 + j its COLUMN_SLOW."""
    return (np.int64(column_class[_column_in(word, 0)])
            | (np.int64(column_class[_column_in(word, 1)]) << 1)
            | (np.int64(column_class[_column_in(word, 2)]) << 2)
            | (np.int64(column_class[_column_in(word, 3)]) << 3))


def _lane_masks() -> np.ndarray:
    """``[blocks]``: the word mask covering the 16-bit columns of the blocks in the 4-bit mask
    ``blocks`` (bit j: bits 16j .. 16j + 15). A lookup: building it per word cost more."""
    masks = [sum(0xFFFF << (16 * j) for j in range(4) if blocks >> j & 1) for blocks in range(16)]
    return np.array(masks, dtype=np.uint64).view(np.int64)


#: A constant table, frozen into the compiled kernel (no element table changes it).
_LANES = _lane_masks()

#: The bottom cell of each 16-bit column of a word.
_BOTTOM_BYTES = np.int64(0x00FF00FF00FF00FF)


@jit_inline
def _fall_word(word, falling):
    """``word`` with the columns of blocks ``falling`` (4-bit mask) fallen: each such column is
    vacuum below a voxel, so its top byte moves into its bottom byte (a shift, no branch)."""
    lanes = _LANES[falling]
    return (word & ~lanes) | ((word >> 8) & _BOTTOM_BYTES & lanes)


@jit_inline
def _count4(mask):
    """The number of bits set in a 4-bit mask."""
    return (mask & 1) + ((mask >> 1) & 1) + ((mask >> 2) & 1) + ((mask >> 3) & 1)


@jit_inline
def _step_four(flat, starts, z0, nz, blocks, tables, at_floor_or_ceiling):
    """The fast part of the four blocks from z0 of a column of blocks; the 4-bit mask
    ``blocks`` says which of them to step (the others lie beyond the run of tiles, or beyond
    the box's ceiling).

    Each of the block column's four cell columns is one word (_read_word). The blocks are
    classed from their columns' classes; the blocks that are empty, resting or plain falls (the
    common case) are done on the words, without a branch per block. The others are left as they
    are, for ``_step_block``. Returns the 4-bit masks of the blocks that fell and of those left
    over (bit j: block j of the four)."""
    wall = tables.wall
    edge = at_floor_or_ceiling
    w0 = _read_word(flat, starts[0], z0, nz, wall, edge)
    w1 = _read_word(flat, starts[1], z0, nz, wall, edge)
    w2 = _read_word(flat, starts[2], z0, nz, wall, edge)
    w3 = _read_word(flat, starts[3], z0, nz, wall, edge)
    if (w0 | w1 | w2 | w3) == 0:  # four empty blocks (air above a landscape): nothing to do
        return 0, 0
    cc = tables.column_class
    k0, k1 = _word_classes(w0, cc), _word_classes(w1, cc)
    k2, k3 = _word_classes(w2, cc), _word_classes(w3, cc)
    slow = ((k0 | k1 | k2 | k3) >> 4) & blocks  # blocks with a column that may do anything else
    fast = ~slow & blocks
    f0, f1, f2, f3 = k0 & fast, k1 & fast, k2 & fast, k3 & fast  # falling columns
    falls = f0 | f1 | f2 | f3
    if falls:
        _write_word(flat, starts[0], z0, nz, _fall_word(w0, f0), edge)
        _write_word(flat, starts[1], z0, nz, _fall_word(w1, f1), edge)
        _write_word(flat, starts[2], z0, nz, _fall_word(w2, f2), edge)
        _write_word(flat, starts[3], z0, nz, _fall_word(w3, f3), edge)
    return falls, slow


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
def _neighbour_code(x0, y0, tx, ty, nx, ny):
    """The tiles within one cell of the column of blocks at (x0, y0), relative to its tile
    column (tx, ty), as a 9-bit code: bit 3 * (dx + 1) + (dy + 1) for tile (tx + dx, ty + dy)."""
    code = 0
    for dx in range(max(x0 - 1, 0) // TILE - tx, min(x0 + 2, nx - 1) // TILE - tx + 1):
        for dy in range(max(y0 - 1, 0) // TILE - ty, min(y0 + 2, ny - 1) // TILE - ty + 1):
            code |= 1 << (3 * (dx + 1) + dy + 1)
    return np.uint16(code)


@jit_inline
def _highest_bit(mask):
    """The index of the highest bit set in a 4-bit ``mask`` (0 for 0), without a branch."""
    return np.int64(mask >= 2) + np.int64(mask >= 4) + np.int64(mask >= 8)


@jit_inline
def _touch(touched, z_lo, z_hi, nz, code):
    """Add ``code`` (a _neighbour_code) to ``touched[tz]`` for the tiles on z within one cell of
    the cells z_lo .. z_hi."""
    for tz in range(max(z_lo - 1, 0) // TILE, min(z_hi + 1, nz - 1) // TILE + 1):
        touched[tz] |= code


@jit_inline
def _flag_touched(dirty, touched, tx, ty) -> None:
    """Flag the tiles that ``touched`` notes around tile column (tx, ty); clear the notes."""
    for tz in range(touched.size):
        code = touched[tz]
        if code:
            touched[tz] = 0
            for n in range(9):
                if (code >> n) & 1:
                    dirty[tx + n // 3 - 1, ty + n % 3 - 1, tz] = 1


@jit_inline
def _step_block_column(flat, leftover, touched, tx, ty, bx, by, bz0, bz1, offsets,
                       shape, key, tables, counts, paths, g):
    """Blocks bz0 .. bz1 - 1 of the column of blocks (bx, by), in two passes: the fast part of
    each four (``_step_four``), then the blocks it left over one by one. Keeping the branchy
    general path out of the first loop keeps that loop short and its branches predictable.

    The cells that changed are kept as one range on z, in registers (a store per change would
    cost more than the step of a falling block); at the end the tiles within one cell of it get
    the column's _neighbour_code in ``touched``. The range may take in unchanged cells between
    two changes: it wakes tiles that did not need it, which is safe.

    Returns how many blocks fell and how many took the nothing path in the first pass."""
    ox, oy, oz = offsets
    nx, ny, nz = shape
    x0, y0 = 2 * bx - ox, 2 * by - oy
    starts = _column_starts(x0, y0, nx, ny, nz)
    n_fall = 0
    n_left = 0
    z_lo, z_hi = nz, -1  # the cells that changed lie in z_lo .. z_hi
    for bz in range(bz0, bz1, 4):
        z0 = 2 * bz - oz
        in_run = min(4, bz1 - bz)  # the run may end inside these four
        blocks = (1 << in_run) - 1
        # two calls that differ in a constant: numba compiles a version of _step_four for each
        # (it specialises on a literal argument), and the common one has no test of z per word
        if z0 >= 0 and z0 + 8 <= nz:
            falls, slow = _step_four(flat, starts, z0, nz, blocks, tables, False)
        else:
            falls, slow = _step_four(flat, starts, z0, nz, blocks, tables, True)
        for j in range(4):  # note the left-over blocks without a branch (an entry is written
            leftover[n_left] = bz + j  # for each of the four, and kept only for a slow one)
            n_left += (slow >> j) & 1
        f = _count4(falls)
        n_fall += f
        if falls:
            z_lo = min(z_lo, z0 + 2 * _index_of_single_bit(falls & -falls))
            z_hi = max(z_hi, z0 + 2 * _highest_bit(falls) + 1)
    for n in range(n_left):
        bz = leftover[n]
        z0 = 2 * bz - oz
        if _step_block(flat, starts, z0, nz, key, bx, by, bz, tables, counts, paths, g):
            z_lo = min(z_lo, z0)
            z_hi = max(z_hi, z0 + 1)
    if z_hi >= 0:
        _touch(touched, z_lo, z_hi, nz, _neighbour_code(x0, y0, tx, ty, nx, ny))
    return n_fall, (bz1 - bz0) - n_fall - n_left


@jit_inline
def _prefetch_blocks(flat, bx, by0, by1, bz0, bz1, offsets, shape) -> None:
    """Prefetch the cells of blocks bx, by0 .. by1 - 1, bz0 .. bz1 - 1: a stretch of cell
    columns (z is contiguous, then y) on each of two x planes. The hardware prefetcher takes
    up a stretch only after its first misses; asked for all at once, ahead of time, its lines
    arrive together instead of one miss after another."""
    ox, oy, oz = offsets
    nx, ny, nz = shape
    y_lo, y_hi = max(2 * by0 - oy, 0), min(2 * by1 - oy, ny)
    z_lo, z_hi = max(2 * bz0 - oz, 0), min(2 * bz1 - oz, nz)
    for x in range(max(2 * bx - ox, 0), min(2 * bx - ox + 2, nx)):
        for y in range(y_lo, y_hi):
            start = (x * ny + y) * nz
            for i in range(start + z_lo, start + z_hi, 64):  # a cache line apart
                prefetch(flat, i)
            prefetch(flat, start + z_hi - 1)


@jit_inline
def _blocks_on(cells, offset):
    """How many blocks (whole or cut by a wall) lie along an axis of ``cells`` cells when the
    partition is shifted by ``offset`` (0 or 1)."""
    return (cells + offset + 1) // 2


@jit_inline
def _step_group(flat, leftover, touched, g, stable, dirty, use_stable, offsets, shape, key,
                tables, counts, paths) -> None:
    """The columns of tiles of group g (every GROUPS-th, from column g), bottom to top."""
    ox, oy, oz = offsets
    ntx, nty, ntz = stable.shape
    nbx, nby, nbz = _blocks_on(shape[0], ox), _blocks_on(shape[1], oy), _blocks_on(shape[2], oz)
    pbit = np.uint8(1 << (ox + 2 * oy + 4 * oz))
    fall_blocks = 0  # counted here, not in ``paths``: a store per block costs
    nothing_blocks = 0
    for col in range(g, ntx * nty, GROUPS):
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
            # the next column of blocks on x starts 2 * ny * nz cells on: each is asked for
            # while the one before it is stepped (the first of a run just before, so that its
            # lines at least arrive together)
            _prefetch_blocks(flat, bx0, by0, by1, bz0, bz1, offsets, shape)
            for bx in range(bx0, bx1):
                if bx + 1 < bx1:
                    _prefetch_blocks(flat, bx + 1, by0, by1, bz0, bz1, offsets, shape)
                for by in range(by0, by1):
                    n_fall, n_nothing = _step_block_column(
                        flat, leftover, touched, tx, ty, bx, by, bz0, bz1,
                        offsets, shape, key, tables, counts, paths, g)
                    fall_blocks += n_fall
                    nothing_blocks += n_nothing
        if use_stable:
            _flag_touched(dirty, touched, tx, ty)
    paths[g, PATH_FALL] += fall_blocks
    paths[g, PATH_NOTHING] += nothing_blocks


@jit_inline
def _share(worker, workers):
    """The groups [lo, hi) that ``worker`` of ``workers`` steps first: a fixed share, so that
    from step to step each thread finds its cells in its own core's cache."""
    return worker * GROUPS // workers, (worker + 1) * GROUPS // workers


#: Entries of ``taken`` per share: an int64 cache line, so two shares' counters never share one.
SHARE_STRIDE = 8


@jit_step
def step_worker(grid, offsets, key, tables, stable, dirty, use_stable, counts, paths, worker,
                workers, taken) -> None:
    """Worker ``worker`` of ``workers`` of one step (:func:`step_world`): its own share of the
    groups first (_share), then what is left of the others'. A group is taken by an atomic
    counter per share (``taken[share * SHARE_STRIDE]``, zero at the step's start), so a worker whose
    core runs slower, or that starts late, does fewer groups instead of holding the step up.
    One worker (``0, 1``) steps every group in order: the call a batch makes per world."""
    flat = grid.reshape(-1)
    leftover = np.empty(_blocks_on(grid.shape[2], offsets[2]) + 4, dtype=np.int64)
    # tiles on z that changes touched in the current column of tiles (_touch; cleared by
    # _flag_touched, and not read at all without the settled-tile cache)
    touched = np.zeros(stable.shape[2], dtype=np.uint16)
    if workers == 1:
        # every group in order, as the counters below would hand them out, without them; a
        # group past the last column of tiles has none (a small world has fewer columns than
        # groups, and the batch steps many small worlds)
        for g in range(min(GROUPS, stable.shape[0] * stable.shape[1])):
            _step_group(flat, leftover, touched, g, stable, dirty, use_stable, offsets,
                        grid.shape, key, tables, counts, paths)
        return
    for k in range(workers):
        share = (worker + k) % workers
        lo, hi = _share(share, workers)
        g = lo + fetch_add(taken, share * SHARE_STRIDE)
        while g < hi:
            _step_group(flat, leftover, touched, g, stable, dirty, use_stable, offsets,
                        grid.shape, key, tables, counts, paths)
            g = lo + fetch_add(taken, share * SHARE_STRIDE)


# A step's cue to the crew (StepCrew), an int64 array: how many steps were handed out and how many
# helper shares of them ended, which arrays they are for, and the step's own arguments. The lead
# writes a step's arguments before it counts the step handed out, and the next step's only once
# every helper has counted this one ended, so a helper never reads them half written.
_HANDED, _ENDED, _BINDING, _WORKERS, _OX, _OY, _OZ, _KEY, _USE_STABLE = range(9)
#: Reads of the cue a waiting thread makes before it sleeps: about a millisecond (0.3-1 ns
#: each, by host).
SPIN_READS = 1_000_000
#: How long a retiring helper may take to end (it ends within one SPIN_READS wait, or a wake-up).
RETIRE_TIMEOUT_S = 5.0


@jit
def _wait_until(cue, index, target, reads) -> bool:
    """Whether ``cue[index]`` reached ``target`` within ``reads`` reads of it."""
    for _ in range(reads):
        if load_acquire(cue, index) >= target:
            return True
    return False


@jit
def _hand_out(cue, taken) -> None:
    """Zero the group counters, then count the next step handed out (a release store: a helper
    that sees the count sees the counters and the arguments written before it)."""
    taken[:] = 0
    store_release(cue, _HANDED, cue[_HANDED] + 1)


@jit_step
def _serve(grid, tables, stable, dirty, counts, paths, taken, cue, binding, worker, seen, reads,
           ended) -> int:
    """A worker's share of the steps handed out on ``cue``, with the GIL released. ``seen``: how
    many steps were handed out before the next one it takes.

    A helper (not ``lead``) waits for the next step, takes its share, counts it ended, and again;
    back to Python (returning the new count) when none came within ``reads`` reads of the count,
    or the next is for other arrays than ``binding``'s (it has not taken that one). The step's
    lead (``ended``: the count of helper shares ended it waits for, taken before it handed the
    step out; 0 for a helper) steps as worker 0 and waits for every helper's share to end: the
    new count, or -1 if they had not ended within ``reads`` reads."""
    lead = ended > 0
    if not lead and (not _wait_until(cue, _HANDED, seen + 1, reads)
                     or cue[_BINDING] != binding):
        return seen
    while True:
        seen += 1
        step_worker(grid, (cue[_OX], cue[_OY], cue[_OZ]), np.uint64(cue[_KEY]), tables, stable,
                    dirty, cue[_USE_STABLE] != 0, counts, paths, worker, cue[_WORKERS], taken)
        if lead:
            return seen if _wait_until(cue, _ENDED, ended, reads) else -1
        fetch_add(cue, _ENDED)
        if not _wait_until(cue, _HANDED, seen + 1, reads) or cue[_BINDING] != binding:
            return seen


class StepCrew:
    """Helper threads (daemons) that step with a caller of :func:`step_world`, each running
    :func:`_serve`: exactly ``workers - 1`` of them for a step of ``workers`` (hired or retired
    between steps), and every one takes a share of every step, so that none is ever behind.

    A helper waits for the next step a little while reading the cue, like an OpenMP thread,
    and only then sleeps on a condition: woken from sleep at every step, a helper cost more than
    a small world's whole step on a VM whose idle vCPUs are descheduled. The step's arrays are
    bound once per world (a new binding sends each helper back to Python for them), so that a
    helper takes its share without the GIL. One step at a time (:attr:`busy`). A helper that is
    late only finds fewer groups left: a worker takes whatever the others leave."""

    def __init__(self, size: int) -> None:
        self.size = size  # helpers at most
        self.busy = threading.Lock()
        self.broken = False  # a helper ended: steps are taken on the caller's thread alone
        self._changed = threading.Condition()
        self._cue = np.zeros(9, dtype=np.int64)
        self._key = self._cue[_KEY:_KEY + 1].view(np.uint64)  # the key's bits, unsigned
        self._arrays: tuple = ()
        self._threads: list[threading.Thread] = []
        self._wanted = 0  # helpers with a higher number end
        self._retiring: list[threading.Thread] = []
        self._asleep = 0  # helpers waiting on _changed

    def step(self, grid, offsets, key, tables, stable, dirty, use_stable, counts, paths,
             workers: int) -> bool:
        """:func:`step_world` with ``workers`` (fewer where no more threads start); the caller
        holds :attr:`busy`. False, stepping nothing, where no helper is left to take a share
        (the caller steps alone). Once the step is handed out it returns, or raises (an
        interrupt included), only after every helper's share has ended."""
        self._staff(min(workers, self.size + 1) - 1)
        workers = len(self._threads) + 1
        if workers == 1 or self.broken:
            return False
        arrays = (grid, tables, stable, dirty, counts, paths)
        if len(self._arrays) != len(arrays) + 1 or any(
                a is not b for a, b in zip(arrays, self._arrays)):
            with self._changed:
                self._arrays = (*arrays, new_taken(self.size + 1))
                self._cue[_BINDING] += 1
        cue = self._cue
        ended = int(cue[_ENDED]) + workers - 1
        cue[_WORKERS], cue[_USE_STABLE] = workers, use_stable
        cue[_OX], cue[_OY], cue[_OZ] = offsets
        self._key[0] = key
        seen = int(cue[_HANDED])
        try:
            _hand_out(cue, self._arrays[-1])
            with self._changed:  # under the lock: a helper that is about to sleep sees the step
                if self._asleep:
                    self._changed.notify_all()
            _serve(*self._arrays, cue, cue[_BINDING], 0, seen, SPIN_READS, ended)
        finally:
            # none may still write once this returns, nor miss the next step's count; also
            # where an interrupt came while the step was handed out
            if int(cue[_HANDED]) > seen:
                self._await(ended)
        return True

    def _await(self, ended: int) -> None:
        """Until the helpers have counted ``ended`` shares (an interrupt meanwhile is raised
        again after)."""
        interrupted: BaseException | None = None
        while True:
            try:
                if _wait_until(self._cue, _ENDED, ended, SPIN_READS):
                    break
                if not all(thread.is_alive() for thread in self._threads):
                    self.broken = True
                    msg = "a stepping helper thread ended during a step"
                    raise RuntimeError(msg)
                time.sleep(1e-4)
            except (KeyboardInterrupt, SystemExit) as exc:
                interrupted = interrupted or exc
        if interrupted is not None:
            raise interrupted

    def _staff(self, helpers: int) -> None:
        """Hire or retire helpers, between steps, until there are ``helpers`` (or as many as
        could start). A retiree still running after RETIRE_TIMEOUT_S breaks the crew."""
        if helpers == len(self._threads) and not self._retiring:
            return
        with self._changed:
            self._wanted = helpers
            self._changed.notify_all()
        # kept until they have ended, through an interrupt of the join too
        self._retiring += self._threads[helpers:]
        del self._threads[helpers:]
        for thread in self._retiring:
            thread.join(RETIRE_TIMEOUT_S)
        if any(thread.is_alive() for thread in self._retiring):
            self.broken = True
            return
        self._retiring = []
        while len(self._threads) < helpers:
            worker = len(self._threads) + 1
            # it starts from the count now: the next step handed out is its first
            thread = threading.Thread(target=self._work, args=(worker, int(self._cue[_HANDED])),
                                      name=f"cellworld_step_{worker}", daemon=True)
            self._threads.append(thread)  # counted even if an interrupt ends start()'s wait
            try:
                thread.start()
            except RuntimeError:  # no more threads in this process: step with fewer
                self._threads.pop()
                with self._changed:
                    self._wanted = len(self._threads)
                return

    def _work(self, worker: int, seen: int) -> None:
        while True:
            with self._changed:
                while self._cue[_HANDED] == seen:  # no step for a while
                    if worker > self._wanted:
                        return
                    self._asleep += 1
                    self._changed.wait()
                    self._asleep -= 1
                binding, arrays = int(self._cue[_BINDING]), self._arrays
            seen = _serve(*arrays, self._cue, binding, worker, seen, SPIN_READS, 0)


_crew = PerProcess(lambda: StepCrew(max_threads() - 1))


def new_taken(workers: int = 1) -> np.ndarray:
    """The group counters of a step of ``workers`` workers (:func:`step_worker`), all zero."""
    return np.zeros(workers * SHARE_STRIDE, dtype=np.int64)


def step_world(grid: np.ndarray, offsets: tuple[int, int, int], key: np.uint64,
               tables: KernelTables, stable: np.ndarray, dirty: np.ndarray, use_stable: bool,
               counts: np.ndarray, paths: np.ndarray, workers: int = 1) -> None:
    """One step of the whole world under partition ``offsets`` (ox, oy, oz), in place.

    ``key`` is the step's block key (rng.step_key); ``counts[g, r]`` accumulates the reactions
    fired by group g, ``paths[g, p]`` the blocks that took path p; ``dirty`` receives the tiles
    to invalidate (see the module doc).

    ``workers`` (Simulation.step passes numba's thread count) share out the groups: the
    calling thread is worker 0 and the threads of a :class:`StepCrew` the others, each running
    the serial kernel :func:`step_worker` with the GIL released. Not a numba parallel loop: the
    step kernel's cold compile took 24 s with one around the kernel, 13 s of it for the loop
    (its lowering optimises the whole linked kernel again, and more than once), the longest
    part of a cold start. Which worker steps a group never changes the result: the blocks of a
    step are independent, and the counts are kept per group. A caller that finds the crew busy
    (another thread's step) steps alone."""
    if workers > 1:
        crew = _crew.get()
        if not crew.broken and crew.busy.acquire(blocking=False):
            try:
                if crew.step(grid, offsets, key, tables, stable, dirty, use_stable, counts,
                             paths, workers):
                    return
            finally:
                crew.busy.release()
    step_worker(grid, offsets, key, tables, stable, dirty, use_stable, counts, paths, 0, 1,
                new_taken())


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

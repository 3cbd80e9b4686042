"""The agents' step and tools, jitted: every agent of a step in one call (docs/agents.md).

An agent is one row of ``ints`` (the columns below) and one row of ``carried`` (cells per
element id). Rows are in name order, which is the order agents act in. Each agent's turn:

1. turn: yaw += the command's turn rate (a discrete turn_left / turn_right: a quarter turn);
2. move: progress += the command's velocity turned by yaw (each axis clamped below 2 cells);
   then on x and then on y, one cell where |progress| >= 1 cell; a discrete move is one cell
   along, against, left or right of the front. A one-cell move needs every cell the body enters
   free (inside the world, vacuum, liquid or gas); their contents move into the cells the body
   leaves. A body blocked only in its bottom layer, by solids, steps up when the cells one
   higher are free. A discrete dig or place acts here instead of a move;
3. jump: when supported and the layer above is free, up one cell;
4. fall: when not supported and it did not jump, down one cell.

Fixed point: yaw in 1/65536 turn, progress and velocity in 1/65536 cell, turn rate in 1/65536
turn per step; sines and cosines come from a table of integers, so that every platform computes
the same moves. Nothing here draws random numbers.
"""

from __future__ import annotations

import numpy as np
from numba.core import cgutils, types
from numba.extending import intrinsic

from ..jit import jit, jit_inline, jit_step
from .words import load_word, store_word

#: Fixed-point unit: one cell of progress, one full turn of yaw.
ONE = 65536
QUARTER = ONE // 4
#: |progress| stays below this many cells on each axis.
MAX_PROGRESS = 2 * ONE - 1

# Columns of ``ints``.
X, Y, Z = 0, 1, 2              # the body box's lowest cell
W, D, H = 3, 4, 5              # its size
YAW = 6                        # heading, 0 .. ONE-1 (0 = +x, counter-clockwise)
PX, PY = 7, 8                  # sub-cell progress on x and y
CMD_FORWARD, CMD_LATERAL, CMD_TURN, CMD_JUMP = 9, 10, 11, 12   # the command in force
CAPACITY = 13
ACTION = 14                    # the discrete action of the next step (0: none)
BLOCKED_ELEMENT = 15           # what blocked a move in the last step (-1: nothing)
BLOCKED_X, BLOCKED_Y, BLOCKED_Z = 16, 17, 18
MOVED_X, MOVED_Y, MOVED_Z = 19, 20, 21   # the body's displacement over the last step
TOOL = 22                      # the last dig or place: TOOL_NONE, TOOL_DIG, TOOL_PLACE
TOOL_CELLS = 23                # how many cells it moved
COLUMNS = 24

TOOL_NONE, TOOL_DIG, TOOL_PLACE = 0, 1, 2

# Discrete action codes (the order of agents.ACTIONS).
NOOP, FORWARD, BACKWARD, LEFT, RIGHT, TURN_LEFT, TURN_RIGHT, JUMP, DIG, PLACE = range(10)

# Targets of dig and place.
TARGET_FRONT, TARGET_BELOW, TARGET_ABOVE = 0, 1, 2

#: Sort keys pack (rank, z, y, x) into one int64: each field gets this many bits.
_KEY_BITS = 16
_KEY_MASK = (1 << _KEY_BITS) - 1


def trig_tables() -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of every fixed-point yaw, times ONE, rounded to integers."""
    angles = np.arange(ONE) * (2 * np.pi / ONE)
    cos = np.rint(np.cos(angles) * ONE).astype(np.int64)
    sin = np.rint(np.sin(angles) * ONE).astype(np.int64)
    for array in (cos, sin):
        array.setflags(write=False)
    return cos, sin


@jit
def front_quadrant(yaw: int) -> int:
    """The axis direction nearest ``yaw`` as a quarter (0 +x, 1 +y, 2 -x, 3 -y); an exact
    diagonal takes the x direction."""
    base = yaw // QUARTER
    rest = yaw % QUARTER
    if rest > QUARTER // 2 or (rest == QUARTER // 2 and base % 2 == 1):
        base += 1
    return base % 4


@jit
def _direction(quadrant: int) -> tuple[int, int]:
    q = quadrant % 4
    if q == 0:
        return 1, 0
    if q == 1:
        return 0, 1
    if q == 2:
        return -1, 0
    return 0, -1


@jit
def _inside(shape, i: int, j: int, k: int) -> bool:
    return 0 <= i < shape[0] and 0 <= j < shape[1] and 0 <= k < shape[2]


@jit
def forget_tiles(stable, tile: int, shape, lo0, lo1, lo2, hi0, hi1, hi2) -> None:
    """Clear the settled bits of every tile within one cell of the box lo..hi (inclusive)."""
    a0 = max(lo0 - 1, 0) // tile
    a1 = max(lo1 - 1, 0) // tile
    a2 = max(lo2 - 1, 0) // tile
    b0 = min(hi0 + 1, shape[0] - 1) // tile
    b1 = min(hi1 + 1, shape[1] - 1) // tile
    b2 = min(hi2 + 1, shape[2] - 1) // tile
    for a in range(a0, b0 + 1):
        for b in range(a1, b1 + 1):
            for c in range(a2, b2 + 1):
                stable[a, b, c] = 0


@jit
def _first_not_free(grid, free, wall, x0, y0, z0, x1, y1, z1, bx0, by0, bz0, bx1, by1, bz1):
    """The first cell of the box x0..x1 (inclusive) outside the box bx0..bx1 that is not free,
    as (element, i, j, k), or (-1, 0, 0, 0). Outside the world reads as ``wall``."""
    shape = grid.shape
    for i in range(x0, x1 + 1):
        for j in range(y0, y1 + 1):
            for k in range(z0, z1 + 1):
                if bx0 <= i <= bx1 and by0 <= j <= by1 and bz0 <= k <= bz1:
                    continue
                if not _inside(shape, i, j, k):
                    return wall, i, j, k
                e = grid[i, j, k]
                if not free[e]:
                    return e, i, j, k
    return -1, 0, 0, 0


@jit
def _after(i: int, j: int, k: int, y0: int, z0: int, y1: int, z1: int):
    """The cell after (i, j, k) in x, y, z order within a box whose y and z span y0..y1 and
    z0..z1."""
    k += 1
    if k > z1:
        k = z0
        j += 1
        if j > y1:
            j = y0
            i += 1
    return i, j, k


@jit
def _shift_body(grid, agent_id, stable, tile, row, dx, dy, dz) -> None:
    """Move the body of ``row`` by (dx, dy, dz), each -1, 0 or 1; the caller checked that every
    cell it enters is free. The contents of the entered cells move, in order, into the cells
    it leaves (both taken in x, y, z order), so the fluid closes in behind."""
    x0, y0, z0 = row[X], row[Y], row[Z]
    x1, y1, z1 = x0 + row[W] - 1, y0 + row[D] - 1, z0 + row[H] - 1
    # the cells left, in order, receive the cells entered, in order
    li, lj, lk = x0, y0, z0
    for i in range(x0 + dx, x1 + dx + 1):
        for j in range(y0 + dy, y1 + dy + 1):
            for k in range(z0 + dz, z1 + dz + 1):
                if x0 <= i <= x1 and y0 <= j <= y1 and z0 <= k <= z1:
                    continue
                # the next cell of the old body that the new one does not cover
                while x0 <= li - dx <= x1 and y0 <= lj - dy <= y1 and z0 <= lk - dz <= z1:
                    li, lj, lk = _after(li, lj, lk, y0, z0, y1, z1)
                grid[li, lj, lk] = grid[i, j, k]
                grid[i, j, k] = agent_id
                li, lj, lk = _after(li, lj, lk, y0, z0, y1, z1)
    row[X] += dx
    row[Y] += dy
    row[Z] += dz
    row[MOVED_X] += dx
    row[MOVED_Y] += dy
    row[MOVED_Z] += dz
    shape = grid.shape
    forget_tiles(stable, tile, shape, min(x0, x0 + dx), min(y0, y0 + dy), min(z0, z0 + dz),
                 max(x1, x1 + dx), max(y1, y1 + dy), max(z1, z1 + dz))


@jit
def _entered_blocker(grid, free, wall, row, dx, dy, dz):
    """What blocks a move of ``row`` by (dx, dy, dz): (element, i, j, k), or element -1."""
    x0, y0, z0 = row[X], row[Y], row[Z]
    x1, y1, z1 = x0 + row[W] - 1, y0 + row[D] - 1, z0 + row[H] - 1
    return _first_not_free(grid, free, wall, x0 + dx, y0 + dy, z0 + dz, x1 + dx, y1 + dy,
                           z1 + dz, x0, y0, z0, x1, y1, z1)


@jit
def _try_step(grid, free, solid, wall, agent_id, stable, tile, row, dx, dy) -> bool:
    """One cell on x or y, with step-up; on a block, note what blocked it."""
    blocker, bi, bj, bk = _entered_blocker(grid, free, wall, row, dx, dy, 0)
    if blocker < 0:
        _shift_body(grid, agent_id, stable, tile, row, dx, dy, 0)
        return True
    # step-up: only the bottom layer of the entered cells is blocked, and by solids ...
    x0, y0, z0 = row[X], row[Y], row[Z]
    x1, y1 = x0 + row[W] - 1, y0 + row[D] - 1
    shape = grid.shape
    bottom_only = True
    for i in range(x0 + dx, x1 + dx + 1):
        for j in range(y0 + dy, y1 + dy + 1):
            if x0 <= i <= x1 and y0 <= j <= y1:
                continue
            if not _inside(shape, i, j, z0):
                bottom_only = False
            else:
                e = grid[i, j, z0]
                if not free[e] and not solid[e]:
                    bottom_only = False
    if bottom_only:
        # ... and the cells one higher (the entered column up to h + 1, the layer above) free
        top = z0 + row[H]
        above, _, _, _ = _first_not_free(grid, free, wall, x0, y0, top, x1, y1, top,
                                         0, 0, -1, -1, -1, -1)
        if above < 0:
            higher, _, _, _ = _entered_blocker(grid, free, wall, row, dx, dy, 1)
            if higher < 0:
                _shift_body(grid, agent_id, stable, tile, row, dx, dy, 1)
                return True
    row[BLOCKED_ELEMENT] = blocker
    row[BLOCKED_X], row[BLOCKED_Y], row[BLOCKED_Z] = bi, bj, bk
    return False


@jit
def supported(grid, solid, row) -> bool:
    """A solid (an agent is one) under a cell of the bottom layer, or the world's floor."""
    z0 = row[Z]
    if z0 == 0:
        return True
    for i in range(row[X], row[X] + row[W]):
        for j in range(row[Y], row[Y] + row[D]):
            if solid[grid[i, j, z0 - 1]]:
                return True
    return False


@jit
def _layer_free(grid, free, wall, row, k) -> bool:
    """Whether the layer k over the body's footprint is free (inside the world)."""
    e, _, _, _ = _first_not_free(grid, free, wall, row[X], row[Y], k, row[X] + row[W] - 1,
                                 row[Y] + row[D] - 1, k, 0, 0, -1, -1, -1, -1)
    return e < 0


@jit
def target_box(row, target: int, reach: int, shape):
    """The target region ``target`` of the body ``row``, clipped to the world: (lo, hi) as six
    ints; empty when any lo > hi."""
    x0, y0, z0 = row[X], row[Y], row[Z]
    x1, y1, z1 = x0 + row[W] - 1, y0 + row[D] - 1, z0 + row[H] - 1
    if target == TARGET_BELOW:
        z0, z1 = z0 - 1, z0 - 1
    elif target == TARGET_ABOVE:
        z0, z1 = z1 + 1, z1 + 1
    else:
        fx, fy = _direction(front_quadrant(row[YAW]))
        if fx > 0:
            x0, x1 = x1 + 1, x1 + reach
        elif fx < 0:
            x0, x1 = x0 - reach, x0 - 1
        elif fy > 0:
            y0, y1 = y1 + 1, y1 + reach
        else:
            y0, y1 = y0 - reach, y0 - 1
    return (max(x0, 0), max(y0, 0), max(z0, 0),
            min(x1, shape[0] - 1), min(y1, shape[1] - 1), min(z1, shape[2] - 1))


@jit
def box_cells(x0, y0, z0, x1, y1, z1) -> np.ndarray:
    """The cells of a box (inclusive) as an N x 3 int64 array (none when it is empty)."""
    n = max(x1 - x0 + 1, 0) * max(y1 - y0 + 1, 0) * max(z1 - z0 + 1, 0)
    out = np.empty((n, 3), dtype=np.int64)
    c = 0
    for i in range(x0, x1 + 1):
        for j in range(y0, y1 + 1):
            for k in range(z0, z1 + 1):
                out[c, 0], out[c, 1], out[c, 2] = i, j, k
                c += 1
    return out


@jit
def distance_to_body(row, i: int, j: int, k: int) -> int:
    """Chebyshev distance from cell (i, j, k) to the body box (0 inside it)."""
    dx = max(row[X] - i, 0, i - (row[X] + row[W] - 1))
    dy = max(row[Y] - j, 0, j - (row[Y] + row[D] - 1))
    dz = max(row[Z] - k, 0, k - (row[Z] + row[H] - 1))
    return max(dx, dy, dz)


@jit
def _ordered(cells, row, lowest_first: bool) -> np.ndarray:
    """The order of ``cells`` for a tool: dig takes nearest first, then highest, then by y and
    x; place fills lowest first, then nearest, then by y and x."""
    keys = np.empty(cells.shape[0], dtype=np.int64)
    for c in range(cells.shape[0]):
        i, j, k = cells[c, 0], cells[c, 1], cells[c, 2]
        near = distance_to_body(row, i, j, k)
        if lowest_first:
            first, second = k, near
        else:
            first, second = near, _KEY_MASK - k
        keys[c] = (((first << _KEY_BITS | second) << _KEY_BITS | j) << _KEY_BITS) | i
    return _argsort(keys)


#: Shell sort's gaps (Ciura's, then each about 2.25 times the one before), largest first.
_GAPS = np.array([88573, 39365, 17496, 7776, 3456, 1536, 701, 301, 132, 57, 23, 10, 4, 1],
                 dtype=np.int64)


@jit
def _argsort(keys) -> np.ndarray:
    """The indices that sort ``keys`` (a cell's key is unique: any sort gives this order).
    A shell sort: numba's own argsort compiled for 1.3 s of the agents' step's first start,
    for some dozens of cells a tool takes."""
    order = np.arange(keys.size)
    for gap in _GAPS:
        for i in range(gap, keys.size):
            moving = order[i]
            j = i
            while j >= gap and keys[order[j - gap]] > keys[moving]:
                order[j] = order[j - gap]
                j -= gap
            order[j] = moving
    return order


#: ``transfer``'s element for a dig (any matter into the inventory).
DIGGING = -1


@jit
def transfer(grid, agent_id, stable, tile, row, carried_row, moved_row, cells, element: int,
             count: int) -> int:
    """Dig (``element`` DIGGING) or place ``element``: move up to ``count`` cells between
    ``cells`` and the inventory ``carried_row``, in the tool's order; ``moved_row`` counts them
    by element. A dig takes matter (not agents) until the capacity is reached; a place fills
    vacuum cells with what is carried."""
    digging = element == DIGGING
    limit = min(count, row[CAPACITY] - carried_row.sum()) if digging else min(
        count, carried_row[element])
    moved = 0
    if limit <= 0:
        return 0
    shape = grid.shape
    for c in _ordered(cells, row, not digging):
        i, j, k = cells[c, 0], cells[c, 1], cells[c, 2]
        e = grid[i, j, k]
        if digging:
            if e == 0 or e == agent_id:
                continue
            grid[i, j, k] = 0
            carried_row[e] += 1
            moved_row[e] += 1
        else:
            if e != 0:
                continue
            grid[i, j, k] = element
            carried_row[element] -= 1
            moved_row[element] += 1
        forget_tiles(stable, tile, shape, i, j, k, i, j, k)
        moved += 1
        if moved == limit:
            break
    return moved


#: ``most_carried`` of an empty inventory.
NOTHING_CARRIED = -2


@jit
def most_carried(carried_row) -> int:
    """The element carried most (the lowest id among equals), or NOTHING_CARRIED."""
    best, best_count = NOTHING_CARRIED, 0
    for e in range(carried_row.size):
        if carried_row[e] > best_count:
            best, best_count = e, carried_row[e]
    return best


@jit
def _clamp(value: int) -> int:
    return max(-MAX_PROGRESS, min(MAX_PROGRESS, value))


@jit
def _turn(grid, ints, carried, tool, a, free, solid, wall, agent_id, stable, tile, cos, sin):
    """One agent's turn (see the module's docstring)."""
    row = ints[a]
    action = row[ACTION]
    row[ACTION] = NOOP
    row[BLOCKED_ELEMENT] = -1
    row[MOVED_X] = row[MOVED_Y] = row[MOVED_Z] = 0
    # 1. turn
    yaw = row[YAW] + row[CMD_TURN]
    if action == TURN_LEFT:
        yaw += QUARTER
    elif action == TURN_RIGHT:
        yaw -= QUARTER
    row[YAW] = yaw % ONE
    # 2. move (or act with a tool)
    forward, lateral = row[CMD_FORWARD], row[CMD_LATERAL]
    if forward != 0 or lateral != 0:
        c, s = cos[row[YAW]], sin[row[YAW]]
        row[PX] = _clamp(row[PX] + ((forward * c - lateral * s) >> 16))
        row[PY] = _clamp(row[PY] + ((forward * s + lateral * c) >> 16))
    for axis in range(2):
        column = PX if axis == 0 else PY
        progress = row[column]
        if progress >= ONE or progress <= -ONE:
            sign = 1 if progress > 0 else -1
            if _try_step(grid, free, solid, wall, agent_id, stable, tile, row,
                         sign if axis == 0 else 0, sign if axis == 1 else 0):
                row[column] -= sign * ONE
            else:
                row[column] = 0
    if FORWARD <= action <= RIGHT:
        quadrant = front_quadrant(row[YAW]) + (0, 0, 2, 1, 3)[action]
        dx, dy = _direction(quadrant)
        _try_step(grid, free, solid, wall, agent_id, stable, tile, row, dx, dy)
    elif action == DIG or action == PLACE:
        tool[a, :] = 0
        lo_hi = target_box(row, TARGET_FRONT, 1, grid.shape)
        cells = box_cells(lo_hi[0], lo_hi[1], lo_hi[2], lo_hi[3], lo_hi[4], lo_hi[5])
        element = DIGGING if action == DIG else most_carried(carried[a])
        moved = 0
        if element != NOTHING_CARRIED:
            moved = transfer(grid, agent_id, stable, tile, row, carried[a], tool[a], cells,
                             element, 1)
        row[TOOL] = TOOL_DIG if action == DIG else TOOL_PLACE
        row[TOOL_CELLS] = moved
    # 3. jump, 4. fall
    jumped = False
    if action == JUMP or row[CMD_JUMP] != 0:
        if supported(grid, solid, row) and _layer_free(grid, free, wall, row, row[Z] + row[H]):
            _shift_body(grid, agent_id, stable, tile, row, 0, 0, 1)
            jumped = True
    if not jumped and not supported(grid, solid, row):
        _shift_body(grid, agent_id, stable, tile, row, 0, 0, -1)


@jit_step
def step_agents(grid, ints, carried, tool, free, solid, wall: int, agent_id: int, stable,
                tile: int, cos, sin) -> None:
    """Every agent's turn of one step, in row (name) order."""
    for a in range(ints.shape[0]):
        _turn(grid, ints, carried, tool, a, free, solid, wall, agent_id, stable, tile, cos, sin)


@intrinsic
def _copy_bytes(typingctx, dst, dst_at, src, src_at, count):
    """``count`` bytes from byte ``src_at`` of uint8 array ``src``'s data to byte ``dst_at`` of
    ``dst``'s (no overlap): one memcpy, where numba's slice assignment checks overlap and a loop
    copies byte by byte."""
    if not (isinstance(dst, types.Array) and isinstance(src, types.Array)
            and dst.dtype == types.uint8 and src.dtype == types.uint8):
        return None

    def codegen(context, builder, sig, args):
        d = context.make_array(sig.args[0])(context, builder, args[0])
        s = context.make_array(sig.args[2])(context, builder, args[2])
        cgutils.raw_memcpy(builder, builder.gep(d.data, [args[1]]),
                           builder.gep(s.data, [args[3]]), args[4],
                           context.get_constant(types.intp, 1))
        return context.get_dummy_value()

    return types.void(dst, types.intp, src, types.intp, types.intp), codegen


@jit_inline
def _copy_run(dst, dst_at, src, src_at, count) -> None:
    """:func:`_copy_bytes`, where a run of 8 to 16 bytes (a view's column in a small world)
    is two unaligned words, overlapping where it is shorter than 16: a call of memcpy per
    column cost more than the column."""
    if 8 <= count <= 16:
        last = count - 8
        head = load_word(src, src_at)
        tail = load_word(src, src_at + last)
        store_word(dst, dst_at, head)
        store_word(dst, dst_at + last, tail)
    else:
        _copy_bytes(dst, dst_at, src, src_at, count)


@jit
def observe_voxels(grid, ints, a: int, k: int, wall: int, out) -> None:
    """The k x k x k cells around agent ``a`` into ``out`` (uint8), axes (forward, left, up),
    centred on the body's middle column at its middle height (rounded down); outside the world
    reads as ``wall``."""
    row = ints[a]
    fx, fy = _direction(front_quadrant(row[YAW]))
    lx, ly = -fy, fx
    ci = row[X] + (row[W] - 1) // 2
    cj = row[Y] + (row[D] - 1) // 2
    ck = row[Z] + (row[H] - 1) // 2
    half = k // 2
    nx, ny, nz = grid.shape
    # the w of the view that lie inside on z: the same for every column, copied as one run
    w0 = max(0, half - ck)
    w1 = min(k, nz + half - ck)
    run = w1 - w0
    if run < k:  # some or all of every column is outside on z
        out[...] = wall
    if run <= 0:
        return
    # a run of z is contiguous in both arrays (their last strides one byte): one memcpy each
    gs, vs = grid.strides, out.strides
    contiguous = gs[2] == 1 and vs[2] == 1
    for u in range(k):
        i = ci + (u - half) * fx - half * lx
        j = cj + (u - half) * fy - half * ly
        for v in range(k):
            if 0 <= i < nx and 0 <= j < ny:
                z = ck - half + w0
                if contiguous:
                    _copy_run(out, u * vs[0] + v * vs[1] + w0, grid,
                              i * gs[0] + j * gs[1] + z, run)
                else:
                    for w in range(run):
                        out[u, v, w0 + w] = grid[i, j, z + w]
            elif run == k:  # else filled already
                for w in range(k):
                    out[u, v, w] = wall
            i += lx
            j += ly


@jit
def observe_all(grid, ints, k: int, wall: int, out) -> None:
    """observe_voxels for every agent: ``out`` is (agents, k, k, k)."""
    for a in range(ints.shape[0]):
        observe_voxels(grid, ints, a, k, wall, out[a])

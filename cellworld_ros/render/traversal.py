"""The default renderer: an Amanatides-Woo voxel traversal straight on the grid (numba).

Each pixel's ray is clipped to the box of the cells that hold matter (outside it there is only
air: a camera on the ground sees the sky through the few cells above the highest matter, not
through the rest of a block) and walks the cells it crosses, one face at a time, until it meets
a non-vacuum cell. Rays cross air fast through a coarse grid of ``2**COARSE_SHIFT`` cubes of
cells holding each block's Chebyshev distance to the nearest block with matter: from a block at
distance d the ray jumps straight out of the cube of empty blocks of radius d - 1 around it
(the cube cut to the box, so a ray that leaves the box during a jump is done). In a block with
matter it walks cell by cell until it hits or leaves the block. A second walk, from the centre
of the face hit toward the light, gives the face's shadow; it is remembered per face (a byte
per cell) until the world changes. A change of the world costs one serial pass over the grid
(the block occupancy and the box) and two over the blocks (the distances); a small world's
summed-volume table (below) is one more pass, and 4 bytes a cell.

What a frame derives from the grid (the distances, the box of matter, the summed-volume table,
the shadow bytes) is kept per world: under the same version it is used again; a small world (at
most ``COMPARE_MAX_CELLS`` cells) also keeps a copy of its grid, so that a new version whose
grid did not change (a task world's step often changes nothing) keeps them too, and keeps its
last frame where the camera did not move either. Where a few cells changed (a body's step
changes two to four), they are folded into what is kept where they lie (``_patch``): the
summed-volume table gains the counts' deltas slab by slab, the box grows, a block that gains
matter has its distances carried on; only a block that empties, a side of the box that loses
its last matter or a world that held none has the distances and the box derived anew.
Everything kept is what the same grid would give again (integers all), so a frame is bit for
bit the frame of a renderer that keeps nothing.
:class:`BatchRenderer` renders B worlds of one shape, one camera each, in one call;
:class:`TraversalRenderer` is the batch of one.

Neighbouring rays cross the same air: the pixels go in tiles of ``TILE`` x ``TILE``, and each
tile's frustum (a box of directions holding all its rays) is first marched through the same
cubes of empty blocks, as one box-shaped cross-section; every ray of the tile then starts where
the frustum stopped, in an air cell, and finds the cell it would have found from the start (a
ray that runs exactly along a cell edge may find the cell on either side of it); a tile whose
frustum meets no matter at all is sky without a ray cast (half the tiles of a camera on the
ground). A small world
also keeps a summed-volume table of its cells with matter (eight reads tell whether any box of
cells holds matter), and its tiles march through air cell by cell instead, in steps that double
while the air holds: the eye of a task agent stands in a block with matter (the ground below
it), where a march by blocks cannot start, and most of its tiles then end their march at the
ground or in the sky. The threads take bands of tiles one at a time from a counter
(``core/shares.py``: no numba parallel loop, which cost seconds of cold compile), in
bit-reversed order, so that the last bands left are as cheap as any (sky and ground mixed).

All geometry is in cell units (``(x - origin) / voxel_size``); a ray's direction is scaled so
that its optical z component is one metre, so the parameter of a hit is its depth in metres.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ..core.jit import jit, jit_inline, jit_parallel, threads
from ..core.kernels.words import load_word
from ..core.shares import new_counter, run_shares, take
from .camera import Camera, Intrinsics
from .scene import Frame, VoxelScene
from .shading import BACKGROUND, LIGHT, SHADOW_OFFSET, shade_pixel, shade_table

COARSE_SHIFT = 2  # 4^3 blocks
#: Distances (in blocks) are counted up to this; farther is as good as this far.
MAX_SKIP = 15


@jit
def _skip_field(grid, shift, field, box) -> None:
    """``field`` (one entry per block) := the capped Chebyshev distance in blocks to the nearest
    block holding matter; ``box`` := the box of the cells holding matter (lo x y z, hi x y z;
    all 0 where none does). One serial pass over the grid, then the two raster passes of the
    chessboard distance transform over the blocks (exact for this metric: every step to any of
    the 26 neighbours costs one)."""
    nx, ny, nz = grid.shape
    cx, cy, cz = field.shape
    far = MAX_SKIP + 1
    field[:] = far
    ly, lz, hy, hz = ny, nz, -1, -1  # the box of matter's y- and z-sides, inclusive
    first, last = cx, -1  # the first and the last block of x-slices holding matter
    slab = np.empty((ny, nz), np.uint8)  # the OR of one block's x-slices: a plain, fast loop
    for b in range(cx):
        slab[:] = 0
        for i in range(b << shift, min((b + 1) << shift, nx)):
            for j in range(ny):
                for k in range(nz):
                    slab[j, k] |= grid[i, j, k]
        for j in range(ny):
            c = j >> shift
            for k in range(nz):
                if slab[j, k] != 0:
                    field[b, c, k >> shift] = 0
                    first, last = min(first, b), b
                    ly, hy = min(ly, j), max(hy, j)
                    lz, hz = min(lz, k), max(hz, k)
    box[:] = 0
    if last >= 0:  # the box's x-sides: the first and the last slice of those blocks with matter
        lx = first << shift
        while not grid[lx].any():
            lx += 1
        hx = min((last + 1) << shift, nx) - 1
        while not grid[hx].any():
            hx -= 1
        box[0], box[1], box[2], box[3], box[4], box[5] = lx, ly, lz, hx + 1, hy + 1, hz + 1
    _chessboard(field)


@jit_inline
def _chessboard(field) -> None:
    """The two raster passes of the chessboard distance transform over ``field``, in place:
    each entry becomes the least of itself and its neighbours' plus one, over every path.
    From 0 at the blocks with matter and ``MAX_SKIP + 1`` elsewhere, the capped distances;
    from such distances with some more blocks set to 0, those to the blocks with matter then
    (a path from a block at distance d is no shorter than d)."""
    cx, cy, cz = field.shape
    # forward: the 13 neighbours that come earlier in raster order; backward: the other 13
    for sweep in range(2):
        s = 1 - 2 * sweep
        for b0 in range(cx):
            b = b0 if s > 0 else cx - 1 - b0
            for c0 in range(cy):
                c = c0 if s > 0 else cy - 1 - c0
                for d0 in range(cz):
                    d = d0 if s > 0 else cz - 1 - d0
                    best = field[b, c, d]
                    if best == 0:
                        continue
                    for db in range(-1, 1):
                        for dc in range(-1, 2):
                            for dd in range(-1, 2):
                                if db == 0 and (dc > 0 or (dc == 0 and dd >= 0)):
                                    continue  # not before (b, c, d) in this sweep's order
                                bb, cc, ee = b + s * db, c + s * dc, d + s * dd
                                if 0 <= bb < cx and 0 <= cc < cy and 0 <= ee < cz:
                                    best = min(best, field[bb, cc, ee] + 1)
                    field[b, c, d] = best


def skip_distances(grid: np.ndarray, shift: int = COARSE_SHIFT) -> np.ndarray:
    """Per ``2**shift`` cube of cells, the Chebyshev distance in blocks to the nearest block
    holding matter (0: this one holds some; at most ``MAX_SKIP + 1``). A ray in a block at
    distance d may jump out of the cube of blocks of radius d - 1 around it: all air."""
    block = 1 << shift
    field = np.empty(tuple(-(-n // block) for n in grid.shape), np.uint8)
    _skip_field(grid, shift, field, np.empty(6, np.int64))
    return field


@jit_inline
def _clampi(value, lo, hi):
    return lo if value < lo else (hi if value > hi else value)


@jit_inline
def _next_boundary(cell, step, p, inv):
    """Ray parameter of the next cell face crossed along one axis (``inv`` = 1 / direction)."""
    if step == 0:
        return math.inf
    return ((cell + 1 if step > 0 else cell) - p) * inv


@jit_inline
def _slab(p, inv, step, lo, hi, t0, t1, entry, axis):
    """[t0, t1] clipped to lo <= p + t d <= hi on one axis (``inv`` = 1 / d), and the axis the
    ray enters through; t0 > t1 where nothing is left."""
    if step == 0:
        return (t0, t1, entry) if lo <= p <= hi else (math.inf, -math.inf, entry)
    a, b = (lo - p) * inv, (hi - p) * inv
    lo, hi = min(a, b), max(a, b)
    if lo > t0:
        t0, entry = lo, axis
    return t0, min(t1, hi), entry


@jit_inline
def _cast(cells, ny, nz, coarse, shift, box, px, py, pz, dx, dy, dz, t_start):
    """First non-vacuum cell on the ray p + t d (t >= 0): (t, element, normal code, cell).
    ``cells``: the grid's cells in order (x, then y, then z; ``ny`` x ``nz`` per x-slice), read
    at a flat index that follows the walk (a multiply-add per step less than 3-d indexing).

    ``box`` (lo x y z, hi x y z, in cells) holds every cell with matter: the ray is clipped to
    it. element 0: nothing hit. Normal code 0: the ray starts inside matter (t = 0).
    ``t_start``: the ray is known to cross only air before it, and its point there lies inside
    an air cell, off the cell's faces (0: nothing known; inf: the ray meets no matter).
    """
    lx0, ly0, lz0, hx0, hy0, hz0 = box[0], box[1], box[2], box[3], box[4], box[5]
    if hx0 <= lx0:
        return math.inf, 0, 0, 0, 0, 0  # no matter at all
    sx = 1 if dx > 0.0 else (-1 if dx < 0.0 else 0)
    sy = 1 if dy > 0.0 else (-1 if dy < 0.0 else 0)
    sz = 1 if dz > 0.0 else (-1 if dz < 0.0 else 0)
    # divisions once per ray: every crossing below is a multiplication
    ix = 1.0 / dx if sx != 0 else 0.0
    iy = 1.0 / dy if sy != 0 else 0.0
    iz = 1.0 / dz if sz != 0 else 0.0
    # clip to the box of matter, slab by slab: outside it there is only air
    t0, t1, entry = _slab(px, ix, sx, lx0, hx0, 0.0, math.inf, -1, 0)
    t0, t1, entry = _slab(py, iy, sy, ly0, hy0, t0, t1, entry, 1)
    t0, t1, entry = _slab(pz, iz, sz, lz0, hz0, t0, t1, entry, 2)
    if t0 > t1:
        return math.inf, 0, 0, 0, 0, 0
    if t_start > t0:
        if t_start > t1:
            return math.inf, 0, 0, 0, 0, 0  # it leaves the box in air
        t0, entry = t_start, -1  # an air cell: its entry face never counts
    t = t0
    i = _clampi(int(math.floor(px + t * dx)), lx0, hx0 - 1)
    j = _clampi(int(math.floor(py + t * dy)), ly0, hy0 - 1)
    k = _clampi(int(math.floor(pz + t * dz)), lz0, hz0 - 1)
    normal = 0
    if entry == 0:
        i, normal = (lx0 if sx > 0 else hx0 - 1), -sx
    elif entry == 1:
        j, normal = (ly0 if sy > 0 else hy0 - 1), -2 * sy
    elif entry == 2:
        k, normal = (lz0 if sz > 0 else hz0 - 1), -3 * sz
    tdx = abs(ix) if sx != 0 else math.inf
    tdy = abs(iy) if sy != 0 else math.inf
    tdz = abs(iz) if sz != 0 else math.inf
    block = 1 << shift
    fresh = True  # the face crossings below are to be computed from the current cell
    tmx = tmy = tmz = 0.0
    while True:
        bi, bj, bk = i >> shift, j >> shift, k >> shift
        reach = coarse[bi, bj, bk]
        if reach != 0:
            # a cube of empty blocks around this one: jump to the face where the ray leaves it
            r = reach - 1
            lx, ly, lz = (bi - r) * block, (bj - r) * block, (bk - r) * block
            hx, hy, hz = (bi + r + 1) * block, (bj + r + 1) * block, (bk + r + 1) * block
            # the cube's faces clipped to the box: a ray that leaves the box inside the cube
            # leaves it there (past a face outside the box it would be outside already)
            ex = min(hx, hx0) if sx > 0 else max(lx, lx0)
            ey = min(hy, hy0) if sy > 0 else max(ly, ly0)
            ez = min(hz, hz0) if sz > 0 else max(lz, lz0)
            ux = (ex - px) * ix if sx != 0 else math.inf
            uy = (ey - py) * iy if sy != 0 else math.inf
            uz = (ez - pz) * iz if sz != 0 else math.inf
            if ux <= uy and ux <= uz:
                t = ux
                i = ex if sx > 0 else ex - 1
                j = _clampi(int(math.floor(py + t * dy)), max(ly, ly0), min(hy, hy0) - 1)
                k = _clampi(int(math.floor(pz + t * dz)), max(lz, lz0), min(hz, hz0) - 1)
                normal = -sx
            elif uy <= uz:
                t = uy
                j = ey if sy > 0 else ey - 1
                i = _clampi(int(math.floor(px + t * dx)), max(lx, lx0), min(hx, hx0) - 1)
                k = _clampi(int(math.floor(pz + t * dz)), max(lz, lz0), min(hz, hz0) - 1)
                normal = -2 * sy
            else:
                t = uz
                k = ez if sz > 0 else ez - 1
                i = _clampi(int(math.floor(px + t * dx)), max(lx, lx0), min(hx, hx0) - 1)
                j = _clampi(int(math.floor(py + t * dy)), max(ly, ly0), min(hy, hy0) - 1)
                normal = -3 * sz
            if i < lx0 or i >= hx0 or j < ly0 or j >= hy0 or k < lz0 or k >= hz0:
                return math.inf, 0, 0, 0, 0, 0
            fresh = True
            continue
        # a block holding matter: walk its cells face by face until a hit or the ray leaves
        # the block or the box (the block's neighbour may be far from matter again: back to
        # the jumps)
        wlx, whx = max(bi << shift, lx0), min((bi + 1) << shift, hx0)
        wly, why = max(bj << shift, ly0), min((bj + 1) << shift, hy0)
        wlz, whz = max(bk << shift, lz0), min((bk + 1) << shift, hz0)
        if fresh:
            tmx = _next_boundary(i, sx, px, ix)
            tmy = _next_boundary(j, sy, py, iy)
            tmz = _next_boundary(k, sz, pz, iz)
            fresh = False
        n = (i * ny + j) * nz + k
        while True:
            e = cells[n]
            if e != 0:
                return t, e, normal, i, j, k
            if tmx <= tmy and tmx <= tmz:
                t, i, normal = tmx, i + sx, -sx
                n += sx * ny * nz
                tmx += tdx
                if i < wlx or i >= whx:
                    break
            elif tmy <= tmz:
                t, j, normal = tmy, j + sy, -2 * sy
                n += sy * nz
                tmy += tdy
                if j < wly or j >= why:
                    break
            else:
                t, k, normal = tmz, k + sz, -3 * sz
                n += sz
                tmz += tdz
                if k < wlz or k >= whz:
                    break
        if i < lx0 or i >= hx0 or j < ly0 or j >= hy0 or k < lz0 or k >= hz0:
            return math.inf, 0, 0, 0, 0, 0


@jit_inline
def _lit(cells, ny, nz, coarse, shift, box, shadows, i, j, k, normal, light) -> bool:
    """Whether the face ``normal`` of cell (i, j, k) sees the light: one shadow ray from the
    face's centre, remembered in ``shadows``. Of the two faces across an axis a at most one
    faces the light, so a byte per cell holds all: bit a: known, bit a + 3: lit."""
    a = abs(normal) - 1
    if (light[a] if normal > 0 else -light[a]) <= 0.0:
        return False  # facing away from the light: ambient either way, no ray needed
    known, lit_bit = np.uint8(1 << a), np.uint8(1 << (a + 3))
    word = shadows[i, j, k]
    if word & known:
        return (word & lit_bit) != 0
    s = 0.5 + SHADOW_OFFSET if normal > 0 else -0.5 - SHADOW_OFFSET
    hx = i + 0.5 + (s if a == 0 else 0.0)
    hy = j + 0.5 + (s if a == 1 else 0.0)
    hz = k + 0.5 + (s if a == 2 else 0.0)
    blocker = _cast(cells, ny, nz, coarse, shift, box, hx, hy, hz, light[0], light[1], light[2],
                    0.0)[1]
    lit = blocker == 0
    # another thread may set another face's bits of this cell at once: a lost update only
    # means that face is cast again, never a wrong answer
    shadows[i, j, k] = shadows[i, j, k] | known | (lit_bit if lit else np.uint8(0))
    return lit


#: Pixels per side of a tile whose rays are first marched through air together.
TILE = 8
#: How far (cells) a tile's frustum keeps inside the air it is known to be in.
TILE_MARGIN = 1e-3


@jit_inline
def _ahead(p, c, e, t, a, shift):
    """Along axis a, the block just ahead of the leading corner of the frustum p + t (c +- e)
    (a tuple, not a list: a helper allocates nothing, see core/jit.py)."""
    side = c[a] + e[a] if c[a] >= 0.0 else c[a] - e[a]
    q = p[a] + t * side + (2 * TILE_MARGIN if c[a] >= 0.0 else -2 * TILE_MARGIN)
    return int(math.floor(q)) >> shift


@jit_inline
def _frustum_span(box, p, c, e):
    """The parameters (ta, tb) between which the frustum p + t (c +- e) (t >= 0) overlaps the
    box of matter: before ta its cross-section is in air, after tb every ray of it has left the
    box. ta > tb: no ray meets the box (or the box is empty)."""
    if box[3] <= box[0]:
        return math.inf, -math.inf
    ta, tb = 0.0, math.inf
    for a in range(3):
        lo, hi = box[a], box[a + 3]
        up, down = c[a] + e[a], c[a] - e[a]  # slopes of the section's upper and lower side
        if up > 0.0:
            ta = max(ta, (lo - p[a]) / up)
        elif p[a] < lo:
            return math.inf, -math.inf
        elif up < 0.0:
            tb = min(tb, (lo - p[a]) / up)
        if down < 0.0:
            ta = max(ta, (hi - p[a]) / down)
        elif p[a] > hi:
            return math.inf, -math.inf
        elif down > 0.0:
            tb = min(tb, (hi - p[a]) / down)
    return ta, tb


@jit_inline
def _tile_start(coarse, shift, box, p, c, e):
    """A ray parameter up to which the frustum p + t (c +- e) (a box of directions: every ray
    of a tile lies in it) crosses only air: the frustum's cross-section, a box, marched through
    the cubes of empty blocks. inf: no ray of the tile meets the box of matter; 0: nothing
    known. A parameter returned is one the section was marched to: it then lies at least
    ``TILE_MARGIN`` inside air, so that a ray started there starts in an air cell."""
    ta, tb = _frustum_span(box, p, c, e)
    if ta > tb:
        return math.inf
    nx, ny, nz = coarse.shape
    block = 1 << shift
    t, safe = ta, 0.0
    for _ in range(64):
        # the block just ahead of the section's leading corner
        ref = (_ahead(p, c, e, t, 0, shift), _ahead(p, c, e, t, 1, shift),
               _ahead(p, c, e, t, 2, shift))
        if not (0 <= ref[0] < nx and 0 <= ref[1] < ny and 0 <= ref[2] < nz):
            return safe
        reach = coarse[ref[0], ref[1], ref[2]]
        if reach == 0:
            return safe
        r = reach - 1
        nxt = math.inf
        for a in range(3):
            low = (ref[a] - r) * block + TILE_MARGIN
            high = (ref[a] + r + 1) * block - TILE_MARGIN
            up, down = c[a] + e[a], c[a] - e[a]
            if p[a] + t * up > high or p[a] + t * down < low:
                return safe  # the section is not inside this cube of air
            if up > 0.0:
                nxt = min(nxt, (high - p[a]) / up)
            if down < 0.0:
                nxt = min(nxt, (low - p[a]) / down)
        if not nxt > t or nxt == math.inf:
            return safe
        t = safe = nxt
    return safe


@jit
def _summed_volume(grid, sums) -> None:
    """``sums[i, j, k]`` := the number of cells holding matter among the cells below (i, j, k)
    on every axis (a summed-volume table, (nx + 1) x (ny + 1) x (nz + 1)): any box's count
    is then eight reads (:func:`_box_empty`)."""
    nx, ny, nz = grid.shape
    sums[0] = 0
    for i in range(nx):
        sums[i + 1, 0] = 0
        for j in range(ny):
            sums[i + 1, j + 1, 0] = 0
            run = 0
            for k in range(nz):
                run += grid[i, j, k] != 0
                sums[i + 1, j + 1, k + 1] = run + sums[i + 1, j, k + 1]
        for j in range(1, ny + 1):  # the slices before: a plain, vectorising add
            for k in range(1, nz + 1):
                sums[i + 1, j, k] += sums[i, j, k]


@jit_inline
def _box_empty(sums, x0, y0, z0, x1, y1, z1) -> bool:
    """Whether the cells x0 .. x1 - 1, y0 .. y1 - 1, z0 .. z1 - 1 hold no matter."""
    return (sums[x1, y1, z1] - sums[x0, y1, z1] - sums[x1, y0, z1] - sums[x1, y1, z0]
            + sums[x0, y0, z1] + sums[x0, y1, z0] + sums[x1, y0, z0] - sums[x0, y0, z0]) == 0


@jit_inline
def _swept_empty(sums, p, c, e, t0, t1) -> bool:
    """Whether the frustum p + t (c +- e) crosses only air from t0 to t1 (0 <= t0 <= t1): the
    cells of the box that holds its cross-sections there, ``TILE_MARGIN`` wider, hold no matter
    (cells beyond the grid are air)."""
    lo0 = lo1 = lo2 = hi0 = hi1 = hi2 = 0
    for a in range(3):
        low = min(p[a] + t0 * (c[a] - e[a]), p[a] + t1 * (c[a] - e[a])) - TILE_MARGIN
        high = max(p[a] + t0 * (c[a] + e[a]), p[a] + t1 * (c[a] + e[a])) + TILE_MARGIN
        first = max(int(math.floor(low)), 0)
        end = min(int(math.floor(high)) + 1, sums.shape[a] - 1)
        if first >= end:
            return True  # wholly beside the grid on this axis
        if a == 0:
            lo0, hi0 = first, end
        elif a == 1:
            lo1, hi1 = first, end
        else:
            lo2, hi2 = first, end
    return _box_empty(sums, lo0, lo1, lo2, hi0, hi1, hi2)


@jit_inline
def _tile_start_cells(sums, box, p, c, e):
    """:func:`_tile_start` for a world with a summed-volume table: the frustum marched through
    air cell by cell rather than block by block, in steps that double while the air holds and
    halve where it does not (down to a quarter of a cell): near a camera on the ground (a
    task agent's, in a block with matter) it still goes on. inf: every ray of the tile leaves
    the box of matter in air."""
    ta, tb = _frustum_span(box, p, c, e)
    if ta > tb:
        return math.inf
    fastest = max(abs(c[0]) + e[0], abs(c[1]) + e[1], abs(c[2]) + e[2])
    if fastest == 0.0:
        return 0.0
    cell = 1.0 / fastest  # the parameter of one cell along the fastest side
    t, safe, step = ta, 0.0, cell
    for _ in range(64):
        if t > tb:
            return math.inf  # every ray has left the box, in air
        if _swept_empty(sums, p, c, e, t, t + step):
            t = safe = t + step
            step *= 2.0
        elif step > 0.25 * cell:
            step *= 0.5
        else:
            break
    return safe


@jit
def _render(flats, ny, nz, coarse, shift, boxes, sums, shadows, cams, rots, jobs, f, cx, cy,
            light, colors, table, background, rgbs, depths, labelss, counter) -> None:
    """The bands of tiles ``jobs[n]`` = (world b, band) of the worlds' frames (all arrays
    stacked on a first axis of B, one camera per world: ``cams[b]`` in cells, ``rots[b]`` world
    metres to cells), each taken from ``counter`` (:func:`run_shares`: on several threads at
    once). (One body, no helper per band: a helper is one more function to compile cold.)"""
    h, w = depths.shape[1], depths.shape[2]
    cells_known = sums.shape[1] > 1  # a summed-volume table per world, or none
    while True:
        job = take(counter)
        if job >= jobs.shape[0]:
            return
        b = jobs[job, 0]
        cells, field, box, cam, rot = flats[b], coarse[b], boxes[b], cams[b], rots[b]
        rgb, depth, labels, shadow = rgbs[b], depths[b], labelss[b], shadows[b]
        px, py, pz = cam[0], cam[1], cam[2]
        v0 = jobs[job, 1] * TILE
        v1 = min(v0 + TILE, h)
        for u0 in range(0, w, TILE):
            u1 = min(u0 + TILE, w)
            # the tile's directions: a centre and half-widths per world axis
            ocx, ocy = (0.5 * (u0 + u1 - 1) - cx) / f, (0.5 * (v0 + v1 - 1) - cy) / f
            hox, hoy = 0.5 * (u1 - 1 - u0) / f, 0.5 * (v1 - 1 - v0) / f
            centre = (rot[0, 0] * ocx + rot[0, 1] * ocy + rot[0, 2],
                      rot[1, 0] * ocx + rot[1, 1] * ocy + rot[1, 2],
                      rot[2, 0] * ocx + rot[2, 1] * ocy + rot[2, 2])
            half = (abs(rot[0, 0]) * hox + abs(rot[0, 1]) * hoy,
                    abs(rot[1, 0]) * hox + abs(rot[1, 1]) * hoy,
                    abs(rot[2, 0]) * hox + abs(rot[2, 1]) * hoy)
            if cells_known:
                t_start = _tile_start_cells(sums[b], box, cam, centre, half)
            else:
                t_start = _tile_start(field, shift, box, cam, centre, half)
            if t_start == math.inf:
                # no ray of the tile meets matter: what _cast gives each of them (nothing hit),
                # without the divisions and clipping it does to find that out (a camera on the
                # ground sees sky in half its tiles)
                for v in range(v0, v1):
                    for u in range(u0, u1):
                        labels[v, u] = 0
                        depth[v, u] = np.float32(np.inf)
                        shade_pixel(rgb, v, u, 0, 0, False, colors, table, background)
                continue
            for v in range(v0, v1):
                oy = (v - cy) / f
                for u in range(u0, u1):
                    ox = (u - cx) / f
                    # world direction (optical z = 1 metre), in cells per metre
                    dx = rot[0, 0] * ox + rot[0, 1] * oy + rot[0, 2]
                    dy = rot[1, 0] * ox + rot[1, 1] * oy + rot[1, 2]
                    dz = rot[2, 0] * ox + rot[2, 1] * oy + rot[2, 2]
                    t, e, normal, i, j, k = _cast(cells, ny, nz, field, shift, box, px, py, pz,
                                                  dx, dy, dz, t_start)
                    labels[v, u] = e
                    depth[v, u] = np.float32(t) if e != 0 else np.float32(np.inf)
                    lit = False
                    if e != 0 and normal != 0:
                        lit = _lit(cells, ny, nz, field, shift, box, shadow, i, j, k, normal,
                                   light)
                    shade_pixel(rgb, v, u, e, normal, lit, colors, table, background)


@jit_parallel
def _render_on_loop(flats, ny, nz, coarse, shift, boxes, sums, shadows, cams, rots, jobs, f, cx,
                    cy, light, colors, table, background, rgbs, depths, labelss, counter,
                    shares) -> None:
    """:func:`_render` on ``shares`` threads of numba's parallel loop: for a caller whose own
    step is a parallel loop (its threads spin a while after it, on the cores a pool thread of
    :func:`run_shares` would need). Compiled only where used: the loop costs seconds cold."""
    for _ in prange(shares):
        _render(flats, ny, nz, coarse, shift, boxes, sums, shadows, cams, rots, jobs, f, cx, cy,
                light, colors, table, background, rgbs, depths, labelss, counter)


#: At most this many changed cells of a small world are folded into its derived data where
#: they lie (:func:`_patch`: a body's step changes two to four); more are derived anew.
PATCH_MAX_CELLS = 32


@jit_inline
def _changed_cells(flat, copy, out) -> int:
    """The indices where ``flat`` and ``copy`` differ, in order, into ``out``; how many, or
    ``out.size + 1`` where there are more. Eight cells at a time while they agree."""
    cells = flat.size
    n = 0
    c = 0
    while c < cells:
        if c + 8 <= cells and load_word(flat, c) == load_word(copy, c):
            c += 8
            continue
        if flat[c] != copy[c]:
            if n == out.size:
                return n + 1
            out[n] = c
            n += 1
        c += 1
    return n


@jit_inline
def _block_empty(grid, bi, bj, bk, shift) -> bool:
    """Whether block (bi, bj, bk) of ``2**shift`` cells a side holds no matter."""
    nx, ny, nz = grid.shape
    for i in range(bi << shift, min((bi + 1) << shift, nx)):
        for j in range(bj << shift, min((bj + 1) << shift, ny)):
            for k in range(bk << shift, min((bk + 1) << shift, nz)):
                if grid[i, j, k] != 0:
                    return False
    return True


@jit_inline
def _plane_holds_matter(grid, axis, index) -> bool:
    """Whether the slice ``index`` across ``axis`` of ``grid`` holds matter."""
    nx, ny, nz = grid.shape
    for i in range(index if axis == 0 else 0, index + 1 if axis == 0 else nx):
        for j in range(index if axis == 1 else 0, index + 1 if axis == 1 else ny):
            for k in range(index if axis == 2 else 0, index + 1 if axis == 2 else nz):
                if grid[i, j, k] != 0:
                    return True
    return False


@jit_inline
def _fold_counts(sums, moves, count, acc) -> None:
    """Add to the summed-volume table ``sums`` the counts of the ``count`` cells ``moves[n]`` =
    (i, j, k, delta: +1 matter came, -1 it went), in the grid's order (x first). Slab by slab
    on x: each entry past a change gains its delta, so ``acc`` (the table's (y, z) plane,
    zero, and left zero) carries the plane of deltas that every slab from the last change on
    gains, only where it is not zero. A body's step changes cells whose deltas cancel there:
    it adds to a few hundred entries, not to the eighth of the table past each cell."""
    slabs, rows, columns = sums.shape
    if count == 0:
        return
    n = 0
    e0 = e1 = g0 = g1 = 0  # acc's entries that may not be zero: rows e0..e1-1, columns g0..g1-1
    a = moves[0, 0] + 1
    while a < slabs:
        if n < count and moves[n, 0] == a - 1:  # the changes of slab a - 1 into acc
            while n < count and moves[n, 0] == a - 1:
                j, k, delta = moves[n, 1], moves[n, 2], moves[n, 3]
                for e in range(j + 1, rows):
                    for g in range(k + 1, columns):
                        acc[e, g] += delta
                e0 = j + 1 if e1 == e0 else min(e0, j + 1)
                g0 = k + 1 if g1 == g0 else min(g0, k + 1)
                e1, g1 = rows, columns
                n += 1
            # the entries not zero, tightly: the deltas of a step mostly cancel
            t0, t1, u0, u1 = rows, 0, columns, 0
            for e in range(e0, e1):
                for g in range(g0, g1):
                    if acc[e, g] != 0:
                        t0, t1, u0, u1 = min(t0, e), max(t1, e + 1), min(u0, g), max(u1, g + 1)
            e0, e1, g0, g1 = (t0, t1, u0, u1) if t1 > t0 else (0, 0, 0, 0)
        if e1 == e0:  # nothing to add until the next change
            if n == count:
                return
            a = moves[n, 0] + 1
            continue
        for e in range(e0, e1):
            for g in range(g0, g1):
                sums[a, e, g] += acc[e, g]
        a += 1
    for e in range(e0, e1):
        for g in range(g0, g1):
            acc[e, g] = 0


@jit_inline
def _patch(grid, flat, copy, changed, count, shift, field, box, sums, moves, acc) -> bool:
    """Fold the ``count`` cells ``changed`` (indices where the grid, ``flat``, now differs from
    ``copy``, the grid the data were derived from) into the summed-volume table ``sums`` and
    into ``copy``, and where they can be, into the skip field ``field`` and the box of matter
    ``box``: all integers, the same as :func:`_summed_volume` and :func:`_skip_field` would
    derive anew (``moves`` and ``acc``: :func:`_fold_counts`' scratch). Returns whether the
    field and the box hold: not where a block empties (its distances grow) or a side of the
    box loses its last matter (the box shrinks), nor for a world that held no matter; the
    caller then derives those two anew."""
    nx, ny, nz = grid.shape
    holds = box[3] > box[0]
    for n in range(count):
        c = changed[n]
        if flat[c] != 0 or copy[c] == 0:
            continue  # a cell that fills grows the box and fills its block: folded in below
        i, j, k = c // (ny * nz), (c // nz) % ny, c % nz
        holds &= not _block_empty(grid, i >> shift, j >> shift, k >> shift, shift)
        for axis, at in ((0, i), (1, j), (2, k)):
            if holds and (at == box[axis] or at == box[axis + 3] - 1):
                holds = _plane_holds_matter(grid, axis, at)
    filled = False  # a block that held no matter holds some now
    m = 0
    for n in range(count):
        c = changed[n]
        delta = np.int32(flat[c] != 0) - np.int32(copy[c] != 0)
        copy[c] = flat[c]
        if delta == 0:
            continue
        i, j, k = c // (ny * nz), (c // nz) % ny, c % nz
        moves[m, 0], moves[m, 1], moves[m, 2], moves[m, 3] = i, j, k, delta
        m += 1
        if delta > 0 and holds:
            box[0], box[1], box[2] = min(box[0], i), min(box[1], j), min(box[2], k)
            box[3], box[4], box[5] = max(box[3], i + 1), max(box[4], j + 1), max(box[5], k + 1)
            block = (i >> shift, j >> shift, k >> shift)
            filled |= field[block] != 0
            field[block] = 0
    _fold_counts(sums, moves, m, acc)
    if filled:  # the distances only shrink: carried on from the field as it was
        _chessboard(field)
    return holds


#: What :func:`_prepare` is told about a world: its derived data hold (the caller knows the
#: grid is the one they were derived from), compare the grid with the copy kept, or derive anew.
KEEP, COMPARE, DERIVE = 0, 1, 2
#: What :func:`_fold` makes of a COMPARE whose grid changed in a few cells, for
#: :func:`_prepare`: the changes are folded in (FOLDED), or all but the skip field and the box,
#: which are to be derived anew (FOLDED_FIELD).
FOLDED, FOLDED_FIELD = 3, 4


@jit
def _fold(grids, flat, copies, coarse, shift, boxes, sums, check, known, first, stride) -> None:
    """Resolve each COMPARE of ``check`` where the data are held (``known[b]``), in place,
    for :func:`_prepare`: KEEP where the grid equals ``copies[b]``, the grid the data were
    derived from; FOLDED or FOLDED_FIELD where at most ``PATCH_MAX_CELLS`` cells changed,
    folded in (:func:`_patch`); else DERIVE. Worlds ``first``, ``first + stride``, ... only.
    A kernel of its own: only a renderer of small worlds compares and calls it, so one of
    large worlds on its own threads (the node's cameras, the library's) never compiles it;
    :func:`_prepare_on_loop` (a vector's) always does."""
    cells = flat.shape[1]
    spots = np.empty(PATCH_MAX_CELLS, np.int64)  # the cells found changed
    moves = np.empty((PATCH_MAX_CELLS, 4), np.int64)  # and _patch's scratch
    acc = np.zeros((sums.shape[2], sums.shape[3]), np.int32)
    for b in range(first, grids.shape[0], stride):
        if check[b] != COMPARE or not known[b]:
            continue
        diff = 0  # one pass, no early exit: it vectorises
        for n in range(cells):
            diff |= flat[b, n] ^ copies[b, n]
        if diff == 0:
            check[b] = KEEP
            continue
        # a few cells (a body's step) are folded in where they lie; more, derived anew
        count = _changed_cells(flat[b], copies[b], spots)
        if count > spots.size:
            check[b] = DERIVE
        elif _patch(grids[b], flat[b], copies[b], spots, count, shift, coarse[b], boxes[b],
                    sums[b], moves, acc):
            check[b] = FOLDED
        else:
            check[b] = FOLDED_FIELD


@jit
def _prepare(grids, flat, copies, coarse, shift, boxes, sums, shadows, check, changed, known,
             compare, cams, rots, seen_cams, seen_rots, fresh, todo, first, stride) -> None:
    """Bring each world's derived data (skip field, box of matter, summed-volume table where
    ``sums`` holds one per world, shadow bytes) up to date with its grid, as ``check[b]`` says
    (KEEP, DERIVE, or what :func:`_fold` made of a COMPARE, which runs first where there is
    ``compare``; a COMPARE left, without ``compare`` or where ``known[b]`` is false, nothing
    being held, is a DERIVE); ``copies[b]`` (with ``compare``) is the grid they were derived
    from, flat like ``flat[b]`` (the grid's cells in order; ``shadows`` are flat too).
    ``changed[b]``: they changed. ``todo[b]``:
    the frame is to be drawn, because of ``fresh``, a change or a camera (``cams[b]``,
    ``rots[b]``) other than the one seen last (``seen_cams[b]``, ``seen_rots[b]``, then set to
    it). Worlds ``first``, ``first + stride``, ... only (:func:`_prepare_on_loop`'s shares).
    One serial function of plain loops: for a small world this takes microseconds (the few
    NumPy calls it replaces cost as much), and every helper would add to the renderer's cold
    compile."""
    cells = flat.shape[1]
    for b in range(first, grids.shape[0], stride):
        how = check[b]
        if how == COMPARE or not known[b]:
            how = DERIVE
        known[b] = True
        derive = how == DERIVE
        changed[b] = derive or how == FOLDED or how == FOLDED_FIELD
        moved = False
        for a in range(3):
            moved |= seen_cams[b, a] != cams[b, a]
            seen_cams[b, a] = cams[b, a]
            for c in range(3):
                moved |= seen_rots[b, a, c] != rots[b, a, c]
                seen_rots[b, a, c] = rots[b, a, c]
        todo[b] = fresh or changed[b] or moved
        if not changed[b]:
            continue
        if derive and compare:
            for n in range(cells):  # the grid they now come from, for the next COMPARE
                copies[b, n] = flat[b, n]
        for n in range(shadows.shape[1]):
            shadows[b, n] = 0
        if how != FOLDED:
            _skip_field(grids[b], shift, coarse[b], boxes[b])
        if derive and sums.shape[1] > 1:
            _summed_volume(grids[b], sums[b])


@jit_parallel
def _prepare_on_loop(grids, flat, copies, coarse, shift, boxes, sums, shadows, check, changed,
                     known, compare, cams, rots, seen_cams, seen_rots, fresh, todo,
                     shares) -> None:
    """:func:`_fold` (for ``compare``) and :func:`_prepare` on ``shares`` threads of numba's
    parallel loop, each world on one (the loop of :func:`_render_on_loop`'s callers: a
    vector's worlds)."""
    for share in prange(shares):
        if compare:
            _fold(grids, flat, copies, coarse, shift, boxes, sums, check, known, share, shares)
        _prepare(grids, flat, copies, coarse, shift, boxes, sums, shadows, check, changed,
                 known, compare, cams, rots, seen_cams, seen_rots, fresh, todo, share, shares)


def spread_rows(h: int) -> np.ndarray:
    """The rows 0 .. h - 1 (of pixels or of tiles) in bit-reversed order: any run of
    consecutive entries samples the whole image evenly, so that every share of rows a thread
    takes mixes sky (cheap) with ground (dear)."""
    bits = max(1, (h - 1).bit_length())
    codes = np.arange(1 << bits)
    reversed_ = np.zeros_like(codes)
    for b in range(bits):
        reversed_ |= ((codes >> b) & 1) << (bits - 1 - b)
    return reversed_[reversed_ < h].astype(np.int64)


#: Worlds of at most this many cells keep a copy of the grid their derived data came from, so
#: that a grid that did not change is seen without a version (a task world changes version
#: every step, often not its content); comparing costs about a cell's worth of a frame.
COMPARE_MAX_CELLS = 1 << 18


class BatchRenderer:
    """The frames of B worlds of one shape, one camera each, in one call (parallel over the
    worlds' bands of tiles). Keeps, per world, what a frame derives from the grid (skip field,
    box of matter, shadow bytes) and, for small worlds, a summed-volume table (4 bytes a
    cell, more than the grid, its copy and the shadow bytes together), a copy of the grid and
    the last frame: a world whose grid did not change keeps its derived data, and one whose
    camera did not move either gives its last frame again. Frame b equals :class:`TraversalRenderer`'s of world b,
    bit for bit. Like the renderers, for one thread.

    ``parallel_loop``: share a frame's work (and, for several worlds, bringing their derived
    data up to date, a world to a thread) out on numba's parallel loop instead of a pool of
    threads (:mod:`~cellworld_ros.core.shares`), for a caller that steps its worlds with one
    (the batch's step): the loop's threads spin for a while after each loop, and a pool
    thread then finds no free core."""

    name = "traversal"

    def __init__(self, parallel_loop: bool = False) -> None:
        self.parallel_loop = parallel_loop
        self._table = shade_table()
        self._rows = np.zeros(0, np.int64)
        self._last_jobs: tuple[tuple[bytes, int], np.ndarray] | None = None
        self._shape: tuple[int, ...] | None = None  # (B, nx, ny, nz) of the data held

    def _allocate(self, shape: tuple[int, ...]) -> None:
        count, cells = shape[0], shape[1:]
        block = 1 << COARSE_SHIFT
        self._compare = int(np.prod(cells)) <= COMPARE_MAX_CELLS
        self._copies = np.zeros((count, int(np.prod(cells)) if self._compare else 1), np.uint8)
        self._coarse = np.zeros((count, *(-(-n // block) for n in cells)), np.uint8)
        self._boxes = np.zeros((count, 6), np.int64)
        # small worlds: a summed-volume table each, for the tiles' march through air
        self._sums = np.zeros((count, *((n + 1 for n in cells) if self._compare else (1, 1, 1))),
                              np.int32)
        self._shadows = np.zeros(shape, np.uint8)
        self._flat_shadows = self._shadows.reshape(count, -1)  # as _prepare takes them
        self._changed = np.zeros(count, np.bool_)
        self._known = np.zeros(count, np.bool_)  # derived data (and a copy) are held
        self._todo = np.zeros(count, np.bool_)  # the frames to draw
        self._checks = np.zeros(count, np.int8)  # _prepare's check, as _fold resolves it
        self._only_world, self._no_world = np.zeros(1, np.int64), np.zeros(0, np.int64)
        self._frames = None  # (rgb, depth, labels) of the last frames, where kept
        self._seen = None  # what they were rendered with: intrinsics, colours
        self._seen_cams = np.zeros((count, 3))  # and from: each world's camera, in cells
        self._seen_rots = np.zeros((count, 3, 3))
        self._shape = shape

    def _jobs(self, worlds: np.ndarray, bands: int) -> np.ndarray:
        """(world, band) of every band of ``worlds`` to draw, world after world, each world's
        bands in bit-reversed order (the threads' equal shares hold equal work, whichever
        worlds kept their frames); the last list is kept (one camera draws the same list)."""
        key = (worlds.tobytes(), bands)
        if self._last_jobs is None or self._last_jobs[0] != key:
            if self._rows.size != bands:
                self._rows = spread_rows(bands)
            order = self._rows
            # by broadcasting (np.tile and np.stack took a vector's step 36 us, its worlds to
            # draw changing from step to step)
            jobs = np.empty((worlds.size, order.size, 2), np.int64)
            jobs[:, :, 0] = worlds[:, None]
            jobs[:, :, 1] = order
            self._last_jobs = (key, jobs.reshape(-1, 2))
        return self._last_jobs[1]

    def render(self, grids: np.ndarray, positions: np.ndarray, rotations: np.ndarray,
               intrinsics: Intrinsics, origin, voxel_size: float, colors: np.ndarray,
               rgb: np.ndarray | None = None, depth: np.ndarray | None = None,
               labels: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rgb (B, H, W, 3) uint8, depth (B, H, W) float32, labels (B, H, W) uint8) of the
        worlds ``grids`` (B, nx, ny, nz), seen from ``positions`` (B, 3, metres) with
        ``rotations`` (B, 3, 3: the optical axes' world directions as columns). Output arrays
        given are written in place."""
        grids = np.asarray(grids)
        _check_cameras(grids, positions, rotations, "positions")
        cams, rots = cameras_in_cells(positions, rotations, origin, voxel_size)
        return self._render_cells(grids, cams, rots, None, intrinsics, colors, rgb, depth,
                                  labels)

    def render_cells(self, grids: np.ndarray, cams: np.ndarray, rots: np.ndarray,
                     intrinsics: Intrinsics, colors: np.ndarray, rgb: np.ndarray | None = None,
                     depth: np.ndarray | None = None, labels: np.ndarray | None = None,
                     want: tuple[bool, bool, bool] = (True, True, True)
                     ) -> tuple[np.ndarray | None, ...]:
        """:meth:`render` with the cameras already in cells (:func:`cameras_in_cells`: a
        caller whose cameras stay put keeps them; C-contiguous float64, as the kernels read
        them); ``want``: which of (rgb, depth, labels) to give (None for the others: no copy of
        a frame not used)."""
        _check_cameras(grids, cams, rots, "cams", np.float64)
        return self._render_cells(grids, cams, rots, None, intrinsics, colors, rgb, depth,
                                  labels, want)

    def _render_cells(self, grids, cams, rots, check, intrinsics, colors, rgb=None, depth=None,
                      labels=None, want=(True, True, True)):
        """:meth:`render_cells` unchecked, ``check[b]`` as :func:`_prepare` takes it (COMPARE
        where the data are not held becomes DERIVE; None: COMPARE for every world)."""
        count = grids.shape[0]
        if self._shape != grids.shape:
            self._allocate(grids.shape)
        # what _fold resolves a COMPARE to is written into the renderer's own copy
        checks = self._checks
        checks[:] = COMPARE if check is None else check
        k = intrinsics
        # the last frames are kept (small worlds): a world whose grid and camera did not
        # change keeps its own, unless the frame's size or the colours changed (the colours
        # as given compared as bytes, and their float32 copy kept: converting them and
        # np.array_equal each cost a microsecond or more a frame)
        colors = np.asarray(colors)
        given = (colors.dtype, colors.shape, colors.tobytes())
        seen = self._seen
        fresh = seen is None or not ((seen[0] is k or seen[0] == k) and seen[1] == given)
        if fresh:
            self._seen = (k, given, np.ascontiguousarray(colors, np.float32).copy())
            if self._compare:
                self._frames = (np.empty((count, k.height, k.width, 3), np.uint8),
                                np.empty((count, k.height, k.width), np.float32),
                                np.empty((count, k.height, k.width), np.uint8))
        colors = self._seen[2]
        fresh = fresh or not self._compare
        todo = self._todo
        flat = grids.reshape(count, -1)  # a view of a C-contiguous grid
        args = (grids, flat, self._copies, self._coarse, COARSE_SHIFT, self._boxes, self._sums,
                self._flat_shadows, checks, self._changed, self._known,
                self._compare, cams, rots, self._seen_cams, self._seen_rots, fresh, todo)
        # on numba's thread count of the calling thread, as a parallel kernel would be
        available = threads()
        if self.parallel_loop and min(available, count) > 1:
            _prepare_on_loop(*args, min(available, count))
        else:
            if self._compare:
                _fold(grids, flat, self._copies, self._coarse, COARSE_SHIFT, self._boxes,
                      self._sums, checks, self._known, 0, 1)
            _prepare(*args, 0, 1)
        if self._compare:
            out = self._frames
        else:
            out = (_or_new(rgb, (count, k.height, k.width, 3), np.uint8),
                   _or_new(depth, (count, k.height, k.width), np.float32),
                   _or_new(labels, (count, k.height, k.width), np.uint8))
        if count == 1:  # its index without a NumPy call
            worlds = self._only_world if todo[0] else self._no_world
        else:
            worlds = np.flatnonzero(todo)
        if worlds.size:
            jobs = self._jobs(worlds, -(-k.height // TILE))
            shares = min(available, jobs.shape[0])
            args = (flat, grids.shape[2], grids.shape[3], self._coarse, COARSE_SHIFT,
                    self._boxes, self._sums, self._shadows, cams, rots, jobs, k.f, k.cx, k.cy,
                    LIGHT, colors, self._table, BACKGROUND, *out, new_counter())
            if self.parallel_loop and shares > 1:
                _render_on_loop(*args, shares)
            else:
                run_shares(_render, shares, *args)
        if not self._compare:
            return out
        # the kept frames stay the renderer's: the caller gets its own copy
        given = (rgb, depth, labels)
        return tuple(_or_new(mine if g is None else g, mine.shape, mine.dtype, copy_of=mine)
                     if wanted else None for g, mine, wanted in zip(given, out, want))


def _check_cameras(grids, positions, rotations, name: str, dtype=None) -> None:
    """ValueError unless ``grids`` is (B, nx, ny, nz) uint8 and ``positions`` and
    ``rotations`` are one camera per world ((B, 3), (B, 3, 3); C-contiguous ``dtype`` where
    given: arrays the kernels read as they are)."""
    if not isinstance(grids, np.ndarray) or grids.ndim != 4 or grids.dtype != np.uint8:
        msg = f"grids must be a (B, nx, ny, nz) uint8 array, got {np.asarray(grids).dtype} " \
              f"{np.shape(grids)}"
        raise ValueError(msg)
    count = grids.shape[0]
    shapes = (np.shape(positions), np.shape(rotations))
    typed = dtype is None or all(isinstance(a, np.ndarray) and a.dtype == dtype
                                 and a.flags.c_contiguous for a in (positions, rotations))
    if shapes != ((count, 3), (count, 3, 3)) or not typed:
        msg = (f"need one camera per world ({count}): {name} (B, 3) and rotations (B, 3, 3)"
               f"{'' if dtype is None else f' {np.dtype(dtype)}, C-contiguous'}, got "
               f"{shapes[0]} and {shapes[1]}")
        raise ValueError(msg)


def cameras_in_cells(positions: np.ndarray, rotations: np.ndarray, origin, voxel_size: float
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Cameras at ``positions`` (B, 3, metres) with ``rotations`` (B, 3, 3) in the grid's
    cells: the positions from the grid's corner ``origin``, both scaled by ``voxel_size``."""
    voxel = float(voxel_size)
    cams = (np.asarray(positions, np.float64) - np.asarray(origin, np.float64)) / voxel
    return cams, np.asarray(rotations, np.float64) / voxel  # world metres -> cells


def _or_new(array, shape, dtype, copy_of=None) -> np.ndarray:
    """``array`` (checked: C-contiguous, of ``shape`` and ``dtype``) or a new one; filled
    from ``copy_of`` when given (a new copy where ``array`` is ``copy_of`` itself)."""
    if array is None or array is copy_of:
        return np.empty(shape, dtype) if copy_of is None else copy_of.copy()
    if array.shape != shape or array.dtype != dtype or not array.flags.c_contiguous:
        msg = (f"an output array must be C-contiguous {np.dtype(dtype)} of shape {shape}, got "
               f"{array.dtype} {array.shape}")
        raise ValueError(msg)
    if copy_of is not None:
        np.copyto(array, copy_of)
    return array


class TraversalRenderer:
    """Voxel traversal on the grid; keeps what it derived from the last world version seen
    (a :class:`BatchRenderer` of one world)."""

    name = "traversal"

    def __init__(self) -> None:
        self._batch = BatchRenderer()
        self._version: object = None
        self._cameras: dict = {}  # (pose, origin, voxel) -> the camera in cells

    def _in_cells(self, pose, origin, voxel_size) -> tuple[np.ndarray, np.ndarray]:
        key = (pose, tuple(float(v) for v in origin), float(voxel_size))
        made = self._cameras.get(key)
        if made is None:
            if len(self._cameras) >= 256:  # a moving camera: keep the recent ones only
                self._cameras.clear()
            made = self._cameras[key] = cameras_in_cells(
                np.asarray(pose.position, np.float64)[None], pose.rotation()[None], origin,
                voxel_size)
        return made

    def render(self, scene: VoxelScene, camera: Camera) -> Frame:
        key = (scene.version, scene.grid.shape)
        # the same version means the same grid; else the batch compares (small grids) or
        # derives anew
        check = np.array([KEEP if scene.version is not None and key == self._version
                          else COMPARE], np.int8)
        self._version = key
        cams, rots = self._in_cells(camera.pose, scene.origin, scene.voxel_size)
        rgb, depth, labels = self._batch._render_cells(scene.grid[None], cams, rots, check,
                                                       camera.intrinsics, scene.colors)
        return Frame(rgb[0], depth[0], labels[0])

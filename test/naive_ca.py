"""A slow, plainly written reference of rules.md, used only by the tests as an oracle.

It shares no code with the kernel: it reads the element table's plain fields (state, density,
rules, reactions), not the compiled arrays, and walks every block in Python. The random bits are
the same counter-based generator (SplitMix64), written again with Python integers.
"""

from __future__ import annotations

import numpy as np

MASK = (1 << 64) - 1
GAMMA = 0x9E3779B97F4A7C15
DOMAIN_BLOCK = 0x426C6F636B
DOMAIN_PARTITION = 0x5061727469
WALL = "wall"


def mix64(z: int) -> int:
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
    return z ^ (z >> 31)


def bits(seed: int, step: int, domain: int, a: int, b: int, c: int) -> int:
    key = mix64(mix64(seed ^ domain) ^ step)
    counter = a | (b << 21) | (c << 42)
    return mix64((key + counter * GAMMA) & MASK)


def next_offsets(seed, step, offsets):
    """x and y flip unless their 3 low bits are zero (1/8); z alternates."""
    new = []
    for axis in (0, 1):
        keep = bits(seed, step, DOMAIN_PARTITION, axis, 0, 0) & 7 == 0
        new.append(offsets[axis] if keep else 1 - offsets[axis])
    return (new[0], new[1], step % 2)


def permutation(p: int) -> list[int]:
    """Permutation p of (0, 1, 2): first item p // 2, then the other two, swapped if p is odd."""
    first = p // 2
    rest = [(first + 1) % 3, (first + 2) % 3]
    if p % 2:
        rest.reverse()
    return [first, *rest]


class Reference:
    def __init__(self, table):
        self.elements = {e.id: e for e in table.elements}
        self.reactions = {}
        by_name = {e.name: e.id for e in table.elements}
        for index, r in enumerate(table.reactions):
            a, b = (by_name[n] for n in r.reactants)
            c, d = (by_name[n] for n in r.products)
            self.reactions[(b, a)] = (d, c, index)
            self.reactions[(a, b)] = (c, d, index)  # for a + a, the moving cell becomes c
        self.reaction_count = len(table.reactions)

    def outcome(self, mover, target):
        """'move', ('react', c, d, index), 'swap' or None, in the order rules.md tries them."""
        if target == WALL:
            return None
        if target == 0:
            return "move"
        if (mover, target) in self.reactions:
            return ("react", *self.reactions[(mover, target)])
        t = self.elements[target]
        if t.state != "solid" and self.elements[mover].density > t.density:
            return "swap"
        return None

    def candidates(self, rule, local, perms, scatter):
        x, y, z = local
        flip = lambda dx, dy, dz: (x ^ dx, y ^ dy, z ^ dz)  # noqa: E731
        if rule == "gravity":
            return [flip(0, 0, 1)] if z == 1 else []
        if rule == "slide":
            across = [(1, 0), (0, 1), (1, 1)]
            return [flip(*across[m], 1) for m in permutation(perms[0])] if z == 1 else []
        if rule == "flow":
            across = [(1, 0), (0, 1), (1, 1)]
            return [flip(*across[m], 0) for m in permutation(perms[1])]
        # unbound: scatter's cell if the block scatters, the opposite corner, then the two-axis
        # flips, then the one-axis flips
        two = [(1, 1, 0), (1, 0, 1), (0, 1, 1)]
        one = [(1, 0, 0), (0, 1, 0), (0, 0, 1)]
        first = [flip(*scatter)] if scatter else []
        return (first + [flip(1, 1, 1)] + [flip(*two[m]) for m in permutation(perms[2])]
                + [flip(*one[m]) for m in permutation(perms[3])])

    def step(self, grid: np.ndarray, seed: int, step: int, offsets) -> tuple[np.ndarray, list]:
        """One step; returns the new grid and the reaction firing counts."""
        grid = grid.copy()
        shape = grid.shape
        fired = [0] * max(self.reaction_count, 1)
        ox, oy, oz = offsets
        nb = [(n + o + 1) // 2 for n, o in zip(shape, offsets)]
        for bx in range(nb[0]):
            for by in range(nb[1]):
                for bz in range(nb[2]):
                    base = (2 * bx - ox, 2 * by - oy, 2 * bz - oz)
                    r = bits(seed, step, DOMAIN_BLOCK, bx, by, bz) >> 1
                    self._block(grid, shape, base, r, fired)
        return grid, fired

    def _block(self, grid, shape, base, r, fired):
        cells = {}
        for lz in (0, 1):
            for ly in (0, 1):
                for lx in (0, 1):
                    p = (base[0] + lx, base[1] + ly, base[2] + lz)
                    inside = all(0 <= p[a] < shape[a] for a in range(3))
                    cells[(lx, ly, lz)] = int(grid[p]) if inside else WALL
        code = (r >> 8) % 1296
        perms = [code % 6, code // 6 % 6, code // 36 % 6, code // 216]
        # scatter: one block in eight (bits 48-50 of r zero); the cell it offers is the flip
        # 1..7 given by the next 12 bits modulo 7 (x in bit 0, y in bit 1, z in bit 2)
        scatter = None
        if (r >> 48) % 8 == 0:
            flip = 1 + (r >> 51) % 4096 % 7
            scatter = (flip & 1, flip >> 1 & 1, flip >> 2)
        square = [(0, 0), (1, 0), (1, 1), (0, 1)]  # round the square
        used = set()
        for layer, shift in ((1, 0), (0, 3)):
            start = (r >> shift) & 3
            backwards = (r >> (shift + 2)) & 1
            for k in range(4):
                lx, ly = square[(start - k if backwards else start + k) % 4]
                mover = (lx, ly, layer)
                if mover in used or cells[mover] in (0, WALL):
                    continue
                self._turn(cells, mover, used, perms, scatter, fired)
        for (lx, ly, lz), value in cells.items():
            p = (base[0] + lx, base[1] + ly, base[2] + lz)
            if value != WALL:
                grid[p] = value

    def _turn(self, cells, mover, used, perms, scatter, fired):
        a = cells[mover]
        for rule in self.elements[a].rules:
            for target in self.candidates(rule, mover, perms, scatter):
                if target in used:
                    continue
                result = self.outcome(a, cells[target])
                if result is None:
                    continue
                if result in ("move", "swap"):
                    cells[mover], cells[target] = cells[target], a
                else:
                    _, c, d, index = result
                    cells[mover], cells[target] = c, d
                    fired[index] += 1
                used.update((mover, target))
                return

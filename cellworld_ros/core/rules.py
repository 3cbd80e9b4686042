"""The rules of the automaton as one table (docs/rules.md), and every constant derived from it.

A block's eight cells have local index ``lx + 2*ly + 4*lz``, so every cell a voxel can reach in
its block is its own index XOR a mask: bit ``X`` flips x, ``Y`` flips y, ``Z`` flips z. A rule is
a list of such masks, in tiers; the cells of a tier of three are tried in an order drawn per
block (one base-6 digit of the block's random bits per tier), so that no direction is favoured.

Everything the element table and the kernel need about rules (rule codes, candidate orders,
outcome codes, the random bit layout, the partition bits) is defined here, once.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

X, Y, Z = 1, 2, 4


class Rule(NamedTuple):
    name: str
    #: its code in the kernel's chain table (0 ends a chain)
    code: int
    #: its cells lie one layer down: only a top-layer voxel has them inside its block
    top_only: bool
    #: candidate cells as XOR masks, tier by tier; a tier of three is ordered at random
    tiers: tuple[tuple[int, ...], ...]
    #: in a scattering block it first tries one other cell (see SCATTER_SHIFT)
    scatters: bool = False


RULES = (
    # Gravity: fall straight down.
    Rule("gravity", 1, True, ((Z,),)),
    # Slide: down a slope, diagonally: one lower and one across on x, on y, or on both.
    Rule("slide", 2, True, ((Z | X, Z | Y, Z | X | Y),)),
    # Flow: spread sideways on the same level (what levels a liquid's surface).
    Rule("flow", 3, False, ((X, Y, X | Y),)),
    # Unbound (gas): fly on through the opposite corner, which the moving partition turns into a
    # straight run; if that is blocked, fulfil two of the three axes, then one: the axes that
    # could not be fulfilled bounce. Scatter (below) now and then tries another cell first.
    Rule("unbound", 4, False, ((X | Y | Z,), (X | Y, X | Z, Y | Z), (X, Y, Z)), scatters=True),
)
BY_NAME = {rule.name: rule for rule in RULES}
#: Most rules one element's chain may hold.
MAX_RULES = len(RULES)
#: Rule codes by name (the element table stores chains as these).
RULE_CODES = {rule.name: rule.code for rule in RULES}
#: Bits of ``rule_flags()``.
TOP_ONLY, SCATTERS = 1, 2


def rule_flags() -> np.ndarray:
    """Per rule code: TOP_ONLY and SCATTERS."""
    flags = np.zeros(MAX_RULES + 1, dtype=np.uint8)
    for rule in RULES:
        flags[rule.code] = TOP_ONLY * rule.top_only | SCATTERS * rule.scatters
    flags.setflags(write=False)
    return flags


def reach(rule: Rule) -> int:
    """The masks a rule can try, as a bit set (bit m: mask m)."""
    bits = 0
    for tier in rule.tiers:
        for mask in tier:
            bits |= 1 << mask
    return bits

# -- a mover meeting a target -----------------------------------------------------------------

#: Outcomes of a mover meeting a candidate target.
NOTHING, MOVE, REACT, SWAP = 0, 1, 2, 3


def outcome(mover_density: float, target_id: int | None, target_solid: bool,
            target_density: float, reacts: bool) -> int:
    """What a voxel does to a candidate cell; ``target_id`` None is a wall (outside the box).

    Tried in this order: move into vacuum; react, if the pair has a reaction; displace (swap
    with) a target that is not solid and is lighter. Reaction comes first, so water falling
    onto steam condenses it rather than sinking through it."""
    if target_id is None:
        return NOTHING
    if target_id == 0:
        return MOVE
    if reacts:
        return REACT
    if not target_solid and mover_density > target_density:
        return SWAP
    return NOTHING

# -- the random bits of a block ---------------------------------------------------------------
# ``r`` is a block's 64 generator bits shifted right once (63 bits, a non-negative int64).

#: Turn order: a layer's start on the square is ``(r >> shift) & 3``, backwards if the next bit
#: is set; the top layer reads shift 0, the bottom one shift 3.
TURN_SHIFT_TOP, TURN_SHIFT_BOTTOM = 0, 3
#: Candidate order: ``(r >> PERM_SHIFT) % PERM_CODES`` holds one base-6 digit per random tier.
PERM_SHIFT = 8
#: Scatter: a block scatters when ``(r >> SCATTER_SHIFT) & 7`` is 0 (1/8); it offers the cell
#: ``c ^ (1 + ((r >> SCATTER_SHIFT + 3) & 0xFFF) % 7)``.
SCATTER_SHIFT = 48


def permutation(p: int) -> tuple[int, int, int]:
    """Order ``p`` (0..5) of three items: item ``p // 2`` first, then the other two in cyclic
    order after it, swapped when ``p`` is odd."""
    first = p // 2
    rest = [(first + 1) % 3, (first + 2) % 3]
    if p % 2:
        rest.reverse()
    return (first, *rest)


def _random_tiers() -> list[tuple[int, int]]:
    """(rule index, tier index) of every tier of three, in table order: tier n reads digit n."""
    return [(i, k) for i, rule in enumerate(RULES) for k, tier in enumerate(rule.tiers)
            if len(tier) == 3]


#: Codes of candidate orders: one base-6 digit per random tier (1296 with the table above).
PERM_CODES = 6 ** len(_random_tiers())
#: Most candidates one rule has.
MAX_CANDIDATES = max(sum(len(t) for t in rule.tiers) for rule in RULES)


def candidate_orders() -> tuple[np.ndarray, np.ndarray]:
    """The candidate masks of every rule under every order code, and each rule's count.

    ``orders[code, perm, k]`` is the k-th mask rule ``code`` tries when the block's order code
    is ``perm``; ``counts[code]`` how many it has (row 0, the end of a chain, is empty)."""
    digit = {place: n for n, place in enumerate(_random_tiers())}
    orders = np.zeros((MAX_RULES + 1, PERM_CODES, MAX_CANDIDATES), dtype=np.uint8)
    counts = np.zeros(MAX_RULES + 1, dtype=np.int64)
    for i, rule in enumerate(RULES):
        counts[rule.code] = sum(len(t) for t in rule.tiers)
        for perm in range(PERM_CODES):
            masks: list[int] = []
            for k, tier in enumerate(rule.tiers):
                if (i, k) in digit:
                    order = permutation(perm // 6 ** digit[(i, k)] % 6)
                    tier = tuple(tier[m] for m in order)
                masks += tier
            orders[rule.code, perm, :len(masks)] = masks
    orders.setflags(write=False)
    counts.setflags(write=False)
    return orders, counts

# -- the partition and the settled-tile cache ---------------------------------------------------


def partition_bit(offsets: tuple[int, int, int]) -> int:
    """The bit of the partition (ox, oy, oz) among the eight, in a tile's settled mask."""
    ox, oy, oz = offsets
    return 1 << (ox + 2 * oy + 4 * oz)


#: Cells per tile edge of the settled-tile cache (even, so a tile holds whole blocks).
TILE = 8

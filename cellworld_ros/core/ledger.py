"""The conservation ledger: every cell of every element accounted for.

Per element id: ``initial + spawned - removed + produced - consumed == current``, where produced
and consumed are the reactions' exact terms and ``current`` is what the grid holds plus what the
agents carry (digging moves matter from the grid into an agent's inventory, not off the ledger).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kernels.summary import COUNT_CHUNK, book_reactions, count_ids, count_ids_serial

FIELDS = ("initial", "spawned", "removed", "produced", "consumed")


@dataclass
class Ledger:
    initial: np.ndarray
    spawned: np.ndarray
    removed: np.ndarray
    produced: np.ndarray
    consumed: np.ndarray

    @classmethod
    def opened_on(cls, grid: np.ndarray, size: int) -> Ledger:
        """A fresh ledger whose initial counts are those of ``grid``."""
        zeros = np.zeros(size, dtype=np.int64)
        return cls(count_elements(grid, size), zeros.copy(), zeros.copy(), zeros.copy(),
                   zeros.copy())

    def copy(self) -> Ledger:
        return Ledger(*(getattr(self, f).copy() for f in FIELDS))

    def expected(self) -> np.ndarray:
        return self.initial + self.spawned - self.removed + self.produced - self.consumed

    def record_reactions(self, counts: np.ndarray, consumes: np.ndarray,
                         produces: np.ndarray) -> None:
        """Book a step's reactions: ``counts[g, r]`` firings of reaction r (by the kernel's
        group g, summed here; a 1-d ``counts`` is one group's), each turning the cells
        ``consumes[r]`` (per id) into ``produces[r]``."""
        counts = np.atleast_2d(counts)
        if counts.shape[1] < consumes.shape[0] or consumes.shape != produces.shape:
            msg = (f"reaction counts of shape {counts.shape} do not cover the "
                   f"{consumes.shape[0]} reactions of consumes {consumes.shape} and produces "
                   f"{produces.shape}")
            raise ValueError(msg)
        book_reactions(counts, consumes, produces, self.consumed, self.produced)

    def record_edit(self, before: np.ndarray, after: np.ndarray) -> None:
        """Book the cells an edit changed: ``before[i]`` became ``after[i]`` (vacuum ignored)."""
        size = self.initial.size
        self.removed += np.bincount(before[before != 0], minlength=size)[:size]
        self.spawned += np.bincount(after[after != 0], minlength=size)[:size]

    def record_fill(self, element: int, cells: int) -> None:
        """Book ``cells`` vacuum cells that became ``element``: :meth:`record_edit` of a box
        known to have been all vacuum, without its two counts (a body added on a reset)."""
        if element != 0:
            self.spawned[element] += cells

    def balanced(self, grid: np.ndarray, carried: np.ndarray | None = None) -> bool:
        """Whether the ledger matches the grid plus what agents carry (per id), element by
        element (vacuum excluded)."""
        return self.matches(count_elements(grid, self.initial.size), carried)

    def matches(self, current: np.ndarray, carried: np.ndarray | None = None) -> bool:
        """Whether the ledger matches ``current`` (the grid's counts by id) plus ``carried``
        (the agents' inventories by id); vacuum excluded."""
        if carried is not None:
            current = current + carried
        return bool(np.array_equal(current[1:], self.expected()[1:]))

    def as_dict(self, names: dict[int, str], grid: np.ndarray | None = None,
                current: np.ndarray | None = None, carried: np.ndarray | None = None) -> dict:
        """Per element name: the five terms (and ``current`` when the grid or its counts are
        given; ``carried`` by agents, when given, beside it: the ledger balances when
        expected == current + carried)."""
        if current is None and grid is not None:
            current = count_elements(grid, self.initial.size)
        out = {}
        for element_id, name in sorted(names.items()):
            if element_id == 0:
                continue
            row = {f: int(getattr(self, f)[element_id]) for f in FIELDS}
            if current is not None:
                row["current"] = int(current[element_id])
            if carried is not None:
                row["carried"] = int(carried[element_id])
            out[name] = row
        return out


def undefined_ids(grid: np.ndarray, defined) -> list[int]:
    """The ids present in ``grid`` that are not in ``defined`` (sorted)."""
    defined = set(defined)
    top = int(grid.max()) if grid.size else 0
    if defined.issuperset(range(top + 1)):
        return []  # every id up to the largest present is defined: a max, not a count
    present = np.flatnonzero(count_elements(grid, 256)).tolist()
    return sorted(set(present) - defined)


def count_elements(grid: np.ndarray, size: int) -> np.ndarray:
    """Cells per element id (int64, length ``size``)."""
    out = np.zeros(size, dtype=np.int64)
    flat = np.ascontiguousarray(grid).reshape(-1)
    (count_ids if flat.size > COUNT_CHUNK else count_ids_serial)(flat, size, out)
    return out

"""The element and reaction table: loaded from YAML, validated, compiled into kernel arrays.

Each element's behaviour is data (state, density, rule chain); the kernel reads it only through
the arrays built here, passed as arguments (numba would freeze a global into its cache).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .errors import ElementTableError
from .rules import MAX_RULES, NOTHING, REACT, RULE_CODES, outcome

VACUUM = 0
STATES = ("none", "solid", "liquid", "gas")
#: Highest id an element may have: the table reserves one more id for the walls of the box.
MAX_ELEMENT_ID = 253

TABLE_FORMAT = 1


@dataclass(frozen=True)
class Element:
    id: int
    name: str
    state: str
    density: float
    rules: tuple[str, ...]
    color: tuple[int, int, int]


@dataclass(frozen=True)
class Reaction:
    reactants: tuple[str, str]
    products: tuple[str, str]


@dataclass(frozen=True)
class ElementTable:
    """A validated element table and the arrays the kernel needs.

    Arrays are indexed by element id; ``wall`` is the extra id that stands for the box's walls.
    """

    elements: tuple[Element, ...]
    reactions: tuple[Reaction, ...]
    source: str = "<memory>"
    wall: int = field(init=False)
    action: np.ndarray = field(init=False, repr=False)
    product_mover: np.ndarray = field(init=False, repr=False)
    product_target: np.ndarray = field(init=False, repr=False)
    reaction_index: np.ndarray = field(init=False, repr=False)
    chains: np.ndarray = field(init=False, repr=False)
    colors: np.ndarray = field(init=False, repr=False)
    inert_uniform: np.ndarray = field(init=False, repr=False)
    reaction_consumes: np.ndarray = field(init=False, repr=False)
    reaction_produces: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        _compile(self)

    # -- lookups -----------------------------------------------------------------------------
    @property
    def size(self) -> int:
        """Length of the per-id arrays (every id, plus the wall)."""
        return self.wall + 1

    def by_name(self, name: str) -> Element:
        for element in self.elements:
            if element.name == name:
                return element
        names = ", ".join(e.name for e in self.elements)
        msg = f"unknown element {name!r}; known elements: {names}"
        raise KeyError(msg)

    def id_of(self, name: str) -> int:
        return self.by_name(name).id

    @property
    def names(self) -> dict[int, str]:
        return {e.id: e.name for e in self.elements}

    def to_dict(self) -> dict[str, Any]:
        """The canonical form: what snapshots store and ``~/world_info`` publishes."""
        return {
            "format": TABLE_FORMAT,
            "elements": [
                {"id": e.id, "name": e.name, "state": e.state, "density": e.density,
                 "rules": list(e.rules), "color": list(e.color)}
                for e in self.elements
            ],
            "reactions": [
                {"reactants": list(r.reactants), "products": list(r.products)}
                for r in self.reactions
            ],
        }

    def same_as(self, other: ElementTable) -> bool:
        return self.to_dict() == other.to_dict()


def load_element_table(path: str | Path) -> ElementTable:
    """Read and validate an element table file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        msg = f"{path}: cannot read element table: {exc.strerror or exc}"
        raise ElementTableError(msg) from None
    try:
        document = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        msg = f"{path}: not valid YAML: {exc}"
        raise ElementTableError(msg) from None
    return element_table_from_dict(document, source=str(path))


def element_table_from_dict(document: Any, source: str = "<memory>") -> ElementTable:
    """Validate a table given as plain data (the YAML document)."""

    def fail(where: str, what: str) -> ElementTableError:
        return ElementTableError(f"{source}: {where}: {what}")

    if not isinstance(document, dict):
        raise fail("document", "must be a mapping with 'elements' and 'reactions'")
    unknown = set(document) - {"format", "elements", "reactions"}
    if unknown:
        raise fail("document", f"unknown keys {sorted(unknown)}; allowed: format, elements, reactions")
    if document.get("format", TABLE_FORMAT) != TABLE_FORMAT:
        raise fail("format", f"unsupported format {document.get('format')!r}; supported: {TABLE_FORMAT}")
    raw_elements = document.get("elements")
    if not isinstance(raw_elements, list) or not raw_elements:
        raise fail("elements", "must be a non-empty list")

    elements: list[Element] = []
    for index, entry in enumerate(raw_elements):
        elements.append(_parse_element(entry, f"elements[{index}]", fail))
    ids = [e.id for e in elements]
    names = [e.name for e in elements]
    for label, values in (("id", ids), ("name", names)):
        seen: set[Any] = set()
        for value in values:
            if value in seen:
                raise fail("elements", f"duplicate {label} {value!r}")
            seen.add(value)
    if VACUUM not in ids:
        raise fail("elements", "id 0 (vacuum) is missing; id 0 is always vacuum")
    vacuum = elements[ids.index(VACUUM)]
    if vacuum.state != "none" or vacuum.rules:
        raise fail(f"element {vacuum.name!r}", "id 0 is vacuum: state must be 'none', rules empty")
    for element in elements:
        if element.id != VACUUM and element.state == "none":
            raise fail(f"element {element.name!r}", "state 'none' is for vacuum (id 0) only")

    raw_reactions = document.get("reactions", [])
    if raw_reactions is None:
        raw_reactions = []
    if not isinstance(raw_reactions, list):
        raise fail("reactions", "must be a list")
    by_name = {e.name: e for e in elements}
    reactions: list[Reaction] = []
    pairs: dict[frozenset[str] | tuple[str, str], int] = {}
    for index, entry in enumerate(raw_reactions):
        where = f"reactions[{index}]"
        if not isinstance(entry, dict) or set(entry) != {"reactants", "products"}:
            raise fail(where, "must be a mapping with exactly 'reactants' and 'products'")
        sides = []
        for key in ("reactants", "products"):
            side = entry[key]
            if not isinstance(side, list) or len(side) != 2:
                raise fail(where, f"{key} must list exactly two elements (a reaction maps two cells "
                           f"to two cells), got {side!r}")
            for name in side:
                if name not in by_name:
                    raise fail(where, f"unknown element {name!r} in {key}; known: {', '.join(names)}")
                if by_name[name].id == VACUUM:
                    raise fail(where, f"{key} may not include vacuum: matter is conserved cell for cell")
            sides.append((str(side[0]), str(side[1])))
        pair_key = frozenset(sides[0]) if sides[0][0] != sides[0][1] else sides[0]
        if pair_key in pairs:
            raise fail(where, f"ambiguous: the pair {sides[0][0]} + {sides[0][1]} already reacts in "
                       f"reactions[{pairs[pair_key]}]")
        pairs[pair_key] = index
        reactions.append(Reaction(reactants=sides[0], products=sides[1]))

    return ElementTable(elements=tuple(sorted(elements, key=lambda e: e.id)),
                        reactions=tuple(reactions), source=source)


def _parse_element(entry: Any, where: str, fail) -> Element:
    if not isinstance(entry, dict):
        raise fail(where, "must be a mapping")
    required = ("id", "name", "state", "density", "rules", "color")
    for key in required:
        if key not in entry:
            raise fail(where, f"'{key}' is missing (required: {', '.join(required)})")
    unknown = set(entry) - set(required)
    if unknown:
        raise fail(where, f"unknown keys {sorted(unknown)}; allowed: {', '.join(required)}")
    name = entry["name"]
    if not isinstance(name, str) or not name.isidentifier():
        raise fail(where, f"name must be an identifier-like string, got {name!r}")
    where = f"element {name!r}"
    element_id = entry["id"]
    if isinstance(element_id, bool) or not isinstance(element_id, int) \
            or not 0 <= element_id <= MAX_ELEMENT_ID:
        raise fail(where, f"id must be an integer from 0 to {MAX_ELEMENT_ID}, got {element_id!r}")
    state = entry["state"]
    if state not in STATES:
        raise fail(where, f"unknown state {state!r}; allowed: {', '.join(STATES)}")
    density = entry["density"]
    if isinstance(density, bool) or not isinstance(density, (int, float)) \
            or not math.isfinite(density) or density < 0:
        raise fail(where, f"density must be a finite number >= 0, got {density!r}")
    if element_id != VACUUM and density <= 0:
        raise fail(where, f"density must be > 0 for matter, got {density!r}")
    rules = entry["rules"]
    if not isinstance(rules, list) or len(rules) > MAX_RULES:
        raise fail(where, f"rules must be a list of at most {MAX_RULES} rules, got {rules!r}")
    for rule in rules:
        if rule not in RULE_CODES:
            raise fail(where, f"unknown rule {rule!r}; allowed: {', '.join(RULE_CODES)}")
    if len(set(rules)) != len(rules):
        raise fail(where, f"rules repeat a rule: {rules!r}")
    color = entry["color"]
    if not isinstance(color, list) or len(color) != 3 or not all(
            isinstance(c, int) and not isinstance(c, bool) and 0 <= c <= 255 for c in color):
        raise fail(where, f"color must be [r, g, b] with integers 0-255, got {color!r}")
    return Element(id=element_id, name=name, state=state, density=float(density),
                   rules=tuple(rules), color=(color[0], color[1], color[2]))


def _compile(table: ElementTable) -> None:
    """Fill the kernel arrays of a table (called once, at construction)."""
    wall = max(e.id for e in table.elements) + 1
    size = wall + 1
    by_name = {e.name: e for e in table.elements}
    known = np.zeros(size, dtype=bool)
    density = np.zeros(size)
    solid = np.zeros(size, dtype=bool)
    chains = np.zeros((size, MAX_RULES), dtype=np.int8)
    colors = np.zeros((size, 3), dtype=np.uint8)
    for e in table.elements:
        known[e.id] = True
        density[e.id] = e.density
        solid[e.id] = e.state == "solid"
        colors[e.id] = e.color
        for k, rule in enumerate(e.rules):
            chains[e.id, k] = RULE_CODES[rule]

    action = np.zeros((size, size), dtype=np.uint8)
    product_mover = np.zeros((size, size), dtype=np.uint8)
    product_target = np.zeros((size, size), dtype=np.uint8)
    reaction_index = np.full((size, size), -1, dtype=np.int16)
    consumes = np.zeros((max(len(table.reactions), 1), size), dtype=np.int64)
    produces = np.zeros_like(consumes)
    for index, reaction in enumerate(table.reactions):
        a, b = (by_name[n].id for n in reaction.reactants)
        c, d = (by_name[n].id for n in reaction.products)
        # a + b -> c + d: the cell that held a becomes c, whichever moved; for a + a the
        # moving cell becomes c (so the pair is entered once)
        sides = ((a, b, c, d),) if a == b else ((a, b, c, d), (b, a, d, c))
        for mover, target, pm, pt in sides:
            action[mover, target] = REACT
            product_mover[mover, target] = pm
            product_target[mover, target] = pt
            reaction_index[mover, target] = index
        np.add.at(consumes[index], [a, b], 1)
        np.add.at(produces[index], [c, d], 1)
    for mover in range(size):
        if not known[mover] or mover == VACUUM:
            continue
        for target in range(size):
            if target == wall or known[target]:
                action[mover, target] = outcome(
                    density[mover], None if target == wall else target, solid[target],
                    density[target], action[mover, target] == REACT)

    # A block of eight equal cells can change only if the element reacts with itself.
    inert_uniform = np.array([action[i, i] == NOTHING for i in range(size)], dtype=np.bool_)

    for name, value in (("wall", wall), ("action", action), ("product_mover", product_mover),
                        ("product_target", product_target), ("reaction_index", reaction_index),
                        ("chains", chains), ("colors", colors), ("inert_uniform", inert_uniform),
                        ("reaction_consumes", consumes),
                        ("reaction_produces", produces)):
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
        object.__setattr__(table, name, value)

"""The element table: the default loads as rules.md gives it; every kind of error is named."""

import copy

import pytest
import yaml

from cellworld_ros.core import ElementTableError, element_table_from_dict, load_element_table
from worlds import ELEMENTS

DEFAULT = yaml.safe_load(ELEMENTS.read_text())


def test_default_table_is_the_papers(table):
    rows = [(e.id, e.name, e.state, e.density, e.rules) for e in table.elements]
    assert rows == [
        (0, "vacuum", "none", 0, ()), (1, "stone", "solid", 5, ("gravity",)),
        (2, "sand", "solid", 4, ("gravity", "slide")),
        (3, "water", "liquid", 2, ("gravity", "slide", "flow")),
        (4, "lava", "liquid", 3, ("gravity", "slide", "flow")), (5, "steam", "gas", 1, ("unbound",)),
        (6, "agent", "solid", 6, ()),  # the agents' bodies: never moved by the automaton
    ]
    assert [(r.reactants, r.products) for r in table.reactions] == [
        (("lava", "water"), ("stone", "stone")), (("steam", "water"), ("water", "water"))]


def edited(change):
    document = copy.deepcopy(DEFAULT)
    change(document)
    return document


def reaction(a, b, c, d):
    return {"reactants": [a, b], "products": [c, d]}


@pytest.mark.parametrize("change, message", [
    (lambda d: d["reactions"].append({"reactants": ["sand", "water"], "products": ["sand"]}),
     "exactly two elements"),
    (lambda d: d["reactions"].append(reaction("sand", "water", "sand", "vacuum")), "vacuum"),
    (lambda d: d["reactions"].append(reaction("vacuum", "water", "sand", "sand")), "vacuum"),
    (lambda d: d["reactions"].append(reaction("sand", "mud", "sand", "sand")), "unknown element 'mud'"),
    (lambda d: d["reactions"].append(reaction("water", "lava", "sand", "sand")), "ambiguous"),
    (lambda d: d["elements"][2].pop("state"), "'state' is missing"),
    (lambda d: d["elements"][2].update(state="plasma"), "unknown state 'plasma'"),
    (lambda d: d["elements"][2].pop("density"), "'density' is missing"),
    (lambda d: d["elements"][2].update(density=-1), "density"),
    (lambda d: d["elements"][2].update(density=".5"), "density"),
    (lambda d: d["elements"][2].pop("rules"), "'rules' is missing"),
    (lambda d: d["elements"][2].update(rules=["gravity", "teleport"]), "unknown rule 'teleport'"),
    (lambda d: d["elements"][3].update(id=2), "duplicate id 2"),
    (lambda d: d["elements"][3].update(name="sand"), "duplicate name 'sand'"),
    (lambda d: d["elements"].pop(0), "id 0"),
    (lambda d: d["elements"][0].update(state="gas"), "vacuum"),
    (lambda d: d["elements"][2].update(color=[300, 0, 0]), "color"),
    (lambda d: d["elements"][2].update(id=254), "id must be an integer from 0 to 253"),
    (lambda d: d.update(extra=1), "unknown keys"),
])
def test_invalid_table_is_rejected_naming_the_entry(change, message):
    with pytest.raises(ElementTableError, match=message):
        element_table_from_dict(edited(change), source="elements.yaml")


def test_error_names_the_file(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text("elements: [\n")
    with pytest.raises(ElementTableError, match="mine.yaml: not valid YAML"):
        load_element_table(path)
    with pytest.raises(ElementTableError, match="nope.yaml: cannot read"):
        load_element_table(tmp_path / "nope.yaml")


def test_user_element_and_reaction_need_no_code(oil_table):
    oil = oil_table.by_name("oil")
    assert oil.state == "liquid" and oil.density == 1.5
    water = oil_table.id_of("water")
    assert oil_table.action[water, oil.id] == 3, "water displaces the lighter oil"

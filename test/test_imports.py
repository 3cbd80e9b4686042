"""The package's import graph, read from the source: no render module imports one that imports
it back (also through an import inside a function, which only hides a circle until the day the
import moves; imports under ``if TYPE_CHECKING:`` never run and do not count), and no layer
imports one above it (core, render and ros know nothing of the client or the command)."""

from __future__ import annotations

import ast
from pathlib import Path

import cellworld_ros

PACKAGE = Path(cellworld_ros.__file__).resolve().parent
#: From the bottom up: a module may import its own layer and those before it, never one after.
LAYERS = ("core", "render", "ros")
ABOVE = ("client", "cli")


def module_names() -> dict[str, Path]:
    names = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = ("cellworld_ros", *path.relative_to(PACKAGE).with_suffix("").parts)
        names[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return names


def imports_of(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The package's modules that ``name`` imports anywhere in its source (``from . import x``
    counts as importing ``x``, not its package)."""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found = set()
    tree = ast.parse(path.read_text(), str(path))
    type_only = {id(n) for block in ast.walk(tree) if isinstance(block, ast.If)
                 and ast.unparse(block.test) in ("TYPE_CHECKING", "typing.TYPE_CHECKING")
                 for statement in block.body for n in ast.walk(statement)}
    for node in ast.walk(tree):
        if id(node) in type_only:
            continue
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else []
            source = ".".join([*base, *([node.module] if node.module else [])])
            submodules = [f"{source}.{alias.name}" for alias in node.names
                          if f"{source}.{alias.name}" in modules]
            targets = submodules or [source]
        else:
            continue
        found.update(t for t in targets if t in modules and t != name)
    return found


def import_graph() -> dict[str, set[str]]:
    modules = module_names()
    return {name: imports_of(name, path, modules) for name, path in modules.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One circle of imports (its modules in order, the first repeated at the end), or None."""
    done: set[str] = set()
    path: list[str] = []

    def visit(name: str) -> list[str] | None:
        if name in path:
            return [*path[path.index(name):], name]
        if name in done:
            return None
        path.append(name)
        for target in sorted(graph[name]):
            if cycle := visit(target):
                return cycle
        path.pop()
        done.add(name)
        return None

    for name in sorted(graph):
        if cycle := visit(name):
            return cycle
    return None


def layer(name: str) -> str:
    return name.split(".")[1] if name.count(".") else ""


def test_no_render_module_imports_one_that_imports_it_back():
    graph = {name: {t for t in targets if layer(t) == "render"}
             for name, targets in import_graph().items() if layer(name) == "render"}
    cycle = find_cycle(graph)
    assert cycle is None, "import circle: " + " -> ".join(cycle)


def test_the_search_finds_a_circle_and_none_where_there_is_none():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert find_cycle(graph) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


def test_no_layer_imports_one_above_it():
    wrong = []
    for name, targets in import_graph().items():
        if layer(name) not in LAYERS:
            continue
        allowed = LAYERS[:LAYERS.index(layer(name)) + 1]
        wrong += [f"{name} imports {t}" for t in sorted(targets)
                  if layer(t) in LAYERS + ABOVE and layer(t) not in allowed]
    assert not wrong, "\n".join(wrong)

"""The package's import graph: no circles, and no import from a lower layer to a higher one.

Imports are read from the source (``ast``), at module level and inside functions alike;
only ``if TYPE_CHECKING:`` blocks are skipped (annotations, never executed). Data flows one
way (scenario -> parameters -> model + exercise -> solver -> results -> plots); the layers,
lowest first, are :data:`LAYERS` (also in ``docs/adding-an-exercise.md``).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "kneesim"

#: Lowest first; a module may import its own layer and the layers below it only.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("kneesim", "kneesim._cache", "kneesim.anatomy", "kneesim.errors"),  # names, errors
    ("kneesim.config",),  # scenario schema (shared blocks), YAML loading
    ("kneesim.parameters",),  # parameter sets and their schema
    ("kneesim.geometry",),  # frames, bone curves
    ("kneesim.forces",),  # physical laws: ligament, viscoelastic factor, contact, quadriceps
    ("kneesim.solvers",),  # integrator tableaux and step control (know nothing of knees)
    ("kneesim.model",),  # the knee as data, assembly, equations of motion, integration
    ("kneesim.analysis",),  # steady state, resonance, modes, smoothing, fits
    ("kneesim.output",),  # HDF5 layouts and figures (read files, not live objects)
    ("kneesim.exercises",),  # the exercise protocol, the exercises, the registry
    ("kneesim.study",),  # sweeps, executors, compare, calibration
    ("kneesim.runner",),  # load -> build -> solve -> write
    ("kneesim.api",),  # the Python API: open_result, run, sweep (results as xarray)
    ("kneesim.cli", "kneesim.__main__"),  # commands
)


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _import_nodes(tree: ast.AST):
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and _is_type_checking(node):
            stack.extend(node.orelse)
            continue
        if isinstance(node, ast.Import | ast.ImportFrom):
            yield node
        stack.extend(ast.iter_child_nodes(node))


def imports_of(name: str) -> set[str]:
    """The kneesim modules ``name`` imports (``from pkg import mod`` counts as ``pkg.mod``)."""
    path = MODULES[name]
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in _import_nodes(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == "kneesim")
            continue
        base = node.module or ""
        if node.level:
            base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1]
                            + ([base] if base else []))  # fmt: skip
        if base.split(".")[0] != "kneesim":
            continue
        for alias in node.names:
            sub = f"{base}.{alias.name}"
            found.add(sub if sub in MODULES else base)
    found.discard(name)
    return found


GRAPH = {name: imports_of(name) for name in MODULES}


def layer_of(name: str) -> int:
    best, best_len = None, -1
    for i, prefixes in enumerate(LAYERS):
        for prefix in prefixes:
            if (name == prefix or name.startswith(prefix + ".")) and len(prefix) > best_len:
                best, best_len = i, len(prefix)
    if best is None:
        raise AssertionError(f"{name} is in no layer; add it to LAYERS in {__file__}")
    return best


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_parser_sees_known_imports():
    assert "kneesim.errors" in GRAPH["kneesim.runner"]
    assert "kneesim.exercises.registry" in GRAPH["kneesim.runner"]
    assert "kneesim.cli.study" in GRAPH["kneesim.cli"]  # from kneesim.cli import study


def test_the_cycle_finder_finds_cycles():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycles():
    assert cycles(GRAPH) == []


@pytest.mark.parametrize("name", sorted(MODULES))
def test_imports_point_down(name):
    upward = sorted(dep for dep in GRAPH[name] if layer_of(dep) > layer_of(name))
    assert not upward, f"{name} (layer {layer_of(name)}) imports higher layers: {upward}"

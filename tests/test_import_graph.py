"""The import graph of the project's packages: one direction, no circle.

The layers are physics (``fmu_src``) -> shared harness modules -> experiments ->
scenarios. A circle makes a module's meaning depend on import order and hides which
layer owns a rule; a scenario importing another scenario turns a figure's code into
a library that changes under the other figure's feet (shared pieces belong in
``harness.experiments``). Every import counts, those inside functions too: a deferred
import is still a dependency. The graph is read from the source (``ast``), not from
what happens to be imported.
"""

import ast
from pathlib import Path

import pytest

from conftest import ROOT

PACKAGES = ("harness", "fmu_src")


def _module_name(path):
    rel = path.relative_to(ROOT).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


MODULES = {_module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def imported(name, path=None):
    """The project modules that module ``name`` imports anywhere in its source
    (``from a import b`` counts as a and, if b is a module, a.b)."""
    path = path or MODULES[name]
    is_pkg = path.name == "__init__.py"
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = name.split(".") if is_pkg else name.split(".")[:-1]
                pkg = pkg[:len(pkg) - node.level + 1]
                base = ".".join(pkg + ([node.module] if node.module else []))
            found.add(base)
            found.update(f"{base}.{a.name}" for a in node.names)
    return {m for m in found if m in MODULES and m != name}


GRAPH = {name: imported(name) for name in MODULES}


def circles(graph):
    """The strongly connected components of more than one module (Tarjan), and the
    modules that import themselves."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph[v]:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_graph_is_read():
    """The reader sees what the code imports: absolute, relative, ``from package import
    module`` and imports inside functions."""
    assert "harness.experiments.battery" in GRAPH["harness.scenarios.fig19"]
    assert "harness.pair" in GRAPH["harness.experiments.battery"]
    assert "harness.fmi_host" in GRAPH["harness.rig"]
    assert "harness.errors" in GRAPH["harness.scenarios.fig5"]
    assert any(m.startswith("fmu_src.fmi") for m in GRAPH["fmu_src.SpEhsa"])
    # and the cycle finder finds a planted circle, the long way round too
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert circles({"a": {"a"}}) == [["a"]]


def test_no_import_circle():
    assert circles(GRAPH) == []


def test_physics_never_imports_the_harness():
    bad = {m: sorted(d for d in deps if d.split(".")[0] == "harness")
           for m, deps in GRAPH.items() if m.startswith("fmu_src")}
    assert not {m: d for m, d in bad.items() if d}


SCENARIOS = sorted(m for m in MODULES if m.startswith("harness.scenarios."))


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_no_scenario_imports_another_scenario(scenario):
    assert not [d for d in GRAPH[scenario] if d.startswith("harness.scenarios.")]


def test_only_the_scenario_package_loads_scenarios():
    """Scenario modules are loaded by name (``harness.scenarios.load``); no harness
    module (experiments included) imports one: they are the top layer."""
    assert SCENARIOS, "no scenario found"
    users = {m: sorted(d for d in deps if d in SCENARIOS) for m, deps in GRAPH.items() if m not in SCENARIOS}
    assert not {m: d for m, d in users.items() if d}

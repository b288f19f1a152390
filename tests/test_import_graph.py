"""The import graph of the project's packages: one direction, no circle.

The layers are physics (``fmu_src``) -> shared harness modules -> experiments ->
scenarios. A circle makes a module's meaning depend on import order and hides which
layer owns a rule; a scenario importing another scenario turns a figure's code into
a library that changes under the other figure's feet (shared pieces belong in
``harness.experiments``). Every import counts, those inside functions too: a deferred
import is still a dependency. The graph is read from the source (``ast``), not from
what happens to be imported (``imports`` below, which the layer tests at the end
also use to keep physics to its own tree and the standard library).
"""

import ast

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
    return {m for m in imports(name, path) if m in MODULES and m != name}


def imports(name, path=None):
    """Every module name that module ``name`` imports anywhere in its source, the
    standard library's and third parties' too (relative imports resolved; ``from a
    import b`` gives a and a.b)."""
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
    return found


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


# ------------------------------------------------------------------ fmu_src: physics, glue, slaves
#: the physics packages under fmu_src: every package but the FMI glue
PHYSICS = sorted(p.name for p in (ROOT / "fmu_src").iterdir()
                 if p.is_dir() and (p / "__init__.py").is_file() and p.name != "fmi")
#: the physics modules: the packages' and the parameter-table type they declare tables with
PHYSICS_MODULES = sorted(m for m in MODULES if m == "fmu_src.params_table"
                         or (m.startswith("fmu_src.") and m.split(".")[1] in PHYSICS))
#: the standard modules physics may import (pure Python on ``math``)
STDLIB = {"math", "cmath", "random", "array"}


def test_the_physics_modules_are_found():
    # an empty list would make the tests below pass vacuously
    assert {"sp_ehsa", "battery", "vehicle", "road", "numerics"} <= set(PHYSICS)
    assert "fmu_src.battery.params" in PHYSICS_MODULES and "fmu_src.params_table" in PHYSICS_MODULES
    assert "fmu_src.params_table" in GRAPH["fmu_src.battery.params"]
    assert not [m for m in PHYSICS_MODULES if m.startswith("fmu_src.fmi")]


@pytest.mark.parametrize("module", PHYSICS_MODULES)
def test_physics_never_imports_the_fmi_glue(module):
    """fmu_src/fmi/__init__.py's rule: physics stays the readable reference, usable by
    the harness without an FMI binding; the slaves bind it."""
    bad = sorted(m for m in imports(module)
                 if m == "fmu_src.fmi" or m.startswith("fmu_src.fmi.") or m.split(".")[0] == "pythonfmu")
    assert not bad, f"{module} imports {bad}: physics must not depend on the FMI glue"


@pytest.mark.parametrize("module", PHYSICS_MODULES)
def test_physics_imports_only_its_tree_and_math_level_modules(module):
    """Pure Python (no numpy), shippable under a versioned package name."""
    others = sorted(m for m in imports(module) if m.split(".")[0] not in STDLIB | {"fmu_src"})
    assert not others, f"{module} imports {others}"


def _declared():
    from harness.build import slave_scripts
    return slave_scripts(ROOT / "fmu_src")


def _reached_packages(model):
    """The fmu_src packages the slave ``model`` reaches through its imports and, for
    each package reached, the imports of all its modules (the build ships it whole)."""
    def package_of(m):
        parts = m.split(".")
        return parts[1] if len(parts) > 1 and (ROOT / "fmu_src" / parts[1]).is_dir() else None

    seen, todo = set(), [f"fmu_src.{model}"]
    while todo:
        deps = GRAPH[todo.pop()]
        for pkg in {package_of(d) for d in deps} - {None} - seen:
            seen.add(pkg)
            todo += [m for m in MODULES if m.startswith(f"fmu_src.{pkg}.") or m == f"fmu_src.{pkg}"]
    return seen


def test_every_fmu_declares_its_packages():
    assert set(_declared()) == {"SpEhsa", "BatteryCircuit", "Motorcycle4Dof", "RoadProfile"}


@pytest.mark.parametrize("model", sorted(_declared()))
def test_a_slave_declares_exactly_the_packages_it_imports(model):
    """``PACKAGES`` (what the build ships) is what the slave and its physics import: a
    package missing would be absent from the FMU, one too many would ship dead code and
    rebuild the FMU for mutations that cannot reach it."""
    declared = _declared()[model]
    assert len(set(declared)) == len(declared)
    assert set(declared) == _reached_packages(model) - {"fmi"}


@pytest.mark.parametrize("model", sorted(_declared()))
def test_a_slaves_cross_parameter_rules_live_in_its_own_physics(model):
    """The slave declares the hook (``CROSS_CHECK = staticmethod(cross_check)``) and
    imports ``cross_check`` from its own physics package (``PACKAGES[0]``): the rules
    are physics, the slave holds none."""
    path = MODULES[f"fmu_src.{model}"]
    tree = ast.parse(path.read_text())
    own = _declared()[model][0]
    sources = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)
               and any(a.name == "cross_check" for a in n.names)]
    assert len(sources) == 1 and sources[0].startswith(f"fmu_src.{own}."), sources
    hooks = [n for n in ast.walk(tree) if isinstance(n, ast.Assign)
             and any(isinstance(t, ast.Name) and t.id == "CROSS_CHECK" for t in n.targets)]
    assert len(hooks) == 1 and ast.unparse(hooks[0].value) == "staticmethod(cross_check)"
    assert "def check_parameters" not in path.read_text()


"""The import layers of fmu_src, read from the sources with ``ast`` (nothing is imported):
physics never imports the FMI glue or pythonfmu, and imports only ``math``-level standard
modules and its own tree.

fmu_src/fmi/__init__.py states the first rule; this test is what makes it true. A
physics module that reached into ``fmi`` (or ``pythonfmu``) would tie the readable
reference physics to one FMI binding and break the harness's direct use of it.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SRC = ROOT / "fmu_src"
#: the physics packages under fmu_src (everything that is not a slave script or the glue)
PHYSICS = sorted(p.name for p in SRC.iterdir()
                 if p.is_dir() and (p / "__init__.py").is_file() and p.name != "fmi")
#: the modules at the top of fmu_src physics may import besides its own packages
SHARED = ("fmu_src", "fmu_src.params_table")


def _module_name(path):
    rel = path.relative_to(ROOT).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def imports(path):
    """The absolute names of the modules ``path`` imports (relative imports resolved;
    ``from X import y`` gives ``X`` and ``X.y``, since ``y`` may be a module)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    here = _module_name(path).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)
    return out


def _physics_files():
    files = [SRC / "params_table.py"]
    for pkg in PHYSICS:
        files += sorted(p for p in (SRC / pkg).rglob("*.py") if "__pycache__" not in p.parts)
    return files


def test_the_physics_packages_are_found():
    # an empty list would make every test below pass vacuously
    assert {"sp_ehsa", "battery", "vehicle", "road", "numerics"} <= set(PHYSICS)
    assert len(_physics_files()) > 20


def test_imports_are_read_and_resolved():
    """The reader resolves relative imports: battery/params.py imports the table type."""
    got = imports(SRC / "battery" / "params.py")
    assert "fmu_src.params_table" in got and "fmu_src.params_table.Param" in got
    assert "fmu_src.fmi.slave" in imports(SRC / "SpEhsa.py")


@pytest.mark.parametrize("path", _physics_files(), ids=lambda p: str(p.relative_to(SRC)))
def test_physics_never_imports_the_fmi_glue(path):
    bad = sorted(m for m in imports(path)
                 if m == "fmu_src.fmi" or m.startswith("fmu_src.fmi.") or m.split(".")[0] == "pythonfmu")
    assert not bad, f"{path.relative_to(ROOT)} imports {bad}: physics must not depend on the FMI glue"


@pytest.mark.parametrize("path", _physics_files(), ids=lambda p: str(p.relative_to(SRC)))
def test_physics_imports_only_its_tree_and_the_standard_library(path):
    """Pure Python, shippable under a versioned name: relative imports of fmu_src only,
    and no third-party module (numpy, scipy, ...)."""
    allowed_std = {"math", "cmath", "random", "array", "dataclasses", "functools", "itertools", "operator"}
    for mod in imports(path):
        top = mod.split(".")[0]
        if top == "fmu_src":
            pkg = mod.split(".")[:2]
            assert ".".join(pkg) in SHARED or pkg[1] in PHYSICS or mod in SHARED, (path, mod)
        else:
            assert top in allowed_std, f"{path.relative_to(ROOT)} imports {mod}"


# ------------------------------------------------------------------ slaves
def _declared():
    from harness.build import slave_scripts
    return slave_scripts(SRC)


def _reached_packages(script):
    """The fmu_src packages a slave script reaches through its imports and theirs."""
    seen, todo = set(), [script]
    done = set()
    while todo:
        path = todo.pop()
        if path in done:
            continue
        done.add(path)
        for mod in imports(path):
            parts = mod.split(".")
            if parts[0] != "fmu_src" or len(parts) < 2 or not (SRC / parts[1]).is_dir():
                continue
            if parts[1] not in seen:
                seen.add(parts[1])
                todo += [p for p in (SRC / parts[1]).rglob("*.py") if "__pycache__" not in p.parts]
    return seen


def test_every_fmu_declares_its_packages():
    assert set(_declared()) == {"SpEhsa", "BatteryCircuit", "Motorcycle4Dof", "RoadProfile"}


@pytest.mark.parametrize("model", sorted(_declared()))
def test_a_slave_declares_exactly_the_packages_it_imports(model):
    """``PACKAGES`` (what the build ships) is what the slave and its physics import:
    a package missing from it would be absent from the FMU, one too many would ship
    dead code and rebuild the FMU for mutations that cannot reach it."""
    declared = _declared()[model]
    assert len(set(declared)) == len(declared)
    assert set(declared) == _reached_packages(SRC / f"{model}.py") - {"fmi"}


@pytest.mark.parametrize("model", sorted(_declared()))
def test_a_slaves_cross_parameter_rules_live_in_its_own_physics(model):
    """The slave declares the hook (``CROSS_CHECK = staticmethod(cross_check)``) and
    imports ``cross_check`` from its own physics package (``PACKAGES[0]``): the rules
    are physics, the slave holds none."""
    path = SRC / f"{model}.py"
    tree = ast.parse(path.read_text())
    own = _declared()[model][0]
    sources = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)
               and any(a.name == "cross_check" for a in n.names)]
    assert len(sources) == 1 and sources[0].startswith(f"fmu_src.{own}."), sources
    hooks = [n for n in ast.walk(tree) if isinstance(n, ast.Assign)
             and any(isinstance(t, ast.Name) and t.id == "CROSS_CHECK" for t in n.targets)]
    assert len(hooks) == 1 and ast.unparse(hooks[0].value) == "staticmethod(cross_check)"
    assert "def check_parameters" not in path.read_text()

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

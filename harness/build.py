"""Build the FMUs: pythonfmu for the binary and resources, our generator for the
modelDescription, and a deterministic zip.

pythonfmu 0.7.0 writes no units, no InitialUnknowns, a new GUID and date on every
build, and zip entries with the current time. This module stages each slave with its
physics under a package name versioned by the source digest (all pythonfmu FMUs in a
process share one ``sys.modules``), runs pythonfmu, then replaces its
modelDescription.xml with the one ``harness.model_description`` writes from the slave's
tables (after checking that pythonfmu numbered the variables the same way; its
CoSimulation attributes and log categories are kept, they describe its binary), with a
GUID derived from the content, and rewrites the archive (sorted entries, fixed
timestamps), so that the same sources give byte-identical FMUs.
"""

import ast
import hashlib
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from harness import model_description
from harness.archive import write_zip

ROOT = Path(__file__).resolve().parent.parent
SRC = ROOT / "fmu_src"
FMUS = ROOT / "fmus"

#: the modules at the top of fmu_src every FMU ships (the package marker and the
#: parameter-table type its physics declares its table with), and the FMI glue
SHARED_MODULES = ("__init__.py", "params_table.py")
SHARED_PACKAGES = ("fmi",)



def declared_packages(script):
    """The packages (under fmu_src) the slave script ``script`` ships besides the shared
    ones: its module-level ``PACKAGES = (...)``, read with ``ast`` (the slave is not
    imported); None if it declares none."""
    tree = ast.parse(Path(script).read_text(), filename=str(script))
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "PACKAGES"
                                                for t in node.targets):
            return tuple(ast.literal_eval(node.value))
    return None


def slave_scripts(src=SRC):
    """model name -> its declared packages, for every slave script at the top of ``src``
    (a script that declares ``PACKAGES`` is an FMU; the shared modules declare none)."""
    out = {}
    for script in sorted(Path(src).glob("*.py")):
        packages = declared_packages(script)
        if packages is not None:
            out[script.stem] = packages
    return out


#: model name -> the physics packages (under fmu_src) it ships besides the shared ones:
#: each slave's own ``PACKAGES``, its physics package first
MODELS = slave_scripts()


def _spec(model, script=None, packages=None):
    script = Path(script) if script else SRC / f"{model}.py"
    if packages is None:
        packages = declared_packages(script)
        if packages is None:
            raise ValueError(f"{script.name} declares no PACKAGES (the fmu_src packages its FMU ships)")
    return script, SHARED_PACKAGES + tuple(packages)


def _source_files(model, script=None, packages=None):
    script, pkgs = _spec(model, script, packages)
    files = [script] + [SRC / m for m in SHARED_MODULES]
    for pkg in pkgs:
        files += sorted(p for p in (SRC / pkg).rglob("*.py") if "__pycache__" not in p.parts)
    return files


def source_digest(model, script=None, packages=None):
    """sha256 over the slave and the packages it ships (paths and bytes)."""
    h = hashlib.sha256()
    for f in _source_files(model, script, packages):
        base = SRC.parent if f.is_relative_to(SRC) else ROOT
        h.update(f.relative_to(base).as_posix().encode())
        h.update(b"\0")
        h.update(f.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def package_name(model, script=None, packages=None):
    """The versioned name the physics ships under inside the FMU."""
    return f"{model.lower()}_{source_digest(model, script, packages)[:12]}"


def _stage(model, where, script=None, packages=None):
    pkg = package_name(model, script, packages)
    src_script, pkgs = _spec(model, script, packages)
    dest = where / pkg
    dest.mkdir()
    for module in SHARED_MODULES:
        shutil.copy2(SRC / module, dest / module)
    for sub in pkgs:
        shutil.copytree(SRC / sub, dest / sub, ignore=shutil.ignore_patterns("__pycache__"))
    text = src_script.read_text()
    script = where / f"{model}.py"
    script.write_text(text.replace("fmu_src.", f"{pkg}."))
    return script, dest


def _load_slave_class(model, script):
    spec = importlib.util.spec_from_file_location(f"_build_{model}", script)
    mod = importlib.util.module_from_spec(spec)
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    spec.loader.exec_module(mod)
    return getattr(mod, model)


def build_model(model, dest_dir=FMUS, script=None, packages=None):
    """Build ``fmus/<model>.fmu`` (or into ``dest_dir``); return its path.

    ``script``/``packages`` build a slave that is not in MODELS (the benchmark's
    trivial slave) through the same pipeline; ``packages`` defaults to what the
    script declares (``PACKAGES``). The build runs in a fresh interpreter:
    a process that has run a pythonfmu FMU holds that FMU's vendored copy of
    ``pythonfmu`` (which has no binaries) under the installed package's name.
    """
    job = {"model": model, "dest_dir": str(Path(dest_dir).resolve()),
           "script": str(Path(script).resolve()) if script else None,
           "packages": list(packages) if packages is not None else None, "src": str(SRC)}
    code = ("import json, sys; from harness.build import _build_here; "
            "print(_build_here(**json.loads(sys.argv[1])))")
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    r = subprocess.run([sys.executable, "-c", code, json.dumps(job)], capture_output=True, text=True,
                       cwd=ROOT, env=env)
    if r.returncode != 0:
        last = (r.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise RuntimeError(f"building {model} failed: {last}")
    return Path(r.stdout.strip().splitlines()[-1])


def _build_here(model, dest_dir, script=None, packages=None, src=None):
    """The build itself, in this process (see ``build_model``)."""
    global SRC
    if src:
        SRC = Path(src)
    from pythonfmu.builder import FmuBuilder

    dest_dir = Path(dest_dir)
    dest_dir.mkdir(parents=True, exist_ok=True)
    slave_cls = _load_slave_class(model, _spec(model, script, packages)[0])
    with tempfile.TemporaryDirectory(prefix="spehsa_build_") as tmp:
        tmp = Path(tmp)
        stage = tmp / "stage"
        stage.mkdir()
        script, pkg = _stage(model, stage, script, packages)
        raw = FmuBuilder.build_FMU(script, dest=tmp / "raw", project_files=[pkg],
                                   needsExecutionTool="false", canGetAndSetFMUstate="true",
                                   canSerializeFMUstate="true")
        # pythonfmu imported the staged script and package into this process: forget them
        for name in [n for n in sys.modules if n == model or n.split(".")[0] == pkg.name]:
            del sys.modules[name]
        if str(stage) in sys.path:
            sys.path.remove(str(stage))
        with zipfile.ZipFile(raw) as zf:
            entries = {n: zf.read(n) for n in zf.namelist()
                       if not n.endswith("/") and "__pycache__" not in n}
    raw_md = entries.pop("modelDescription.xml")
    model_description.check_pythonfmu(raw_md, slave_cls)
    raw = ET.fromstring(raw_md)
    xml = model_description.fmi2(
        slave_cls, dict(raw.find("CoSimulation").attrib),
        log_categories=[(c.get("name"), c.get("description")) for c in raw.iter("Category")],
        generation_tool=f"{model_description.GENERATION_TOOL} (binary: {raw.get('generationTool')})")
    entries["modelDescription.xml"] = model_description.stamp_guid(xml, entries)
    out = dest_dir / f"{model}.fmu"
    write_zip(out, entries)
    return out


def build_all(dest_dir=FMUS, models=None):
    """Build every model (or the given ones); return their paths."""
    return [build_model(m, dest_dir) for m in (models or MODELS)]

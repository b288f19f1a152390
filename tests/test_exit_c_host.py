"""Process exit in a host that is not Python: the C host (tests/c_host/fmi2_host.c)
runs SpEhsa.fmu with libpython preloaded, so pythonfmu's binary starts the interpreter
and finalises it when its static PyState is released.

The stock binary released that static twice at exit (the C++ static destructor, then
the ELF destructor's ``finalizePythonInterpreter()``), the second time in freed memory
(valgrind: "Invalid read of size 4 at finalizePythonInterpreter ... free'd ... in
__run_exit_handlers"). fmu_src/fmi/binary_exit.py registers the binary's own
``finalizePythonInterpreter`` with the C library's exit handlers where the interpreter
is not a Python program's, so it runs first and once. What must hold: under valgrind,
no invalid access from the FMU's binary, the host exits 0 with every step written, and
the interpreter is still finalised, once (a Python ``atexit`` handler, installed by a
``sitecustomize`` on PYTHONPATH, runs exactly once and sees no command line).

In a Python host the release stays with the interpreter's ``atexit``
(tests/test_robustness.py proves that exit under valgrind); here only that it is
registered once per binary, not once per instance.
"""

import os
import re
import subprocess
import sys
import textwrap
import zipfile

import pytest
from fmpy import read_model_description

from conftest import require_tool
from harness.build import FMUS
from test_hosts import C_SOURCE, FMI_HEADERS, libpython

FMU = FMUS / "SpEhsa.fmu"
N_STEPS = 3                  # valgrind runs the interpreter about 50 times slower

SITECUSTOMIZE = """
import atexit, os, sys
def _finalised():
    with open(os.environ["EXIT_PROBE"], "a") as f:
        f.write("finalised orig_argv=%r\\n" % (getattr(sys, "orig_argv", None),))
atexit.register(_finalised)
"""


def valgrind_records(text):
    """The error records of a valgrind log, each as its list of lines. A record of
    another thread than the last one is headed by a line "Thread N:" with no blank line
    before the record: that line is dropped, so each record starts with its kind."""
    records, current = [], []
    for line in text.splitlines():
        body = re.sub(r"^==\d+== ?", "", line)
        if re.fullmatch(r"Thread \d+:", body.strip()):
            continue
        if body.strip():
            current.append(body)
        elif current:
            records.append(current)
            current = []
    return records + ([current] if current else [])


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    """The compiled C host and a private extraction of SpEhsa.fmu."""
    gcc = require_tool("gcc")
    d = tmp_path_factory.mktemp("exit_c_host")
    exe = d / "fmi2_host"
    r = subprocess.run([gcc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror",
                        f"-I{FMI_HEADERS}", str(C_SOURCE), "-o", str(exe), "-ldl"],
                       capture_output=True, text=True)
    assert r.returncode == 0, f"gcc failed:\n{r.stderr}"
    with zipfile.ZipFile(FMU) as z:
        z.extractall(d / "SpEhsa")
    md = read_model_description(str(d / "SpEhsa"))
    return {"exe": exe, "dir": d / "SpEhsa", "md": md, "tmp": d,
            "vr": {v.name: v.valueReference for v in md.modelVariables}}


def test_no_freed_memory_is_used_at_exit_of_a_c_host(host):
    """One instance, three 1 ms steps of a moving stroke, freed; then the host returns
    from main and glibc runs the exit handlers, under valgrind."""
    valgrind = require_tool("valgrind", install="apt-get install valgrind")
    d, vr = host["tmp"], host["vr"]
    site = d / "site"
    site.mkdir(exist_ok=True)
    (site / "sitecustomize.py").write_text(SITECUSTOMIZE)
    probe = d / "exit_probe.txt"
    probe.unlink(missing_ok=True)
    inputs, out = d / "in.csv", d / "out.csv"
    # x, v: a 10 mm/s compression from mid-stroke; R_load 5 Ohm (load_mode 1)
    inputs.write_text("".join(f"{0.02 + 0.01 * k * 1e-3!r},0.01,5.0\n" for k in range(N_STEPS)))
    cmd = [valgrind, "--error-limit=no", "--num-callers=12", str(host["exe"]),
           "-d", str(host["dir"]), "-m", host["md"].coSimulation.modelIdentifier,
           "-g", host["md"].guid, "-h", "0.001", "-i", f"{vr['load_mode']}=1",
           "-u", ",".join(str(vr[n]) for n in ("x", "v", "R_load")), "-c", str(inputs),
           "-y", ",".join(str(vr[n]) for n in ("F", "E_mech")), "-o", str(out)]
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONPATH")}
    env.update(LD_PRELOAD=str(libpython()), PYTHONMALLOC="malloc", PYTHONPATH=str(site),
               EXIT_PROBE=str(probe))
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=1200, env=env)
    assert r.returncode == 0 and f"{N_STEPS} steps done" in r.stderr, r.stderr[-3000:]
    rows = out.read_text().splitlines()
    assert rows[0] == f"time,vr{vr['F']},vr{vr['E_mech']}" and len(rows) == 1 + N_STEPS
    F, E_mech = (float(x) for x in rows[-1].split(",")[1:])
    assert F != 0.0 and E_mech > 0.0, rows          # the absorber did work: a real run
    binary = re.compile(r"binaries/linux64/\w+\.so\)")
    bad = [rec for rec in valgrind_records(r.stderr)
           if re.match(r"Invalid (read|write|free)", rec[0]) and any(binary.search(x) for x in rec)]
    assert bad == [], "\n\n".join("\n".join(rec) for rec in bad)
    assert probe.read_text() == "finalised orig_argv=[]\n"      # Py_Finalize ran, once


def test_python_host_registers_once_per_binary(tmp_path):
    """In a Python host (FMPy) two instances of SpEhsa.fmu register one release, with
    the interpreter's atexit, for the binary they share (every ``atexit.register`` call
    of the FMU's ``fmi.binary_exit`` is recorded), and the process exits cleanly."""
    code = textwrap.dedent(f"""
        import atexit
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        calls, register = [], atexit.register
        def recording(func, *args):
            if func.__module__.endswith(".fmi.binary_exit"):
                calls.append(args)
            return register(func, *args)
        atexit.register = recording
        d = extract({str(FMU)!r}, unzipdir={str(tmp_path / "SpEhsa")!r})
        md = read_model_description(d)
        for k in range(2):
            f = FMU2Slave(guid=md.guid, unzipDirectory=d,
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f"i{{k}}")
            f.instantiate()
            print("after instance", k, "registered", calls)
        f.setupExperiment(startTime=0.0); f.enterInitializationMode(); f.exitInitializationMode()
        f.doStep(0.0, 1e-3); f.terminate(); f.freeInstance()
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    so = str((tmp_path / "SpEhsa" / "binaries" / "linux64" / "SpEhsa.so").resolve())
    assert r.stdout.splitlines() == [f"after instance {k} registered [({so!r},)]" for k in range(2)], r.stdout

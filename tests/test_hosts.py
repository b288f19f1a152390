"""Three hosts, one answer: SpEhsa.fmu run in FMPy, in libcosim (libcosimpy) and in a
small C host (tests/c_host/fmi2_host.c, compiled here with gcc) gives the same outputs
for the same input.

Tolerance: none. The outputs must be bit-identical. All three hosts run the same Python
physics on the same kind of interpreter and only pass IEEE doubles through (the C host
reads and writes them with %.17g, which round-trips), so any difference is a host bug:
a value not set, set in another order or at another time, or a different time grid.

The time grid matters. libcosim counts time in integer nanoseconds and calls
fmi2DoStep(t_k, h_k) with t_k = (k * step_ns) / 1e9 and h_k = t_(k+1) - t_k, so h_k
wanders by a few ulps around 1 ms; the physics sees h, and a run with a constant
h = 1e-3 differs from the libcosim grid by up to about 2e-11 relative over 2 s (F near
its zero crossings; the energies by about 1e-14). So the FMPy runs and the C host (its
-n option) step on that same integer grid. The C host's -h mode (constant h) is checked
against FMPy stepping with the same constant h.

Compared: every Real output (F, P_elec, E_mech, E_elec and i_gen among them) after each
of 2000 steps of 1 ms, for a 1 Hz, 10 mm stroke sine in each load mode.

FMPy and libcosim load the FMU into this process and share its Python interpreter; the
C host runs it in a fresh process whose interpreter comes from libpython, which has to
be preloaded (LD_PRELOAD) because pythonfmu's binary does not name it as a dependency.
"""

import csv
import math
import os
import re
import shutil
import subprocess
import sysconfig
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description

from harness.build import FMUS
from harness.fmi_host import Slave

from conftest import require_tool

FMU = FMUS / "SpEhsa.fmu"
C_SOURCE = Path(__file__).parent / "c_host" / "fmi2_host.c"
FMI_HEADERS = Path(fmpy.__file__).parent / "c-code"   # fmi2Functions.h and friends

STEP_NS = 1_000_000          # 1 ms
N_STEPS = 2000               # 2 s
COMPARED = ("F", "P_elec", "E_mech", "E_elec", "i_gen")

# name -> (parameters, constant inputs); x and v always follow the stroke sine
CASES = {
    "load_mode1_R5": ({"load_mode": 1}, {"R_load": 5.0}),
    "load_mode0_default": ({}, {}),
    "load_mode2_bus3V": ({"load_mode": 2, "V_f": 0.5}, {"v_bus": 3.0}),   # a Real parameter too
}


# ----------------------------------------------------------------------- inputs

def grid(n=N_STEPS, step_ns=STEP_NS):
    """Communication points t_0..t_n of libcosim's integer-nanosecond clock."""
    return [(k * step_ns) / 1e9 for k in range(n + 1)]


def stroke_inputs(t, const):
    """1 Hz, 10 mm sine about x = 20 mm; v is the chord slope over each step."""
    x = [0.02 + 0.01 * math.sin(2.0 * math.pi * tk) for tk in t]
    names = ["x", "v"] + list(const)
    rows = [[x[k], (x[k + 1] - x[k]) / (t[k + 1] - t[k])] + list(const.values())
            for k in range(len(t) - 1)]
    return names, rows


# ------------------------------------------------------------------------ hosts

def run_fmpy(params, in_names, rows, out_names, t):
    """FMPy, through harness.fmi_host; doStep(t_k, t_(k+1) - t_k)."""
    s = Slave(FMU, "fmpy_host", params=params, start_values=dict(zip(in_names, rows[0])))
    try:
        inp, out = s.port(in_names), s.port(out_names)
        rec = []
        for k, row in enumerate(rows):
            inp.set(row)
            s.fmu.doStep(currentCommunicationPoint=t[k], communicationStepSize=t[k + 1] - t[k])
            rec.append(out.get())
    finally:
        s.free()
    return np.array(rec)


def run_libcosim(params, in_names, rows, out_names):
    """libcosim: a fixed-step execution, inputs by an override manipulator before each
    step, outputs from a last-value observer after it."""
    from libcosimpy.CosimEnums import CosimExecutionState, CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_step_size(STEP_NS)
    slave = CosimLocalSlave(fmu_path=str(FMU), instance_name="cosim_host")
    idx = ex.add_local_slave(slave)
    assert idx >= 0, "libcosim could not add the FMU"
    variables = ex.slave_variables(idx)
    vr = {v.name.decode(): v.reference for v in variables}
    is_int = {v.name.decode(): v.type == CosimVariableType.INTEGER.value for v in variables}
    manipulator = CosimManipulator.create_override()
    observer = CosimObserver.create_last_value()
    assert ex.add_manipulator(manipulator) and ex.add_observer(observer)
    for name, value in params.items():
        if is_int[name]:
            assert ex.integer_initial_value(idx, vr[name], int(value)), name
        else:
            assert ex.real_initial_value(idx, vr[name], float(value)), name
    for name, value in zip(in_names, rows[0]):
        assert ex.real_initial_value(idx, vr[name], value), name
    in_vr = [vr[n] for n in in_names]
    out_vr = [vr[n] for n in out_names]
    rec = []
    for row in rows:
        assert manipulator.slave_real_values(idx, in_vr, row)
        assert ex.step(), "libcosim step failed"
        rec.append(observer.last_real_values(idx, out_vr))
    status = ex.status()
    assert status.current_time == len(rows) * STEP_NS
    assert status.state == CosimExecutionState.STOPPED.value
    return np.array(rec)


def libpython():
    """The shared libpython of this interpreter (the one pythonfmu's binary binds to)."""
    libdir = Path(sysconfig.get_config_var("LIBDIR") or "")
    for key in ("LDLIBRARY", "INSTSONAME"):
        name = sysconfig.get_config_var(key) or ""
        if ".so" in name and (libdir / name).is_file():
            return libdir / name
    pytest.fail(f"no shared libpython in {libdir}: a C host cannot load a pythonfmu FMU "
                "without one (build Python with --enable-shared)")


def c_env(preload=True):
    env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
    if preload:
        env["LD_PRELOAD"] = str(libpython())
    return env


@pytest.fixture(scope="module")
def c_host(tmp_path_factory):
    """The compiled C host and a private extraction of the FMU (no FMPy involved)."""
    gcc = require_tool("gcc")
    d = tmp_path_factory.mktemp("c_host")
    exe = d / "fmi2_host"
    r = subprocess.run([gcc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror",
                        f"-I{FMI_HEADERS}", str(C_SOURCE), "-o", str(exe), "-ldl"],
                       capture_output=True, text=True)
    assert r.returncode == 0, f"gcc failed:\n{r.stderr}"
    fmu_dir = d / "SpEhsa"
    with zipfile.ZipFile(FMU) as z:
        z.extractall(fmu_dir)
    md = read_model_description(str(fmu_dir))
    return {"exe": exe, "dir": fmu_dir, "md": md, "tmp": d,
            "vr": {v.name: v.valueReference for v in md.modelVariables},
            "type": {v.name: v.type for v in md.modelVariables}}


def run_c(host, params, in_names, rows, out_names, step_args, tag, preload=True, extra=()):
    """Run the C host; returns (CompletedProcess, times, outputs)."""
    vr = host["vr"]
    inp = host["tmp"] / f"{tag}_in.csv"
    out = host["tmp"] / f"{tag}_out.csv"
    with open(inp, "w") as f:
        f.write("# " + ",".join(in_names) + "\n")
        f.writelines(",".join(repr(float(x)) for x in row) + "\n" for row in rows)
    cmd = [str(host["exe"]), "-d", str(host["dir"]), "-I", tag,
           "-m", host["md"].coSimulation.modelIdentifier, "-g", host["md"].guid,
           *step_args, "-u", ",".join(str(vr[n]) for n in in_names), "-c", str(inp),
           "-y", ",".join(str(vr[n]) for n in out_names), "-o", str(out), *extra]
    for name, value in params.items():
        cmd += ["-i" if host["type"][name] == "Integer" else "-r", f"{vr[name]}={value}"]
    r = subprocess.run(cmd, capture_output=True, text=True, env=c_env(preload), timeout=120)
    if not out.exists() or out.stat().st_size == 0:
        return r, None, None
    with open(out) as f:
        table = list(csv.reader(f))
    assert table[0] == ["time"] + [f"vr{vr[n]}" for n in out_names]
    data = np.array([[float(x) for x in row] for row in table[1:]]).reshape(-1, 1 + len(out_names))
    return r, data[:, 0], data[:, 1:]


# ------------------------------------------------------------------------ tests

def real_outputs():
    md = read_model_description(str(FMU))
    return [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]


def worst(a, b):
    """(number of differing values, largest relative difference)."""
    diff = a != b
    rel = np.abs(a - b) / np.maximum(np.maximum(np.abs(a), np.abs(b)), 1e-300)
    return int(diff.sum()), float(rel[diff].max()) if diff.any() else 0.0


@pytest.fixture(scope="module")
def runs(c_host):
    """Every case in every host: {case: {host: array (steps x outputs)}}."""
    outs = real_outputs()
    assert set(COMPARED) <= set(outs)
    t = grid()
    res = {}
    for case, (params, const) in CASES.items():
        names, rows = stroke_inputs(t, const)
        r, times, c_out = run_c(c_host, params, names, rows, outs, ["-n", str(STEP_NS)], case)
        assert r.returncode == 0, f"C host failed ({r.returncode}):\n{r.stderr}"
        assert times.tolist() == t[1:], "C host's communication points are off libcosim's grid"
        res[case] = {"fmpy": run_fmpy(params, names, rows, outs, t),
                     "libcosim": run_libcosim(params, names, rows, outs),
                     "c": c_out}
    return outs, res


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("other", ["libcosim", "c"])
def test_same_outputs_in_three_hosts(runs, case, other):
    outs, res = runs
    ref = res[case]["fmpy"]
    got = res[case][other]
    assert got.shape == ref.shape == (N_STEPS, len(outs))
    for j, name in enumerate(outs):
        n_diff, rel = worst(ref[:, j], got[:, j])
        assert n_diff == 0, (f"{case}: {name} differs between FMPy and {other} in {n_diff} of "
                             f"{N_STEPS} steps (largest relative difference {rel:.3g})")


def test_runs_are_not_trivial(runs):
    """The agreement means something: the stroke, the parameter and the constant input
    all reached the FMU (identical wrong answers would not pass this)."""
    outs, res = runs
    col = {n: j for j, n in enumerate(outs)}
    for case in CASES:
        a = res[case]["fmpy"]
        f = a[:, col["F"]]
        assert f.max() - f.min() > 10.0, f"{case}: F hardly moves, the stroke was not applied"
        assert a[-1, col["E_mech"]] > a[-1, col["E_elec"]] > 0.0, case
        i = a[:, col["i_gen"]]
        assert i.max() > 0.0 > i.min(), f"{case}: i_gen should change sign with the stroke"
    bus = res["load_mode2_bus3V"]["fmpy"]
    assert bus[:, col["i_dc"]].max() > 0.1, "the bridge never conducted onto the 3 V bus"
    # load_mode 1 at 5 Ohm is not load_mode 0 (R_comp 6.8 / R_ext 3.01 Ohm)
    e1 = res["load_mode1_R5"]["fmpy"][-1, col["E_elec"]]
    e0 = res["load_mode0_default"]["fmpy"][-1, col["E_elec"]]
    assert abs(e1 - e0) > 1e-3 * e0
    # ... and each host saw that difference itself
    for host in ("fmpy", "libcosim", "c"):
        assert not np.array_equal(res["load_mode1_R5"][host], res["load_mode0_default"][host]), host


def test_c_host_fixed_step_matches_fmpy(c_host):
    """The C host's -h mode: doStep(k*h, h) with a constant h, as FMPy does here."""
    outs = list(COMPARED)
    h = 1e-3
    t = [k * h for k in range(N_STEPS + 1)]
    names, rows = stroke_inputs(t, {})
    r, times, c_out = run_c(c_host, {}, names, rows, outs, ["-h", repr(h)], "fixed_h")
    assert r.returncode == 0, r.stderr
    assert times.tolist() == t[1:]
    s = Slave(FMU, "fmpy_fixed_h", start_values=dict(zip(names, rows[0])))
    try:
        inp, out = s.port(names), s.port(outs)
        ref = []
        for k, row in enumerate(rows):
            inp.set(row)
            s.fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            ref.append(out.get())
    finally:
        s.free()
    ref = np.array(ref)
    for j, name in enumerate(outs):
        n_diff, rel = worst(ref[:, j], c_out[:, j])
        assert n_diff == 0, f"{name}: {n_diff} values differ (largest relative {rel:.3g})"


@pytest.mark.parametrize("log_args", [[], ["-R"]], ids=["formatted", "raw"])
def test_c_host_nan_input_is_refused_and_logged(c_host, log_args):
    """A NaN stroke: doStep returns a non-OK status, the FMU's message naming the input
    reaches the C host's logger (so logging works through the LD_PRELOAD path), the host
    exits non-zero, and the steps before the bad one were written."""
    t = grid(10)
    names, rows = stroke_inputs(t, {})
    rows[5][0] = float("nan")
    r, times, out = run_c(c_host, {}, names, rows, ["F"], ["-n", str(STEP_NS)], "nan_x",
                          extra=log_args)
    assert r.returncode == 3, r.stderr
    status = re.search(r"fmi2DoStep at t = (\S+) s returned (fmi2\w+)", r.stderr)
    assert status, r.stderr
    assert float(status.group(1)) == t[5]
    assert status.group(2) in ("fmi2Discard", "fmi2Error", "fmi2Fatal")
    logged = [line for line in r.stderr.splitlines() if line.startswith("[nan_x] ")]
    assert any(re.match(r"\[nan_x\] fmi2Error \S+: .*\binput x = nan\b", line) for line in logged), \
        r.stderr
    assert times.tolist() == t[1:6]
    assert np.all(np.isfinite(out))


def test_c_host_refused_parameters_long_message(c_host):
    """Parameters out of range: exitInitializationMode fails and the FMU's message,
    longer than the logger's 1 kB stack buffer, arrives whole, naming every one."""
    bad = {v.name: -1.0 for v in c_host["md"].modelVariables
           if v.causality == "parameter" and v.type == "Real" and v.min is not None
           and float(v.min) >= 0.0}
    assert len(bad) > 20
    names, rows = stroke_inputs(grid(2), {})
    r, _, _ = run_c(c_host, bad, names, rows, ["F"], ["-n", str(STEP_NS)], "bad_params")
    assert r.returncode == 3, r.stderr
    assert re.search(r"fmi2ExitInitializationMode at t = 0 s returned fmi2(Error|Fatal)", r.stderr)
    refused = [line for line in r.stderr.splitlines()
               if line.startswith("[bad_params] fmi2Error") and "parameters refused:" in line]
    assert len(refused) == 1, r.stderr
    assert len(refused[0]) > 1024
    missing = [n for n in bad if f"{n} = -1.0 " not in refused[0]]
    assert not missing, f"not named in the logged message: {missing}"


def test_c_host_needs_libpython_preloaded(c_host):
    """Without LD_PRELOAD the pythonfmu binary does not load, and the host says why."""
    t = grid(2)
    names, rows = stroke_inputs(t, {})
    r, _, _ = run_c(c_host, {}, names, rows, ["F"], ["-n", str(STEP_NS)], "no_preload",
                    preload=False)
    assert r.returncode == 2, r.stderr
    assert "undefined symbol" in r.stderr and "LD_PRELOAD" in r.stderr

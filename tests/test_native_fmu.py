"""The native FMUs (fmus/native/fmi2|fmi3, built from native/ by harness/native_build.py)
against the Python FMUs and against what a user of a C FMU expects.

- the model descriptions agree with the Python FMU's variable by variable, and the C
  tables are generated from the same source (fresh);
- the same input sequences through the Python FMU and the native FMI 2.0 and 3.0 FMUs
  in FMPy give the same outputs (SpEhsa: sines and a triangle at several loads, short and
  open circuit, backlash, end stops, the bridge, and SpEhsa feeding BatteryCircuit;
  BatteryCircuit: charging, cut-off with both dump setpoints, the auxiliary load, long
  steps): the C mirrors the Python operation for operation and uses the same libm, so
  the claim is bit-identity (tolerance 0, every output, every step), and each case
  asserts it reached the regime it is named for;
- the error rules: a bad parameter or input is refused with fmi2Error / fmi3Error and
  one log line naming the variable, the value (as Python's repr writes it) and the
  allowed range, worded as the Python slave's, logged with debug logging off; the
  instance stays usable; a refused step leaves the state as it was; a foreign or
  damaged serialised state is refused, and so is an in-memory state pointer that is not
  this FMU's (the other native FMU's, a Python FMU's; in FMPy and in a plain C host
  under valgrind) (the state round trip and independent instances
  are the FMI contract every FMU keeps: tests/test_fmu_contract.py);
- no Python: the x86_64 Linux binary needs libc and libm only, nothing above GLIBC
  2.17, and a plain C host runs it with no preload; the Windows DLL run by a Windows
  build of the same C host under wine gives the Linux numbers; the aarch64 Linux and
  macOS binaries are shared libraries of their architecture exporting every FMI
  function (symbol tables parsed here); a binary built from the FMU's own sources/
  gives the same numbers (FMI 2.0 SpEhsa, FMI 3.0 BatteryCircuit; the build descriptions
  of all name all their sources); the committed FMUs are what the sources build.
"""

import atexit
import ctypes
import json
import math
import os
import re
import shutil
import struct
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi3 import FMU3Slave

from fmu_src.BatteryCircuit import BatteryCircuit
from fmu_src.battery.params import DEFAULTS as BATTERY_DEFAULTS
from harness import native_build

from conftest import FMUS, ROOT, require_tool

NATIVE = FMUS / "native"
MODELS = sorted(native_build.MODELS)
FMI_HEADERS = native_build.fmi_headers()


def native_fmu(model, fmi):
    path = NATIVE / f"fmi{fmi}" / f"{model}.fmu"
    assert path.exists(), f"{path} is missing: run `python -m harness build --model {model}`"
    return path


# ------------------------------------------------------------------ tables, descriptions

TABLED = MODELS + sorted(native_build.PENDING) + sorted(native_build.BENCH_MODELS)


@pytest.mark.parametrize("model", TABLED)
def test_c_tables_are_generated_from_the_slave_tables(model):
    """variables.h/.c of every native model (those built, those whose physics is in
    progress, the benchmark's) are what the slave's tables give now."""
    assert native_build.tables_fresh(model), (
        f"variables.h/.c of {model} are stale: run `python -m harness build`")


def test_both_models_are_built():
    """The models the FMU tests parametrize over: both FMUs are built (a model dropped
    from MODELS would silently shrink every parametrized test); nothing is both built
    and pending."""
    assert MODELS == ["BatteryCircuit", "SpEhsa"]
    assert not set(native_build.MODELS) & (set(native_build.PENDING) | set(native_build.BENCH_MODELS))


@pytest.mark.parametrize("model", TABLED)
def test_model_glue_compiles_against_the_physics_api(model, tmp_path):
    """Every native model's model.c and tables (those built, those whose physics is in
    progress, the benchmark's) compile with gcc -Wall -Wextra -Wpedantic -Werror against
    the glue and the physics headers: a pending model, for which no FMU is built, is
    checked here at least."""
    require_tool("gcc")
    dirs = native_build._SPECS[model][0]
    (tmp_path / "guid.h").write_text('#define MODEL_GUID "{x}"\n')
    for f in ("model.c", "variables.c"):
        subprocess.run(["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-c",
                        f"-I{tmp_path}", *[f"-I{ROOT / 'native' / d}" for d in native_build._include_dirs(model)],
                        str(ROOT / "native" / dirs[0] / f),
                        "-o", str(tmp_path / f"{f}.o")], check=True)


def _python_variables(path):
    """name -> (vr, causality, variability, type, unit, start, min, max, description) of
    an FMI 2.0 description; types as FMI 2.0 names them."""
    root = ET.fromstring(zipfile.ZipFile(path).read("modelDescription.xml"))
    out = {}
    for sv in root.iter("ScalarVariable"):
        t = sv[0]
        out[sv.get("name")] = (int(sv.get("valueReference")), sv.get("causality"), sv.get("variability"),
                               t.tag, t.get("unit"), t.get("start"), t.get("min"), t.get("max"),
                               sv.get("description"))
    return out


def _fmi3_variables(path):
    root = ET.fromstring(zipfile.ZipFile(path).read("modelDescription.xml"))
    kind = {"Float64": "Real", "Int32": "Integer", "Enumeration": "Integer"}
    out = {}
    for v in root.find("ModelVariables"):
        if v.get("causality") == "independent":
            continue
        out[v.get("name")] = (int(v.get("valueReference")), v.get("causality"), v.get("variability"),
                              kind[v.tag], v.get("unit"), v.get("start"), v.get("min"), v.get("max"),
                              v.get("description"))
    return out


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("model", MODELS)
def test_model_description_matches_the_python_fmu(model, fmi):
    """Variable by variable: name, value reference, causality, variability, type, unit,
    start, min/max, description (FMI 3.0: Float64 = Real, Int32/Enumeration = Integer)."""
    ours = (_python_variables if fmi == 2 else _fmi3_variables)(native_fmu(model, fmi))
    theirs = _python_variables(FMUS / f"{model}.fmu")
    assert list(ours) == list(theirs)
    for name in theirs:
        assert ours[name] == theirs[name], name
    n_params = sum(1 for v in theirs.values() if v[1] == "parameter")
    assert n_params == len(native_build.slave_class(model).TABLE)


# ------------------------------------------------------------------ equality with Python

def _battery_cases():
    """name -> (start values, i_in(t), steps, h, check on the Python result)"""
    sine = lambda mean, amp, f: (lambda t: mean + amp * np.sin(2 * np.pi * f * t))  # noqa: E731
    return {
        "charging at 5 A": ({}, sine(5.0, 3.0, 2.0), 1500, 1e-3,
                            lambda r: r["soc"][-1] > BATTERY_DEFAULTS["soc0"] and r["cutoffs"].max() == 0),
        "charging at 20 A": ({"soc0": 0.9}, sine(20.0, 10.0, 3.0), 1500, 1e-3,
                             lambda r: r["i_batt"].max() > 25.0 and r["cutoffs"].max() == 0),
        "cut-off, dump latched": ({"soc0": 0.999}, sine(30.0, 20.0, 2.0), 2000, 1e-3,
                                  lambda r: r["cutoffs"].max() == 1 and r["i_dump"].max() > 10.0
                                  and r["charge_open"].max() == 1),
        "cut-off, fixed dump setpoint": ({"soc0": 0.999, "dump_latch": 0}, sine(30.0, 20.0, 2.0), 2000, 1e-3,
                                         lambda r: r["cutoffs"].max() == 1 and r["i_dump"].max() > 10.0
                                         and np.all(r["v_set"] == BATTERY_DEFAULTS["V_dump"])),
        "aux load reconnecting": ({"soc0": 0.03, "P_aux_nom": 200.0, "Q_nom": 0.2},
                                  lambda t: 40.0 * (t > 1.0), 3000, 1e-3,
                                  lambda r: r["aux_on"][0] == 0 and r["aux_on"][-1] == 1),
        "no input, 10 ms steps (coupling warning)": ({}, lambda t: 0.0 * t, 300, 1e-2,
                                                     lambda r: abs(r["E_in"][-1]) == 0.0),
    }


def _simulate(path, start, i_fn, n, h, outputs):
    t = np.arange(n + 1) * h
    sig = np.array(list(zip(t, i_fn(t))), dtype=[("time", float), ("i_in", float)])
    return simulate_fmu(str(path), stop_time=n * h, output_interval=h, input=sig, output=outputs,
                        start_values=start)


def _outputs(model):
    return [v.name for v in native_build.slave_class(model).VARIABLES if v.causality == "output"]


def max_rel_diff(a, b):
    """max |a - b| relative to the larger of |a|, |b| at the same step (0 when equal)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = np.maximum(np.maximum(np.abs(a), np.abs(b)), 1e-300)
    return float(np.max(np.abs(a - b) / scale))


@pytest.mark.parametrize("case", list(_battery_cases()))
def test_battery_equals_the_python_fmu(case):
    """Both FMI versions against the Python FMU, every output at every step: equal to
    the last bit (the tolerance the brief allows is 1e-9; none is needed)."""
    start, i_fn, n, h, check = _battery_cases()[case]
    outs = _outputs("BatteryCircuit")
    ref = _simulate(FMUS / "BatteryCircuit.fmu", start, i_fn, n, h, outs)
    assert check(ref), f"{case}: the Python FMU did not reach the regime the case is named for"
    for fmi in (2, 3):
        got = _simulate(native_fmu("BatteryCircuit", fmi), start, i_fn, n, h, outs)
        assert len(got) == len(ref)
        for name in outs:
            assert max_rel_diff(got[name], ref[name]) == 0.0, (case, fmi, name)


# ------------------------------------------------------------------ SpEhsa, and the pair

def _stroke_sine(amp, f, offset=0.02):
    return lambda t: offset + amp * np.sin(2 * np.pi * f * t)


def _stroke_triangle(amp, f, offset=0.02):
    return lambda t: offset + amp * (2.0 / np.pi) * np.arcsin(np.sin(2 * np.pi * f * t))


def _spehsa_cases():
    """name -> (parameters, stroke x(t), R_load, v_bus, steps, check on the Python run)"""
    moved = lambda r: np.max(np.abs(r["E_mech"])) > 0.1  # noqa: E731
    return {
        "sine, resistors by direction": ({"load_mode": 0}, _stroke_sine(0.01, 1.0), 5.0, 12.0, 1000, moved),
        "sine, 5 Ohm": ({"load_mode": 1}, _stroke_sine(0.01, 1.0), 5.0, 12.0, 1000,
                        lambda r: r["E_elec"][-1] > 0.5),
        "sine 3 Hz, 2 Ohm": ({"load_mode": 1}, _stroke_sine(0.008, 3.0), 2.0, 12.0, 1000,
                             lambda r: r["E_elec"][-1] > 0.5),
        "triangle, 10 Ohm": ({"load_mode": 1}, _stroke_triangle(0.01, 1.0), 10.0, 12.0, 1000,
                             lambda r: r["E_elec"][-1] > 0.1),
        "short circuit": ({"load_mode": 1}, _stroke_sine(0.01, 1.0), 1e-3, 12.0, 1000,
                          lambda r: r["E_copper"][-1] > 0.5 * r["E_mech"][-1] > 0.0),
        "open circuit": ({"load_mode": 1}, _stroke_sine(0.01, 1.0), 1e9, 12.0, 1000,
                         lambda r: abs(r["E_elec"][-1]) < 1e-6 and moved(r)),
        # the belt inside its free play (|d| < backlash/2) part of the time, loaded the rest
        "backlash 2 mm": ({"load_mode": 1, "backlash": 0.002}, _stroke_sine(0.01, 2.0), 5.0, 12.0, 1000,
                          lambda r: 0.05 < np.mean(np.abs(r["d_belt"]) < 0.001) < 0.95),
        "end stops": ({"load_mode": 1}, _stroke_sine(0.026, 1.0), 5.0, 12.0, 1000,
                      lambda r: r["stop_hits"][-1] >= 2 and np.max(np.abs(r["F_stop"])) > 100.0),
        # 0.38 m/s peak, above the dead band (0.20 m/s at 12 V): conducting and blocking
        "bridge onto 12 V": ({"load_mode": 2}, _stroke_sine(0.012, 5.0), 5.0, 12.0, 1000,
                             lambda r: r["i_dc"].max() > 10.0
                             and 0.05 < np.mean(r["i_dc"] < 1e-3 * r["i_dc"].max()) < 0.95),
        # R_i = 0.01 Ohm, K = 0.3: the rotor-inductance mode rings through zero inside
        # pieces whose end reads as conducting (the block located by halving)
        "bridge, current ringing through zero": ({"load_mode": 2, "K_gen": 0.3, "K_i": 0.3, "R_i": 0.01},
                                                 _stroke_sine(0.003, 30.0), 5.0, 48.0, 1000,
                                                 lambda r: r["E_elec"][-1] > 100.0),
        # a strong generator from a moving start (0.5 m/s): the first piece books its exact
        # dissipation (the trapezoids over the rotor's braking transient booked more)
        "strong generator, moving start": ({"load_mode": 0, "K_gen": 0.3, "K_i": 0.3}, _stroke_sine(0.01, 8.0), 5.0,
                                           12.0, 300, lambda r: r["E_elec"][-1] > 0.1),
        # a stiff belt on a large pulley: the belt mode caps the substep (omega_b h_max = 55)
        "stiff belt, large pulley": ({"load_mode": 1, "k_c": 1e9, "r_pp": 0.1}, _stroke_sine(0.01, 2.0), 5.0, 12.0,
                                     300, lambda r: r["E_elec"][-1] > 0.01),
    }


def _drive_spehsa(path, fmi, params, x_fn, R_load, v_bus, n, h=1e-3):
    """doStep(k h, h) with the chord velocity; every output after every step."""
    host = Host("SpEhsa", fmi, path=path)
    outs = _outputs("SpEhsa")
    x = x_fn(np.arange(n + 1) * h)
    host.init(**params, x=float(x[0]), v=float((x[1] - x[0]) / h), R_load=R_load, v_bus=v_bus)
    rows = []
    for k in range(n):
        host.set(x=float(x[k]), v=float((x[k + 1] - x[k]) / h), R_load=R_load, v_bus=v_bus)
        host.step(k * h, h)
        rows.append(host.get_many(outs))
    host.free()
    return {o: np.array([r[j] for r in rows]) for j, o in enumerate(outs)}


def _drive_pair(spehsa, battery, fmi, x_fn, n, h=1e-3):
    """SpEhsa (load_mode 2) on BatteryCircuit, Gauss-Seidel: the absorber steps on the
    bus voltage of the last step, the battery on the absorber's i_dc of this one."""
    a = Host("SpEhsa", fmi, path=spehsa, name="absorber")
    b = Host("BatteryCircuit", fmi, path=battery, name="battery")
    x = x_fn(np.arange(n + 1) * h)
    b.init(soc0=0.999)
    v_bus = b.get("v_bus")
    a.init(load_mode=2, x=float(x[0]), v=float((x[1] - x[0]) / h), v_bus=v_bus)
    rows = []
    for k in range(n):
        a.set(x=float(x[k]), v=float((x[k + 1] - x[k]) / h), v_bus=v_bus)
        a.step(k * h, h)
        b.set(i_in=a.get("i_dc"))
        b.step(k * h, h)
        v_bus = b.get("v_bus")
        rows.append(a.get_many(_outputs("SpEhsa")) + b.get_many(_outputs("BatteryCircuit")))
    a.free()
    b.free()
    names = [f"SpEhsa.{o}" for o in _outputs("SpEhsa")] + [f"BatteryCircuit.{o}" for o in _outputs("BatteryCircuit")]
    return {o: np.array([r[j] for r in rows]) for j, o in enumerate(names)}


@pytest.mark.parametrize("case", list(_spehsa_cases()))
def test_spehsa_equals_the_python_fmu(case):
    """Both FMI versions against the Python FMU, every output at every step: equal to
    the last bit (the C mirrors the Python operation for operation; the project allows
    1e-9 relative, none is needed)."""
    params, x_fn, R_load, v_bus, n, check = _spehsa_cases()[case]
    ref = _drive_spehsa(FMUS / "SpEhsa.fmu", 2, params, x_fn, R_load, v_bus, n)
    assert check(ref), f"{case}: the Python FMU did not reach the regime the case is named for"
    for fmi in (2, 3):
        got = _drive_spehsa(None, fmi, params, x_fn, R_load, v_bus, n)
        for name in ref:
            assert max_rel_diff(got[name], ref[name]) == 0.0, (case, fmi, name)

def test_spehsa_on_the_battery_equals_the_python_pair():
    """load_mode 2 on BatteryCircuit through the cut-off, both native against both
    Python FMUs: every output of both, to the last bit."""
    ref = _drive_pair(FMUS / "SpEhsa.fmu", FMUS / "BatteryCircuit.fmu", 2, _stroke_sine(0.012, 5.0), 1000)
    assert ref["BatteryCircuit.cutoffs"][-1] == 1 and ref["BatteryCircuit.i_dump"].max() > 10.0
    for fmi in (2, 3):
        got = _drive_pair(native_fmu("SpEhsa", fmi), native_fmu("BatteryCircuit", fmi), fmi,
                          _stroke_sine(0.012, 5.0), 1000)
        for name in ref:
            assert max_rel_diff(got[name], ref[name]) == 0.0, (fmi, name)


# ------------------------------------------------------------------ a small FMPy host

_EXTRACTED = {}


def _extracted(path):
    """The FMU extracted once per test session (removed at exit)."""
    key = (str(path), os.stat(path).st_mtime_ns)
    if key not in _EXTRACTED:
        _EXTRACTED[key] = extract(str(path))
        atexit.register(shutil.rmtree, _EXTRACTED[key], True)
    return _EXTRACTED[key]


class Host:
    """One native FMU instance through FMPy's low-level API, with its log captured."""

    def __init__(self, model, fmi, logging_on=False, guid=None, name="native", path=None):
        self.fmi = fmi
        self.path = path or native_fmu(model, fmi)
        self.md = read_model_description(str(self.path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.kind = {v.name: v.type for v in self.md.modelVariables}
        self.dir = _extracted(self.path)
        self.log = []
        cls = FMU2Slave if fmi == 2 else FMU3Slave
        self.fmu = cls(guid=guid or self.md.guid, unzipDirectory=self.dir,
                       modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        if fmi == 2:
            self._cb = fmi2CallbackFunctions()
            self._cb.logger = fmi2CallbackLoggerTYPE(self._log2)
            self.fmu.instantiate(callbacks=self._cb, loggingOn=logging_on)
        else:
            self.fmu.instantiate(loggingOn=logging_on, logMessage=self._log3)

    def _log2(self, env, instance, status, category, message):
        self.log.append((status, message.decode()))

    def _log3(self, env, status, category, message):
        self.log.append((status, message.decode()))

    def messages(self, status=3):
        return [m for s, m in self.log if s == status]

    def set(self, **values):
        for name, x in values.items():
            vr = [self.vr[name]]
            kind = self.kind[name]
            if kind in ("Real", "Float64"):
                (self.fmu.setReal if self.fmi == 2 else self.fmu.setFloat64)(vr, [x])
            elif kind == "Enumeration":
                self.fmu.setInt64(vr, [x])
            else:
                (self.fmu.setInteger if self.fmi == 2 else self.fmu.setInt32)(vr, [x])

    def set_all(self, names, values):
        """One setReal / setFloat64 call of every (name or value reference, value): the
        all-or-nothing set of several variables."""
        vrs = [self.vr[n] if isinstance(n, str) else n for n in names]
        (self.fmu.setReal if self.fmi == 2 else self.fmu.setFloat64)(vrs, list(values))

    def get(self, name):
        vr = [self.vr[name]]
        kind = self.kind[name]
        if kind in ("Real", "Float64"):
            return (self.fmu.getReal if self.fmi == 2 else self.fmu.getFloat64)(vr)[0]
        if kind == "Enumeration":
            return self.fmu.getInt64(vr)[0]
        return (self.fmu.getInteger if self.fmi == 2 else self.fmu.getInt32)(vr)[0]

    def get_many(self, names):
        """Several variables in one call per type (the Reals, the Integers)."""
        reals = [n for n in names if self.kind[n] in ("Real", "Float64")]
        ints = [n for n in names if n not in reals]
        got = {}
        if reals:
            f = self.fmu.getReal if self.fmi == 2 else self.fmu.getFloat64
            got.update(zip(reals, f([self.vr[n] for n in reals])))
        if ints:
            got.update((n, self.get(n)) for n in ints)
        return [got[n] for n in names]

    def init(self, **values):
        if self.fmi == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        self.set(**values)
        self.fmu.exitInitializationMode()

    def step(self, t, h):
        return self.fmu.doStep(t, h)

    def free(self):
        self.fmu.freeInstance()


def _status(exc):
    return exc.value.status


@pytest.fixture(params=[2, 3], ids=["fmi2", "fmi3"])
def fmi(request):
    return request.param


# Refusal scenarios, each run through the Python FMU (logging on: pythonfmu forwards
# messages only then) and the native FMI 2.0 and 3.0 FMUs (logging off: the native ones
# log errors whatever the debug logging). Each does its calls and returns nothing; a
# refused call raises FMICallException, which the runner records with its status.
def _init_with(**values):
    def run(h):
        h.init(**values)
    return run


def _step_with(steps, **init):
    """init, then doStep(t, h) for each (t, h, inputs) of steps"""
    def run(h):
        h.init(**init)
        for t, dt, inputs in steps:
            h.set(**inputs)
            h.step(t, dt)
    return run


def _after_init(action):
    def run(h):
        h.init()
        action(h)
    return run


def _get_real(vr):
    def act(h):
        (h.fmu.getReal if h.fmi == 2 else h.fmu.getFloat64)([vr])
    return act


def refusal(text):
    """The pattern a refusal's message must match in full: ``text`` literally, each
    ``{V}`` a number the physics computes (a value outside an envelope)."""
    return "^" + r"\S+".join(re.escape(part) for part in text.split("{V}")) + "$"


_STEP = "doStep at t = 0.0 s refused: "
_ENVELOPE_STEP = "doStep at t = 0.0 s over h = 0.001 s refused: "
_PUT_BACK = "; the state is left as it was before the step"
_SHORTEN = " (a diverging coupling: shorten the step)"
_I_IN = " (a bridge cannot draw current from the DC link; a kiloampere is a diverging coupling)"
_NOT_THE_TIME = "s (tolerance 1e-09 of max(|t|, h)): steps must follow each other; go back with setFMUstate or reset"

#: scenario -> (the calls, the Python FMU's message: what was refused and why, word
#: for word; the native FMUs must log the same)
REFUSALS = {
    "parameters out of range": (
        _init_with(C_bus=0.0, soc0=1.5, h_int=float("nan"), Q_nom=-2.0),
        "parameters refused: C_bus = 0.0 F is out of range [0.001, 100]; Q_nom = -2.0 A.h is out of range"
        " [0.0001, 10000]; soc0 = 1.5 is out of range [0, 1]; h_int = nan is not a finite number"),
    "cross checks": (
        _init_with(V_rec=14.5, R_slope=0.3, R_dump=0.25),
        "parameters refused: V_rec = 14.5 V must be below V_max = 14.4 V (the charge controller needs"
        " hysteresis); R_slope = 0.3 Ohm must be below R_dump = 0.25 Ohm (the chopper's law must reach full duty)"),
    "range before the cross checks": (
        _init_with(V_rec=14.5, dump_latch=2), "parameters refused: dump_latch = 2 is out of range [0, 1]"),
    "start value": (
        _init_with(i_in=-1.0), "start values refused: input i_in = -1.0 A is out of range [0, 1000]" + _I_IN),
    "input NaN": (
        _step_with([(0.0, 1e-3, {"i_in": 1.0}), (1e-3, 1e-3, {"i_in": float("nan")})]),
        "doStep at t = 0.001 s refused: input i_in = nan A is not finite"),
    "input above 1 kA": (
        _step_with([(0.0, 1e-3, {"i_in": 1000.5})]), _STEP + "input i_in = 1000.5 A is out of range [0, 1000]" + _I_IN),
    "step size 0": (
        _step_with([(0.0, 0.0, {})]), _STEP + "communication step size = 0.0 s refused: must be finite and > 0"),
    "step size -1 ms": (
        _step_with([(0.0, -1e-3, {})]), _STEP + "communication step size = -0.001 s refused: must be finite and > 0"),
    "step size inf": (
        _step_with([(0.0, float("inf"), {})]), _STEP + "communication step size = inf s refused: must be finite and > 0"),
    "communication point skips": (
        _step_with([(0.0, 1e-3, {}), (2e-3, 1e-3, {})]),
        "doStep at t = 0.002 s refused: communication point 0.002 s is not the FMU's time 0.001 " + _NOT_THE_TIME),
    "communication point goes back": (
        _step_with([(0.0, 1e-3, {}), (1e-3, 1e-3, {}), (1e-3 - 1e-4, 1e-3, {})]),
        "doStep at t = 0.0009 s refused: communication point 0.0009 s is not the FMU's time 0.002 " + _NOT_THE_TIME),
    "too many substeps": (
        _step_with([(0.0, 100_001 * 5e-4, {})]),
        _STEP + "communication step 50.0005 s needs 1e+05 internal substeps of 0.0005 s (h_int), more than 100000:"
        " shorten the step"),
    # a full battery (charge path open) and a dump of 100 Ohm (the smallest C_bus, the
    # largest R_slope the table allows): 1 kA charges 1 mF past 1 kV within the step
    "state leaves its envelope": (
        _step_with([(0.0, 1e-3, {"i_in": 1000.0})], soc0=1.0, C_bus=1e-3, R_slope=99.0, R_dump=100.0),
        _ENVELOPE_STEP + "v_bus = {V} V left its envelope [0, 1000] V (a 12.8 V pack's DC link; a kilovolt is a"
        " diverging coupling)" + _PUT_BACK + _SHORTEN),
    "doStep before initialisation": (
        lambda h: h.step(0.0, 1e-3), _STEP + "doStep called before a successful exitInitializationMode"),
    "an output set": (_after_init(lambda h: h.set(v_bus=1.0)), "v_bus is an output and cannot be set"),
    "a calculated parameter set": (
        _after_init(lambda h: h.set(tau_bus=1.0)), "tau_bus is an calculatedParameter and cannot be set"),
    "a parameter after initialisation": (
        _after_init(lambda h: h.set(C_bus=0.2)),
        "parameter C_bus cannot be set after initialisation (value 0.2 refused): set it before"
        " exitInitializationMode, or reset"),
    "unknown value reference": (
        _after_init(_get_real(10_000)), "value reference 10000 is not a Real variable of BatteryCircuit"),
    "an Integer read as Real": (
        _after_init(_get_real(40)), "value reference 40 is not a Real variable of BatteryCircuit"),
}


SPEHSA_REFUSALS = {
    "cross check K_i < K_gen": (
        _init_with(K_i=0.01, K_gen=0.02),
        "parameters refused: K_i = 0.01 N.m/A is below K_gen = 0.02 V.s/rad: the machine would create energy"),
    "parameter out of range": (
        _init_with(stroke=0.0, L_i=0.0),
        "parameters refused: L_i = 0.0 H is out of range [1e-05, 1]; stroke = 0.0 m is out of range [0.001, 1]"),
    "x NaN": (_step_with([(0.0, 1e-3, {"x": float("nan")})]), _STEP + "input x = nan m is not finite"),
    "x 1 m past the end stop": (
        _step_with([(0.0, 1e-3, {"x": 1.5})]),
        _STEP + "input x = 1.5 m is out of range [-1, 1.04] (more than 1 m past an end stop: [-1, stroke + 1] m;"
        " a diverging coupling?)"),
    "x past the declared range": (
        _step_with([(0.0, 1e-3, {"x": 2.5})]),
        _STEP + "input x = 2.5 m is out of range [-1, 2] (at most 1 m past the end stops, and stroke <= 1 m)"),
    "v above 100 m/s": (
        _step_with([(0.0, 1e-3, {"v": 150.0})]),
        _STEP + "input v = 150.0 m/s is out of range [-100, 100] (no suspension moves at 100 m/s)"),
    "R_load 0 in load_mode 1": (
        _step_with([(0.0, 1e-3, {"R_load": 0.0})], load_mode=1),
        _STEP + "input R_load = 0.0 Ohm is out of range (0, 1e+09] (load_mode 1; 1e+09 Ohm is an open circuit)"),
    "v_bus 2 kV in load_mode 2": (
        _step_with([(0.0, 1e-3, {"v_bus": 2000.0})], load_mode=2),
        _STEP + "input v_bus = 2000.0 V is out of range [0, 1000] (load_mode 2)"),
    "too many substeps": (
        _step_with([(0.0, 100_001 * 1e-3, {})]),
        _STEP + "communication step 100.001 s needs 1e+05 internal substeps of 0.001 s (h_max), more than 100000:"
        " shorten the step"),
    # a bump rubber of 1e9 N/m half a metre deep: 5e8 N, outside +-1e6 N
    "force leaves its envelope": (
        _step_with([(0.0, 1e-3, {"x": 0.54, "v": 0.0})], k_stop=1e9),
        _ENVELOPE_STEP + "F = {V} N left its envelope [-1e+06, 1e+06] N (a motorcycle absorber carries kilonewtons;"
        " meganewtons are a diverging coupling)" + _PUT_BACK + _SHORTEN),
    # a 5e-324 s step: F = nan (found by the fuzzing), a numerical failure: no advice
    "force NaN after a subnormal step": (
        _step_with([(0.0, 1e-3, {"x": 0.02, "v": 0.05}), (1e-3, 5e-324, {"v": 0.5})]),
        "doStep at t = 0.001 s over h = 5e-324 s refused: F = nan N left its envelope [-1e+06, 1e+06] N (a motorcycle"
        " absorber carries kilonewtons; meganewtons are a diverging coupling)" + _PUT_BACK),
}


def _refusal_log(path, fmi, scenario, logging_on, model="BatteryCircuit"):
    h = Host(model, fmi, logging_on=logging_on, path=path)
    status = None
    try:
        (REFUSALS if model == "BatteryCircuit" else SPEHSA_REFUSALS)[scenario][0](h)
    except FMICallException as e:
        status = e.status
    errors = h.messages(3)
    h.get_many(_outputs(model))       # readable after the refusal
    h.free()
    return status, errors, None


@pytest.mark.parametrize("scenario", list(REFUSALS))
def test_refusals_are_errors_worded_as_the_python_fmus(scenario):
    """The native FMU refuses with fmi2Error / fmi3Error (the Python FMU, bound by
    pythonfmu 0.7.0: Discard from doStep, Fatal elsewhere) and logs the Python FMU's
    message word for word (values as Python's repr writes them), with logging off; the
    instance stays usable (read after the refusal, freed). The message is the scenario's
    own (REFUSALS): a refusal for another reason, or of another variable, fails."""
    py_status, py_errors, _ = _refusal_log(FMUS / "BatteryCircuit.fmu", 2, scenario, True)
    assert py_status == (2 if py_errors[0].startswith("doStep") else 4) and len(py_errors) == 1, py_errors
    assert re.match(refusal(REFUSALS[scenario][1]), py_errors[0]), py_errors[0]
    for fmi in (2, 3):
        status, errors, _ = _refusal_log(None, fmi, scenario, False)
        assert status == 3, (fmi, status)
        assert errors == py_errors, fmi


@pytest.mark.parametrize("scenario", list(SPEHSA_REFUSALS))
def test_spehsa_refusals_are_errors_worded_as_the_python_fmus(scenario):
    """As for BatteryCircuit: Error, the Python FMU's message word for word, logging off,
    and that message the scenario's own (SPEHSA_REFUSALS)."""
    py_status, py_errors, _ = _refusal_log(FMUS / "SpEhsa.fmu", 2, scenario, True, "SpEhsa")
    assert py_status == (2 if py_errors[0].startswith("doStep") else 4) and len(py_errors) == 1, py_errors
    assert re.match(refusal(SPEHSA_REFUSALS[scenario][1]), py_errors[0]), py_errors[0]
    for fmi in (2, 3):
        status, errors, _ = _refusal_log(None, fmi, scenario, False, "SpEhsa")
        assert status == 3, (fmi, status)
        assert errors == py_errors, fmi


@pytest.mark.parametrize("value", [-1.0, -0.1, -1e-05, -1e-300, -5e-324, -123456789.125, -1e16,
                                   -1234567890123456.7, -2.5e22, 1e300, 1000.0000000000001, float("-inf")])
def test_values_are_written_as_python_repr(value):
    """A refused input's value through the message, against the Python FMU's (the glue's
    pyRepr: shortest round-trip digits, fixed notation for exponents -4..15); the step
    is not taken and the instance runs on."""
    _, py_errors, _ = _refusal_log(FMUS / "BatteryCircuit.fmu", 2, "input NaN", True)
    for fmi in (2, 3):
        h = Host("BatteryCircuit", fmi)
        h.init()
        h.set(i_in=2.0)
        h.step(0.0, 1e-3)
        v = h.get("v_bus")
        h.set(i_in=value)
        with pytest.raises(FMICallException) as e:
            h.step(1e-3, 1e-3)
        assert e.value.status == 3
        reason = BatteryCircuit.VARIABLES[0].check(value)
        assert h.messages() == [f"doStep at t = {1e-3!r} s refused: {reason}"]
        assert repr(value) in reason
        assert h.get("v_bus") == v
        h.set(i_in=2.0)
        h.step(1e-3, 1e-3)          # usable again
        h.free()
    assert py_errors[0].startswith("doStep at t = 0.001 s refused: input i_in = nan A")


def test_wrong_guid_gives_no_instance(fmi):
    with pytest.raises(Exception):
        Host("BatteryCircuit", fmi, guid="{00000000-0000-0000-0000-000000000001}")


# ------------------------------------------------------------------ the newest rules

#: per model: the inputs of the first step, an input, a fixed parameter and an output
#: (the names the all-or-nothing sets below mix), and the outputs compared
SET_RUNS = {
    "BatteryCircuit": dict(inputs={"i_in": 5.0}, input=("i_in", 7.5), parameter=("C_bus", 0.2),
                           output=("v_bus", 1.0), outs=("v_bus", "soc", "E_in", "E_loss", "E_stored")),
    "SpEhsa": dict(inputs={"x": 0.02, "v": 0.05}, input=("x", 0.031), parameter=("stroke", 0.05),
                   output=("F", 1.0), outs=("F", "E_mech", "E_elec", "omega_gen", "d_belt")),
}


def _refused_set(path, fmi, model, case, logging_on):
    """Initialise, step once, then one set call of an input and a variable that cannot
    be set (case: "parameter", "output", or "unknown": value reference 10000), then a
    second step with the input as it was; (status of the set, errors, the input after
    the set, the outputs after the second step)."""
    run = SET_RUNS[model]
    h = Host(model, fmi, logging_on=logging_on, path=path)
    h.init()
    h.set(**run["inputs"])
    h.step(0.0, 1e-3)
    name, value = run["input"]
    other = (10_000, 1.0) if case == "unknown" else run[case]
    status = None
    try:
        h.set_all([name, other[0]], [value, other[1]])
    except FMICallException as e:
        status = e.status
    held = h.get(name)
    h.step(1e-3, 1e-3)
    outs = h.get_many(run["outs"])
    errors = h.messages(3)
    h.free()
    return status, errors, held, outs


@pytest.mark.parametrize("case", ["parameter", "output", "unknown"])
def test_a_refused_set_changes_nothing(model, case):
    """setReal / setFloat64 of (an input, then a fixed parameter / an output / an unknown
    value reference) in one call is refused whole: Error (Python: Fatal) with the Python
    FMU's message word for word, and the input keeps the value it had, so the next step
    gives the Python FMU's numbers to the last bit (every value is checked before any is
    stored: PhysicsSlave._set_all)."""
    py_status, py_errors, py_held, py_outs = _refused_set(FMUS / f"{model}.fmu", 2, model, case, True)
    assert py_status == 4 and len(py_errors) == 1, (py_status, py_errors)
    name, value = SET_RUNS[model]["parameter"]
    why = {"parameter": f"parameter {name} cannot be set after initialisation (value {value!r} refused): set it"
                        " before exitInitializationMode, or reset",
           "output": f"{SET_RUNS[model]['output'][0]} is an output and cannot be set",
           "unknown": f"value reference 10000 is not a Real variable of {model}"}[case]
    assert py_errors == [why], py_errors          # refused for the variable that cannot be set
    assert py_held == SET_RUNS[model]["inputs"][SET_RUNS[model]["input"][0]]
    for fmi in (2, 3):
        status, errors, held, outs = _refused_set(None, fmi, model, case, False)
        assert status == 3, (fmi, status)
        assert errors == py_errors, fmi
        assert held == py_held and outs == py_outs, fmi


def test_a_refused_integer_set_changes_nothing():
    """The Integer sets are all or nothing too: BatteryCircuit's dump_latch and an unknown
    value reference in one fmi2SetInteger / fmi3SetInt64 (dump_latch is an Enumeration
    in FMI 3.0) before initialisation: refused with the Python FMU's message, dump_latch
    keeps its start value; in FMI 3.0 a value that is no Int32 refuses the call whole
    the same way."""
    def attempt(h, values):
        vrs = [h.vr["dump_latch"], 10_000][:len(values)]
        with pytest.raises(FMICallException) as e:
            if h.fmi == 2:
                h.fmu.setInteger(vrs, values)
            else:
                h.fmu.setInt64(vrs, values)
        return _status(e)
    py = Host("BatteryCircuit", 2, logging_on=True, path=FMUS / "BatteryCircuit.fmu")
    assert attempt(py, [0, 1]) == 4
    py_errors, py_latch = py.messages(3), py.get("dump_latch")
    py.free()
    assert len(py_errors) == 1 and py_errors[0].startswith("value reference 10000 is not a"), py_errors
    assert py_latch == BATTERY_DEFAULTS["dump_latch"] != 0
    for fmi in (2, 3):
        h = Host("BatteryCircuit", fmi)
        assert attempt(h, [0, 1]) == 3
        assert h.messages() == py_errors and h.get("dump_latch") == py_latch, fmi
        if fmi == 3:
            h.log.clear()
            vr = h.vr["dump_latch"]
            with pytest.raises(FMICallException):
                h.fmu.setInt64([vr, vr], [0, 2 ** 40])
            assert h.messages() == [f"dump_latch = {2 ** 40} is out of range [-2147483648, 2147483647] (an Int32)"]
            assert h.get("dump_latch") == py_latch
        h.free()


@pytest.mark.parametrize("h_step", [1e-3, 5e-3])
def test_warnings_are_the_python_fmus(model, h_step):
    """The warnings of a run into the regime of STATE_RUNS (SpEhsa: the stroke left at the
    end stops; BatteryCircuit: the charge path opening at the cut-off), at 1 ms and at
    5 ms (SpEhsa: also the h_warn warning, then the physics' texts after it in the same
    step's log): the Python FMU's, word for word and in order, with logging off."""
    run = STATE_RUNS[model]
    n = 700                     # the inputs of step k are those of 1 ms steps: the same regimes

    def warnings(path, fmi, logging_on):
        h = Host(model, fmi, logging_on=logging_on, path=path)
        h.init(**run["init"])
        _drive(h, 0, n, model, h_step)
        out = h.messages(1)
        h.free()
        return out
    py = warnings(FMUS / f"{model}.fmu", 2, True)
    regime = {"SpEhsa": "stroke left at", "BatteryCircuit": "charge path opened at"}[model]
    assert any(m.startswith(regime) for m in py), py
    assert h_step == 1e-3 or model != "SpEhsa" or "exceeds h_warn" in py[0], py
    for fmi in (2, 3):
        assert warnings(None, fmi, False) == py, fmi


def test_a_non_finite_start_time_is_refused(model):
    """setupExperiment (FMI 2.0) / enterInitializationMode (FMI 3.0, which carries the
    start time) with a NaN or infinite start time: Error with the Python FMU's message
    (FMI 3.0: the same words under its call's name); the instance is unchanged, so a
    finite start time then initialises and steps it as a fresh one."""
    for t0 in (float("nan"), float("inf"), float("-inf")):
        py = Host(model, 2, logging_on=True, path=FMUS / f"{model}.fmu")
        with pytest.raises(FMICallException) as e:
            py.fmu.setupExperiment(startTime=t0)
        assert _status(e) == 4
        py_errors = py.messages(3)
        py.free()
        assert py_errors == [f"setupExperiment: start time = {t0!r} s refused: must be finite"]
        for fmi in (2, 3):
            h = Host(model, fmi)
            with pytest.raises(FMICallException) as e:
                if fmi == 2:
                    h.fmu.setupExperiment(startTime=t0)
                else:
                    h.fmu.enterInitializationMode(startTime=t0)
            assert _status(e) == 3
            want = py_errors if fmi == 2 else [m.replace("setupExperiment", "enterInitializationMode")
                                               for m in py_errors]
            assert h.messages() == want, fmi
            h.init(**STATE_RUNS[model]["init"])
            fresh = Host(model, fmi)
            fresh.init(**STATE_RUNS[model]["init"])
            assert _drive(h, 0, 5, model) == _drive(fresh, 0, 5, model)
            h.free()
            fresh.free()


def _blob(h):
    if h.fmi == 2:
        return bytes(h.fmu.serializeFMUstate(h.fmu.getFMUstate()))
    return bytes(h.fmu.serializeFMUState(h.fmu.getFMUState()))


def _restore_blob(h, blob):
    if h.fmi == 2:
        h.fmu.setFMUstate(h.fmu.deSerializeFMUstate(blob))
    else:
        h.fmu.setFMUState(h.fmu.deserializeFMUState(blob))


def test_a_state_blob_without_guid_is_refused(model, fmi):
    """A blob whose GUID field is empty (checksum intact) is refused with the Python
    FMU's reason for a state without a guid, word for word; the instance steps on."""
    py = Host(model, 2, logging_on=True, path=FMUS / f"{model}.fmu")
    py.init()
    state = json.loads(_blob(py).rstrip(b"\0").decode())
    del state["guid"]
    with pytest.raises(FMICallException):
        _restore_blob(py, json.dumps(state).encode())
    py_errors = py.messages(3)
    py.free()
    assert len(py_errors) == 1 and "carries no guid" in py_errors[0], py_errors
    h = Host(model, fmi)
    h.init()
    blob = _blob(h)
    k = blob.index(h.md.guid.encode())
    with pytest.raises(FMICallException) as e:
        _restore_blob(h, blob[:k] + b"\0" * len(h.md.guid) + blob[k + len(h.md.guid):])
    assert _status(e) == 3
    assert h.messages() == [py_errors[0].replace("setFMUstate refused", "deSerializeFMUstate refused")]
    assert _blob(h) == blob
    h.set(**STATE_RUNS[model]["inputs"](0))
    h.step(0.0, 1e-3)
    h.free()


#: per model: a step the physics takes and the envelope check then refuses (so the
#: physics has filled its update cache on the way): the init, the inputs of good steps,
#: the inputs and the length of the refused one, the start of the reason it is refused for
REFUSED_BY_ENVELOPE = {
    # a 5e-324 s step: F = nan, refused by the envelope (found by the fuzzing)
    "SpEhsa": (dict(), {"x": 0.02, "v": 0.05}, {"x": 0.02, "v": 0.5}, 5e-324,
               "refused: F = nan N left its envelope [-1e+06, 1e+06] N"),     # (no advice: NaN, not a loop)
    # 1 kA into a full battery through a 100 Ohm dump: 1 kV on 1 mF within the step
    "BatteryCircuit": (dict(soc0=1.0, C_bus=1e-3, R_slope=99.0, R_dump=100.0), {"i_in": 0.5},
                       {"i_in": 1000.0}, 1e-3, "refused: v_bus = "),
}


def _good_steps(h, inputs, k0, k1, model):
    out = []
    for k in range(k0, k1):
        h.set(**inputs)
        h.step(k * 1e-3, 1e-3)
        out.append(h.get_many(STATE_RUNS[model]["outs"]))
    return out


def test_a_refused_step_leaves_the_serialized_state_bit_exact(model, fmi):
    """A step the physics takes and the envelope refuses leaves the serialised FMU state
    bit for bit as it was (the update cache it filled is scratch, zero in a blob), and
    a blob read back into another instance and written again is the same bytes; that
    instance then steps as the first."""
    init, good, bad, h_bad, why = REFUSED_BY_ENVELOPE[model]
    a = Host(model, fmi, name="a")
    a.init(**init)
    _good_steps(a, good, 0, 1, model)
    before = _blob(a)
    outs = a.get_many(STATE_RUNS[model]["outs"])
    a.set(**bad)
    with pytest.raises(FMICallException) as e:
        a.step(1e-3, h_bad)
    assert _status(e) == 3 and why in a.messages()[-1] and "left its envelope [" in a.messages()[-1], a.messages()
    # a NaN is a numerical failure, a kilovolt the loop overshooting: a shorter step only for the latter
    assert a.messages()[-1].endswith("before the step" + ("" if model == "SpEhsa" else
                                                         " (a diverging coupling: shorten the step)")), a.messages()
    assert a.get_many(STATE_RUNS[model]["outs"]) == outs
    a.set(**good)                       # the inputs of the blob's instance again
    assert _blob(a) == before
    b = Host(model, fmi, name="b")
    b.init(**STATE_RUNS[model]["other_init"])
    _restore_blob(b, before)
    assert _blob(b) == before
    assert _good_steps(b, good, 1, 30, model) == _good_steps(a, good, 1, 30, model)
    a.free()
    b.free()


def _battery_inputs(k):
    return {"i_in": 20.0 + 15.0 * math.sin(0.01 * k)}


def _stroke_inputs(k, h=1e-3):
    """a 26 mm, 1 Hz stroke about 20 mm: onto the bump stop at 0.25 s (the exact x')"""
    w = 2.0 * math.pi
    return {"x": 0.02 + 0.026 * math.sin(w * k * h), "v": 0.026 * w * math.cos(w * k * h)}


#: per model, for the state tests: the start values of the run, its inputs at step k,
#: the outputs compared, and a second instance's different start values
STATE_RUNS = {
    "BatteryCircuit": dict(init={"soc0": 0.999}, inputs=_battery_inputs,
                           outs=("v_bus", "soc", "E_in", "E_loss", "E_stored", "i_dump"),
                           other_init={"C_bus": 0.5}),
    "SpEhsa": dict(init={"load_mode": 1}, inputs=_stroke_inputs,
                   outs=("F", "F_stop", "d_belt", "omega_gen", "i_gen", "E_mech", "E_elec", "E_loss"),
                   other_init={"load_mode": 1, "backlash": 0.002}),
}


@pytest.fixture(params=MODELS)
def model(request):
    return request.param


def test_refused_step_leaves_the_state_as_it_was(model, fmi):
    """After a refused step (too many substeps, then a communication point that is not
    the FMU's time) the instance is the one before it: the same step with sane
    arguments gives what a fresh instance gives."""
    run = STATE_RUNS[model]
    ref = Host(model, fmi)
    ref.init(**run["init"])
    ref.set(**run["inputs"](100))
    ref.step(0.0, 1e-3)
    expect = ref.get_many(run["outs"])
    ref.free()
    h = Host(model, fmi)
    h.init(**run["init"])
    h.set(**run["inputs"](100))
    with pytest.raises(FMICallException):
        h.step(0.0, 1e-3 * 100_001 * 10)        # too many substeps: refused before any physics
    with pytest.raises(FMICallException):
        h.step(5e-4, 1e-3)                      # not the FMU's time
    errors = h.messages()
    assert len(errors) == 2 and "internal substeps of" in errors[0] and "shorten the step" in errors[0], errors
    assert errors[1].startswith("doStep at t = 0.0005 s refused: communication point 0.0005 s is not the FMU's"
                                " time 0.0 s"), errors
    h.step(0.0, 1e-3)
    assert h.get_many(run["outs"]) == expect
    h.free()


def _drive(h, k0, k1, model, h_step=1e-3):
    """doStep(k h, h) for k0 <= k < k1 on the model's STATE_RUNS inputs; the compared
    outputs after each step."""
    run = STATE_RUNS[model]
    out = []
    for k in range(k0, k1):
        h.set(**run["inputs"](k))
        h.step(k * h_step, h_step)
        out.append(h.get_many(run["outs"]))
    return out


def test_foreign_or_damaged_state_is_refused(model):
    """deSerializeFMUstate refuses (fmi2Error, one log line saying why) the other FMI
    version's state, a truncated blob, bytes that are no state, and one changed byte
    (the checksum); the instance steps on."""
    a2, a3 = Host(model, 2), Host(model, 3)
    a2.init()
    a3.init()
    blob2 = bytes(a2.fmu.serializeFMUstate(a2.fmu.getFMUstate()))
    blob3 = bytes(a3.fmu.serializeFMUState(a3.fmu.getFMUState()))
    k = len(blob2) // 2
    cases = {
        "other FMI version": (blob3, f"saved by a different build of {model}"),
        "truncated": (blob2[:-8], "bytes, a state of this FMU has"),
        "not a state": (b"\0" * 64, "is not a valid FMU state"),
        "changed byte": (blob2[:k] + bytes([blob2[k] ^ 1]) + blob2[k + 1:], "checksum"),
    }
    for case, (blob, words) in cases.items():
        a2.log.clear()
        with pytest.raises(FMICallException) as e:
            a2.fmu.deSerializeFMUstate(blob)
        assert _status(e) == 3, case
        assert len(a2.messages()) == 1 and words in a2.messages()[0], (case, a2.messages())
    a2.set(**STATE_RUNS[model]["inputs"](0))
    a2.step(0.0, 1e-3)
    a2.free()
    a3.free()


def _state_calls(h):
    """(get a new state, set, free, the FMI call name of set/get/free) of the host's FMI version"""
    f = h.fmu
    if h.fmi == 2:
        return f.getFMUstate, f.setFMUstate, f.freeFMUstate, ("fmi2SetFMUstate", "fmi2GetFMUstate",
                                                               "fmi2FreeFMUstate")
    return f.getFMUState, f.setFMUState, f.freeFMUState, ("fmi3SetFMUState", "fmi3GetFMUState",
                                                          "fmi3FreeFMUState")


def _get_into(h, state):
    """getFMUstate with ``state`` (a pointer) to reuse"""
    if h.fmi == 2:
        h.fmu.fmi2GetFMUstate(h.fmu.component, ctypes.byref(state))
    else:
        h.fmu.fmi3GetFMUState(h.fmu.component, ctypes.byref(state))


def _stepped(model, fmi, name, k1=20):
    """an instance of model after k1 steps of its STATE_RUNS run"""
    h = Host(model, fmi, name=name)
    h.init(**STATE_RUNS[model]["init"])
    _drive(h, 0, k1, model)
    return h


#: (the state's maker, the instance it is handed to)
FOREIGN_PAIRS = [("SpEhsa", "BatteryCircuit"), ("BatteryCircuit", "SpEhsa")]


@pytest.mark.parametrize("maker,target", FOREIGN_PAIRS, ids=["SpEhsa-into-BatteryCircuit",
                                                             "BatteryCircuit-into-SpEhsa"])
def test_another_fmus_state_pointer_is_refused(maker, target, fmi):
    """An in-memory FMU state of the other native FMU handed to setFMUstate, to
    getFMUstate and deSerializeFMUstate as the state to reuse, to serializeFMUstate and
    to freeFMUstate is refused before any of it is read past its header (Error, one log line naming the call and whose state it
    is): the instance keeps its outputs and its serialised state bit for bit and steps
    on as an instance that never saw the pointer; the state is not written, not freed,
    and its maker can still restore it (a 76 kB SpEhsa state written into a 20 kB
    BatteryCircuit one was heap corruption, a BatteryCircuit state set into SpEhsa an
    instance asking for -inf substeps)."""
    a = _stepped(maker, fmi, "a")
    b = _stepped(target, fmi, "b")
    ref = _stepped(target, fmi, "ref")
    get_a, set_a, free_a, _ = _state_calls(a)
    _, set_b, free_b, (set_name, get_name, free_name) = _state_calls(b)
    s = get_a()
    a_blob = bytes((a.fmu.serializeFMUstate if fmi == 2 else a.fmu.serializeFMUState)(s))
    outs, blob = b.get_many(STATE_RUNS[target]["outs"]), _blob(b)
    whose = f"the FMU state was made by model '{maker}', not {target}; "
    serialize_b = b.fmu.serializeFMUstate if fmi == 2 else b.fmu.serializeFMUState
    serialize_name = "fmi2SerializeFMUstate" if fmi == 2 else "fmi3SerializeFMUState"
    deserialize_b = b.fmu.deSerializeFMUstate if fmi == 2 else b.fmu.deserializeFMUState
    cases = [
        (lambda: set_b(s), f"{set_name} refused: {whose}the instance is unchanged"),
        (lambda: free_b(s), f"{free_name} refused: {whose}it is not freed"),
        (lambda: serialize_b(s), f"{serialize_name} refused: {whose}the buffer is unchanged"),
        (lambda: deserialize_b(blob, type(s)(s.value)),     # b's own blob, into a's state
         f"deSerializeFMUstate refused: {whose}the state to reuse and the instance are unchanged"),
    ]
    for call, message in cases:
        b.log.clear()
        with pytest.raises(FMICallException) as e:
            call()
        assert _status(e) == 3 and b.messages() == [message], b.messages()
        assert b.get_many(STATE_RUNS[target]["outs"]) == outs and _blob(b) == blob
    b.log.clear()
    reused = type(s)(s.value)
    with pytest.raises(FMICallException) as e:
        _get_into(b, reused)
    assert _status(e) == 3 and reused.value == s.value
    assert b.messages() == [f"{get_name} refused: {whose}the state to reuse and the instance are unchanged"]
    assert b.get_many(STATE_RUNS[target]["outs"]) == outs and _blob(b) == blob
    assert _drive(b, 20, 30, target) == _drive(ref, 20, 30, target)
    # the maker's state is intact: restored, it gives its blob; freed by its maker
    _drive(a, 20, 25, maker)
    set_a(s)
    assert _blob(a) == a_blob
    free_a(s)
    assert not s.value
    for h in (a, b, ref):
        h.free()


def test_a_python_fmus_state_pointer_is_refused(fmi):
    """A pythonfmu FMU's state (a pointer to a Python object) handed to the native
    SpEhsa's setFMUstate is refused on its first bytes; the instance is unchanged and
    steps on (it was accepted, and once crashed the host)."""
    py = Host("SpEhsa", 2, logging_on=True, path=FMUS / "SpEhsa.fmu")
    py.init()
    s = py.fmu.getFMUstate()
    b = _stepped("SpEhsa", fmi, "b")
    ref = _stepped("SpEhsa", fmi, "ref")
    _, set_b, _, (set_name, _, _) = _state_calls(b)
    outs, blob = b.get_many(STATE_RUNS["SpEhsa"]["outs"]), _blob(b)
    with pytest.raises(FMICallException) as e:
        set_b(type(s)(s.value) if fmi == 2 else ctypes.c_void_p(s.value))
    assert _status(e) == 3
    assert b.messages() == [f"{set_name} refused: the FMU state was not made by this FMU (it does not start with"
                            " SPEHSAst: another FMU's state, a freed one or no state at all); the instance is"
                            " unchanged"], b.messages()
    assert b.get_many(STATE_RUNS["SpEhsa"]["outs"]) == outs and _blob(b) == blob
    assert _drive(b, 20, 30, "SpEhsa") == _drive(ref, 20, 30, "SpEhsa")
    py.fmu.freeFMUstate(s)
    for h in (b, ref, py):
        h.free()


#: a plain C host that loads both native FMI 2.0 FMUs, steps each once and hands each
#: the other's state in every call that takes one; exit 0 when every call was refused
#: (fmi2Error) and each FMU's own state still round trips (run under valgrind below)
CROSS_STATE_HOST = r"""
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include "fmi2Functions.h"

typedef struct {
    void *lib;
    fmi2Component c;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *freeInstance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_;
    fmi2DoStepTYPE *doStep;
    fmi2GetFMUstateTYPE *get;
    fmi2SetFMUstateTYPE *set;
    fmi2FreeFMUstateTYPE *free_;
    fmi2SerializeFMUstateTYPE *serialize;
} Fmu;

static int refused = 0;

static void logger(fmi2ComponentEnvironment e, fmi2String name, fmi2Status s, fmi2String cat, fmi2String msg, ...)
{
    (void)e; (void)cat;
    if (s == fmi2Error)
        refused++;
    printf("%s [%d] %s\n", name, (int)s, msg);
}

#define SYM(f, name) if (!(*(void **)&f = dlsym(u->lib, name))) return 1
static int load(Fmu *u, const char *so, const char *name, const char *guid)
{
    static fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    if (!(u->lib = dlopen(so, RTLD_NOW | RTLD_LOCAL)))
        return 1;
    SYM(u->instantiate, "fmi2Instantiate"); SYM(u->freeInstance, "fmi2FreeInstance");
    SYM(u->setup, "fmi2SetupExperiment"); SYM(u->enter, "fmi2EnterInitializationMode");
    SYM(u->exit_, "fmi2ExitInitializationMode"); SYM(u->doStep, "fmi2DoStep");
    SYM(u->get, "fmi2GetFMUstate"); SYM(u->set, "fmi2SetFMUstate"); SYM(u->free_, "fmi2FreeFMUstate");
    SYM(u->serialize, "fmi2SerializeFMUstate");
    u->c = u->instantiate(name, fmi2CoSimulation, guid, "", &cb, fmi2False, fmi2False);
    if (!u->c || u->setup(u->c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK || u->enter(u->c) != fmi2OK
        || u->exit_(u->c) != fmi2OK || u->doStep(u->c, 0.0, 1e-3, fmi2True) != fmi2OK)
        return 1;
    return 0;
}

int main(int argc, char **argv)
{
    Fmu f[2];
    fmi2FMUstate s[2] = {NULL, NULL}, reuse;
    static char blob[200000];
    int i, bad = 0;
    if (argc != 7 || load(&f[0], argv[1], argv[2], argv[3]) || load(&f[1], argv[4], argv[5], argv[6]))
        return 2;
    for (i = 0; i < 2; i++)
        bad |= f[i].get(f[i].c, &s[i]) != fmi2OK;
    for (i = 0; i < 2; i++) {
        Fmu *u = &f[i];
        fmi2FMUstate other = s[1 - i];
        reuse = other;
        bad |= u->set(u->c, other) != fmi2Error;
        bad |= u->get(u->c, &reuse) != fmi2Error || reuse != other;
        bad |= u->serialize(u->c, other, blob, sizeof blob) != fmi2Error;
        bad |= u->free_(u->c, &reuse) != fmi2Error || reuse != other;
        bad |= u->doStep(u->c, 1e-3, 1e-3, fmi2True) != fmi2OK;
    }
    for (i = 0; i < 2; i++) {
        Fmu *u = &f[i];
        bad |= u->set(u->c, s[i]) != fmi2OK || u->get(u->c, &s[i]) != fmi2OK
               || u->serialize(u->c, s[i], blob, sizeof blob) != fmi2OK;
        bad |= u->free_(u->c, &s[i]) != fmi2OK || s[i] != NULL;
        u->freeInstance(u->c);
    }
    printf("refused %d, bad %d\n", refused, bad);
    return bad || refused != 8 ? 3 : 0;
}
"""


def test_another_fmus_state_in_a_c_host_under_valgrind(tmp_path):
    """Both native FMI 2.0 FMUs in one plain C host, each handed the other's state in
    setFMUstate, getFMUstate (to reuse), serializeFMUstate and freeFMUstate: all eight
    refused with fmi2Error, each FMU's own state then restores and frees, and valgrind
    sees no invalid read or write and no leak of a state (before the header a SpEhsa
    state written into a BatteryCircuit one was an "Invalid write" of 76 kB into 20 kB)."""
    valgrind = require_tool("valgrind", install="apt-get install valgrind")
    gcc = require_tool("gcc")
    src, exe = tmp_path / "cross.c", tmp_path / "cross"
    src.write_text(CROSS_STATE_HOST)
    subprocess.run([gcc, "-std=c99", "-O1", "-g", "-Wall", f"-I{FMI_HEADERS}", str(src), "-o", str(exe), "-ldl"],
                   check=True)
    args = []
    for model in ("SpEhsa", "BatteryCircuit"):
        d = tmp_path / model
        zipfile.ZipFile(native_fmu(model, 2)).extractall(d)
        args += [str(d / "binaries" / "linux64" / f"{model}.so"), model, read_model_description(str(d)).guid]
    r = subprocess.run([valgrind, "--error-exitcode=99", "--leak-check=full", "--errors-for-leak-kinds=definite",
                        str(exe), *args], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, (r.stdout[-3000:], r.stderr[-3000:])
    assert "refused 8, bad 0" in r.stdout and "ERROR SUMMARY: 0 errors" in r.stderr, (r.stdout, r.stderr[-3000:])
    refusals = [line for line in r.stdout.splitlines() if " [3] " in line]
    assert len(refusals) == 8 and all(" refused: the FMU state was made by model '" in m for m in refusals), refusals


# ------------------------------------------------------------------ no Python, platforms

def _binary(model, fmi, platform, suffix):
    return zipfile.ZipFile(native_fmu(model, fmi)).read(f"binaries/{platform}/{model}{suffix}")


@pytest.mark.parametrize("model", MODELS)
def test_linux_binary_needs_libc_libm_glibc_2_17(model, tmp_path):
    require_tool("readelf")
    for fmi, plat in ((2, "linux64"), (3, "x86_64-linux")):
        so = tmp_path / f"{fmi}.so"
        so.write_bytes(_binary(model, fmi, plat, ".so"))
        dyn = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True, check=True).stdout
        needed = set(re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", dyn))
        assert needed <= {"libc.so.6", "libm.so.6"}, needed
        ver = subprocess.run(["readelf", "-V", str(so)], capture_output=True, text=True, check=True).stdout
        versions = {tuple(int(x) for x in v.split(".")) for v in re.findall(r"GLIBC_([0-9.]+)", ver)}
        assert versions and max(versions) <= (2, 17), sorted(versions)


def test_no_build_path_in_any_binary():
    for model in MODELS:
        for fmi in (2, 3):
            zf = zipfile.ZipFile(native_fmu(model, fmi))
            for name in zf.namelist():
                if name.startswith("binaries/"):
                    data = zf.read(name)
                    for mark in (b"/tmp/", b"/work/", b"/root/", b"spehsa_native", b".cache/zig"):
                        assert mark not in data, (name, mark)


def _fmi_functions(fmi):
    """Every function the FMI header declares (FMI2_Export / FMI3_Export lines)."""
    text = (FMI_HEADERS / f"fmi{fmi}Functions.h").read_text()
    return sorted(set(re.findall(rf"FMI{fmi}_Export\s+fmi{fmi}\w+TYPE\s+(fmi{fmi}\w+);", text)))


def _elf_exports(data):
    """(e_machine, e_type, names of defined global dynamic symbols) of an ELF64 LE file."""
    assert data[:4] == b"\x7fELF" and data[4] == 2 and data[5] == 1
    e_type, e_machine = struct.unpack_from("<HH", data, 16)
    shoff = struct.unpack_from("<Q", data, 0x28)[0]
    shentsize, shnum = struct.unpack_from("<HH", data, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize) for i in range(shnum)]
    names = set()
    for s in sections:
        if s[1] == 11:  # SHT_DYNSYM
            strtab = sections[s[6]]
            for k in range(s[5] // 24):
                st_name, st_info, _, st_shndx = struct.unpack_from("<IBBH", data, s[4] + 24 * k)
                if st_shndx != 0 and (st_info >> 4) in (1, 2):
                    end = data.index(b"\0", strtab[4] + st_name)
                    names.add(data[strtab[4] + st_name:end].decode())
    return e_machine, e_type, names


def _macho_exports(data):
    """{cputype: exported names} of a thin or universal 64-bit Mach-O dylib."""
    magic = struct.unpack_from(">I", data)[0]
    if magic == 0xCAFEBABE:
        n = struct.unpack_from(">I", data, 4)[0]
        out = {}
        for i in range(n):
            _, _, off, size, _ = struct.unpack_from(">iIIII", data, 8 + 20 * i)
            out.update(_macho_exports(data[off:off + size]))
        return out
    magic, cputype, _, filetype, ncmds = struct.unpack_from("<IiIII", data)
    assert magic == 0xFEEDFACF and filetype == 6, "not a 64-bit Mach-O dylib"   # MH_DYLIB
    off, names = 32, set()
    for _ in range(ncmds):
        cmd, size = struct.unpack_from("<II", data, off)
        if cmd == 0x2:  # LC_SYMTAB
            symoff, nsyms, stroff, _ = struct.unpack_from("<IIII", data, off + 8)
            for k in range(nsyms):
                strx, ntype, nsect = struct.unpack_from("<IBB", data, symoff + 16 * k)
                if ntype & 0x01 and (ntype & 0x0E) == 0x0E and nsect:  # N_EXT, N_SECT
                    end = data.index(b"\0", stroff + strx)
                    names.add(data[stroff + strx:end].decode().lstrip("_"))
        off += size
    return {cputype: names}


def _macho_slices(data):
    """{cputype: [load command ids]} of a thin or universal 64-bit Mach-O."""
    if struct.unpack_from(">I", data)[0] == 0xCAFEBABE:
        out = {}
        for i in range(struct.unpack_from(">I", data, 4)[0]):
            _, _, off, size, _ = struct.unpack_from(">iIIII", data, 8 + 20 * i)
            out.update(_macho_slices(data[off:off + size]))
        return out
    _, cputype, _, _, ncmds = struct.unpack_from("<IiIII", data)
    off, cmds = 32, []
    for _ in range(ncmds):
        cmd, size = struct.unpack_from("<II", data, off)
        cmds.append(cmd)
        off += size
    return {cputype: cmds}


@pytest.mark.parametrize("model", MODELS)
def test_aarch64_and_macos_binaries_export_every_fmi_function(model):
    for fmi in (2, 3):
        need = set(_fmi_functions(fmi))
        assert len(need) > 40
        machine, etype, names = _elf_exports(_binary(model, fmi, "aarch64-linux", ".so"))
        assert (machine, etype) == (183, 3)                 # EM_AARCH64, ET_DYN
        assert need <= names, sorted(need - names)
        machine, etype, names = _elf_exports(_binary(model, fmi, "linux64" if fmi == 2 else "x86_64-linux",
                                                     ".so"))
        assert (machine, etype) == (62, 3)                  # EM_X86_64
        assert need <= names and all(n.startswith("fmi") for n in names), sorted(names - need)
        if fmi == 2:
            slices = _macho_exports(_binary(model, 2, "darwin64", ".dylib"))
        else:
            slices = {**_macho_exports(_binary(model, 3, "x86_64-darwin", ".dylib")),
                      **_macho_exports(_binary(model, 3, "aarch64-darwin", ".dylib"))}
        assert set(slices) == {0x01000007, 0x0100000C}       # CPU_TYPE_X86_64, CPU_TYPE_ARM64
        for cpu, names in slices.items():
            assert need <= names, (cpu, sorted(need - names))
        # Apple Silicon loads no unsigned code: the arm64 image carries its (ad-hoc)
        # LC_CODE_SIGNATURE, in the universal binary too
        for data in ([_binary(model, 2, "darwin64", ".dylib")] if fmi == 2
                     else [_binary(model, 3, "aarch64-darwin", ".dylib")]):
            assert 0x1D in _macho_slices(data)[0x0100000C]


# ------------------------------------------------------------------ the C host, wine

HOST_SRC = ROOT / "tests" / "c_host" / "fmi2_host.c"


def _host_inputs(model, path, n=1500):
    """The Real inputs of each step (name -> array), written to ``path`` as the host's
    CSV (repr: round-trip exact). BatteryCircuit: 30 +- 20 A at 2 Hz from soc0 0.999,
    through the cut-off; SpEhsa: a 12 mm, 5 Hz stroke sine with its exact velocity."""
    t = np.arange(n) * 1e-3
    if model == "BatteryCircuit":
        cols = {"i_in": 30.0 + 20.0 * np.sin(2 * np.pi * 2 * t)}
    else:
        w = 2 * np.pi * 5.0
        cols = {"x": 0.02 + 0.012 * np.sin(w * t), "v": 0.012 * w * np.cos(w * t)}
    assert list(cols) == HOST_INPUTS[model]
    rows = zip(*cols.values())
    path.write_text("\n".join(",".join(repr(float(x)) for x in r) for r in rows) + "\n")
    return cols


#: the host's -r settings (name -> value) and its -u inputs (the CSV's columns) per model
HOST_PARAMS = {"BatteryCircuit": {"soc0": 0.999}, "SpEhsa": {}}
HOST_INPUTS = {"BatteryCircuit": ["i_in"], "SpEhsa": ["x", "v"]}


def _host_run(model, cmd, fmu_dir, out, cwd=None, env=None, dir_arg=None):
    md = read_model_description(str(fmu_dir))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    sets = [a for name, x in HOST_PARAMS[model].items() for a in ("-r", f"{vr[name]}={x!r}")]
    args = ["-d", dir_arg or str(fmu_dir), "-m", model, "-g", md.guid, "-h", "0.001", *sets,
            "-u", ",".join(str(vr[n]) for n in HOST_INPUTS[model]),
            "-c", "inputs.csv", "-y", ",".join(str(v.valueReference) for v in outs), "-o", out]
    r = subprocess.run(cmd + args, capture_output=True, text=True, cwd=cwd, env=env, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    return np.loadtxt(Path(cwd or ".") / out, delimiter=",", skiprows=1), r


@pytest.fixture(scope="module")
def host_exe(tmp_path_factory):
    """The plain C host, built once by gcc."""
    tmp = tmp_path_factory.mktemp("host")
    exe = tmp / "fmi2_host"
    require_tool("gcc")
    subprocess.run(["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", f"-I{FMI_HEADERS}", str(HOST_SRC),
                    "-o", str(exe), "-ldl"], check=True)
    return exe


@pytest.fixture(scope="module", params=MODELS)
def linux_host_run(request, host_exe, tmp_path_factory):
    """The model's FMI 2.0 FMU in the plain C host (gcc, no preload)."""
    model = request.param
    tmp = tmp_path_factory.mktemp(f"host_{model}")
    fmu_dir = tmp / "fmu"
    zipfile.ZipFile(native_fmu(model, 2)).extractall(fmu_dir)
    _host_inputs(model, tmp / "inputs.csv")
    env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
    data, r = _host_run(model, [str(host_exe)], fmu_dir, "out.csv", cwd=tmp, env=env)
    return model, tmp, fmu_dir, data


def test_plain_c_host_runs_the_linux_binary_without_preload(linux_host_run):
    """Same numbers as FMPy gives for the same FMU, inputs and doStep arguments
    (doStep(k h, h), as the host's -h), to the last bit (the same binary: no tolerance
    is needed, none is allowed); each run reaches its regime (the battery's cut-off,
    the absorber harvesting)."""
    model, tmp, fmu_dir, data = linux_host_run
    cols = _host_inputs(model, tmp / "inputs_again.csv")
    h = Host(model, 2)
    outs = [v.name for v in h.md.modelVariables if v.causality == "output" and v.type == "Real"]
    h.init(**HOST_PARAMS[model], **{name: float(x[0]) for name, x in cols.items()})
    ref = []
    for k in range(len(next(iter(cols.values())))):
        h.set(**{name: float(x[k]) for name, x in cols.items()})
        h.step(k * 0.001, 0.001)
        ref.append([h.get(n) for n in outs])
    h.free()
    ref = np.array(ref)
    assert data.shape == (len(ref), len(outs) + 1)
    if model == "BatteryCircuit":
        assert data[:, 1 + outs.index("i_dump")].max() > 10.0          # through the cut-off
    else:
        assert data[-1, 1 + outs.index("E_elec")] > 0.5                # harvesting
    for j, name in enumerate(outs):
        assert max_rel_diff(data[:, 1 + j], ref[:, j]) == 0.0, name


def test_windows_dll_under_wine_gives_the_linux_numbers(linux_host_run):
    """The Windows build of the same host (x86_64-w64-mingw32-gcc) runs win64/*.dll under
    wine; Windows' libm (UCRT) is not glibc's, so agreement is to round-off (1e-12
    relative), not to the bit."""
    model, tmp, fmu_dir, linux = linux_host_run
    wine = shutil.which("wine64") or shutil.which("wine")
    mingw = shutil.which("x86_64-w64-mingw32-gcc")
    if not (wine and mingw):
        missing = "wine64/wine" if not wine else "x86_64-w64-mingw32-gcc"
        if os.environ.get("SPEHSA_REQUIRE_WINE") == "1":
            pytest.fail(f"SPEHSA_REQUIRE_WINE=1 but {missing} is not installed")
        pytest.skip(f"{missing} is not installed (apt-get install wine64 gcc-mingw-w64-x86-64)")
    exe = tmp / "fmi2_host.exe"
    subprocess.run([mingw, "-std=c99", "-O2", f"-I{FMI_HEADERS}", str(HOST_SRC), "-o", str(exe)], check=True)
    env = dict(os.environ, WINEDEBUG="-all", WINEPREFIX=str(Path.home() / ".wine-spehsa"))
    data, _ = _host_run(model, [wine, str(exe)], fmu_dir, "out_win.csv", cwd=tmp, env=env, dir_arg="fmu")
    assert data.shape == linux.shape
    for j in range(1, data.shape[1]):
        assert max_rel_diff(data[:, j], linux[:, j]) <= 1e-12, j


# ------------------------------------------------------------------ sources, staleness

#: the options docs/native.md gives for building sources/ by hand (FMI 2.0 has no
#: build description; the FMI 3.0 FMU's buildDescription.xml names the same)
DOC_OPTIONS = "-O2 -ffp-contract=off -fvisibility=hidden"


def _source_build(sources, fmi):
    """(source files, -I flags, options) for compiling an extracted FMU's sources/:
    FMI 3.0 as its buildDescription.xml lists them; FMI 2.0 as docs/native.md says
    (every .c file, every directory as an include directory, DOC_OPTIONS)."""
    if fmi == 3:
        sfs = ET.parse(sources / "buildDescription.xml").getroot().find("BuildConfiguration/SourceFileSet")
        assert sfs.get("compilerOptions") == DOC_OPTIONS
        return ([f.get("name") for f in sfs.iter("SourceFile")],
                [f"-I{i.get('name')}" for i in sfs.iter("IncludeDirectory")], sfs.get("compilerOptions"))
    files = sorted(p.relative_to(sources).as_posix() for p in sources.rglob("*.c"))
    assert "src/fmi2Functions.c" in files and not any("fmi3" in f for f in files)
    dirs = sorted({p.parent.relative_to(sources).as_posix() for p in sources.rglob("*.[ch]")})
    return files, [f"-I{d}" for d in dirs], DOC_OPTIONS


@pytest.mark.parametrize("model, fmi", [("SpEhsa", 2), ("BatteryCircuit", 3)])
def test_binary_built_from_the_fmus_own_sources_gives_the_same_numbers(model, fmi, tmp_path):
    """gcc on sources/ alone (as _source_build reads them) and the FMI headers: the FMU
    with that x86_64 Linux binary gives the zig binary's numbers to the last bit, every
    output at every step (BatteryCircuit through the cut-off, SpEhsa onto the end stops).
    Two of the four FMUs (both glue files, both models: a gcc build costs ~5 s here);
    test_sources_of_every_fmu_are_complete covers what the other two would add."""
    src_fmu = native_fmu(model, fmi)
    d = tmp_path / "fmu"
    zipfile.ZipFile(src_fmu).extractall(d)
    files, incs, options = _source_build(d / "sources", fmi)
    so = d / "binaries" / ("linux64" if fmi == 2 else "x86_64-linux") / f"{model}.so"
    so.unlink()
    require_tool("gcc")
    subprocess.run(["gcc", "-std=c99", *options.split(), "-shared", "-fPIC", *incs,
                    f"-I{FMI_HEADERS}", *files, "-o", str(so), "-lm"], cwd=d / "sources", check=True)
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as zf:
        for p in sorted(d.rglob("*")):
            if p.is_file():
                zf.write(p, p.relative_to(d).as_posix())
    if model == "BatteryCircuit":
        start, i_fn, n, h, check = _battery_cases()["cut-off, dump latched"]
        outs = _outputs(model)
        a = _simulate(src_fmu, start, i_fn, n, h, outs)
        b = _simulate(rebuilt, start, i_fn, n, h, outs)
    else:
        params, x_fn, R_load, v_bus, n, check = _spehsa_cases()["end stops"]
        a = _drive_spehsa(src_fmu, fmi, params, x_fn, R_load, v_bus, n)
        b = _drive_spehsa(rebuilt, fmi, params, x_fn, R_load, v_bus, n)
    assert check(b)
    for name in _outputs(model):
        assert max_rel_diff(a[name], b[name]) == 0.0, name


def test_sources_of_every_fmu_are_complete(model, tmp_path):
    """Both FMUs of the model ship the same sources/ but for the FMI glue file, and the
    FMI 3.0 build description names every .c file and every directory of them, with
    the options docs/native.md gives: what the by-hand build of the test above reads."""
    got = {}
    for fmi in (2, 3):
        d = tmp_path / f"fmi{fmi}"
        zipfile.ZipFile(native_fmu(model, fmi)).extractall(d)
        got[fmi] = _source_build(d / "sources", fmi)
    files2, incs2, _ = got[2]
    files3, incs3, options3 = got[3]
    assert [f.replace("fmi2", "fmi3") for f in files2] == sorted(files3)
    assert sorted(incs3) == incs2 and options3 == DOC_OPTIONS
    assert (tmp_path / "fmi2" / "sources" / "include" / "guid.h").is_file()


@pytest.mark.parametrize("model", MODELS)
def test_committed_native_fmus_are_what_the_sources_build(model):
    """Every file but the binaries of the four cross targets is rebuilt and compared
    byte for byte: the description, sources/ (so the GUID, which hashes them), and the
    x86_64 Linux binary, compiled again by zig (the build is reproducible: a fixed
    staging path, no debug information, fixed zip timestamps), and for FMI 2.0 the
    Windows DLL too (its linker stamps a time and a PDB id unless told not to: the one
    cross target where that could break). The other cross binaries are the same
    compiler on the same sources; rebuilding them all costs minutes here
    (`python -m harness build` does)."""
    for fmi in (2, 3):
        targets = ["x86_64-linux-gnu.2.17"] + (["x86_64-windows-gnu"] if fmi == 2 else [])
        fresh = native_build.fmu_entries(model, fmi, targets=targets)
        zf = zipfile.ZipFile(native_fmu(model, fmi))
        committed = {n: zf.read(n) for n in zf.namelist()}
        for name, data in fresh.items():
            assert committed.get(name) == data, (
                f"fmus/native/fmi{fmi}/{model}.fmu: {name} is stale: run `python -m harness build`")
        assert {n for n in committed if not n.startswith("binaries/")} == \
            {n for n in fresh if not n.startswith("binaries/")}
        infos = zf.infolist()
        assert [i.filename for i in infos] == sorted(i.filename for i in infos)
        assert {i.date_time for i in infos} == {(1980, 1, 1, 0, 0, 0)}

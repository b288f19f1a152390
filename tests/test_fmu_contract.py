"""The FMI contract every FMU in fmus/ (Python, and native FMI 2.0 / 3.0 under
fmus/native/) keeps, one suite for all of them:

- FMPy's validator reports nothing;
- every variable has a description; every Real (Float64) one a unit defined in the
  UnitDefinitions; Integer and enumeration variables (switches, counts, flags) are
  dimensionless by their type (FMI 2.0 gives them no unit attribute);
- the GUID is stable: it is the content hash of what the FMU holds, and a rebuild from
  the sources gives the same (Python FMUs rebuilt here; native ones from their
  description and sources, the binaries apart, which do not enter it);
- a saved state replays the same steps bit for bit, through a regime change (the
  battery's cut-off, the absorber's end stop): restored into its own instance (get/set),
  and serialized, into a second instance set up with other parameters (the bytes carry
  the whole instance);
- two instances stepped in turn give what each gives alone;
- reset gives a fresh instance: the same run again, bit for bit;
- parameters each inside its range but refused together by the FMU's cross-parameter
  check are refused wherever parameters take effect: at exitInitializationMode, and in
  a state handed to setFMUstate (the instance then unchanged), with a message naming
  them (Python FMUs: the glue's one hook);
- a value outside a declared min/max (an input at doStep, a parameter at
  exitInitializationMode) gives a non-OK status (discard or error; fatal only where
  pythonfmu can give nothing else, a Python FMU's parameters) and the host lives on
  through freeInstance (run in a child process, so a crash cannot take the test run
  with it).

Physics assertions per FMU stay in the FMU's own test file.
"""

import json
import math
import struct
import subprocess
import sys
import zipfile
import xml.etree.ElementTree as ET

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from harness import build, model_description, native_build

from conftest import FMUS, ROOT

ALL = sorted(FMUS.glob("*.fmu")) + sorted((FMUS / "native").glob("**/*.fmu"))
IDS = [str(p.relative_to(FMUS).with_suffix("")) for p in ALL]
H = 1e-3


# ------------------------------------------------------------------ inputs per model
def _chord(f, k, h):
    """f at step k and its chord slope to step k + 1 (a first-order hold through f)."""
    a, b = f(k * h), f((k + 1) * h)
    return a, (b - a) / h


def inputs(model, k, h=H, variant=0):
    """Input values of step k for a model; ``variant`` 1 is another, smaller motion
    (for two instances that must not give the same numbers)."""
    g = 0.6 if variant else 1.0
    if model == "SpEhsa":
        x, v = _chord(lambda t: 0.02 + g * 0.012 * math.sin(2 * math.pi * 2.0 * t), k, h)
        return {"x": x, "v": v}
    if model == "Motorcycle4Dof":
        zf, dzf = _chord(lambda t: g * 0.02 * math.sin(2 * math.pi * 1.5 * t), k, h)
        zr, dzr = _chord(lambda t: g * 0.02 * math.sin(2 * math.pi * 1.5 * (t - 0.1)), k, h)
        return {"z_road_front": zf, "z_road_rear": zr, "dz_road_front": dzf, "dz_road_rear": dzr,
                "F_shock": g * 300.0 * math.sin(2 * math.pi * 3.0 * k * h)}
    if model == "BatteryCircuit":
        return {"i_in": g * 20.0 * abs(math.sin(7.0 * k * h)) + 1.0}
    if model == "RoadProfile":
        return {}
    raise KeyError(f"no inputs for {model}: add them here")


#: parameters of the instances the tests run (default: the FMU's defaults): SpEhsa with
#: backlash and the extrapolated force output, whose state holds the most
PARAMS = {"SpEhsa": {"output_mode": 2, "backlash": 3e-4}}
#: parameters of the second instance (another state for the same FMU)
VARIANT_PARAMS = {"SpEhsa": {"load_mode": 1}, "Motorcycle4Dof": {"rear_damper": 1},
                  "BatteryCircuit": {"soc0": 0.3}, "RoadProfile": {"seed": 2, "speed": 90.0}}
#: parameters of the state round trip's instance that put a regime change inside the
#: replayed steps 200..700, and the integer output that counts it: the battery cut off
#: at step 499 (nearly full, capacity scaled to 0.1 A.h), the absorber on its end stop
#: at step 579 (a 30 mm stroke under the input sine's 32 mm peak)
THROUGH = {"BatteryCircuit": ({"soc0": 0.98, "Q_nom": 0.1}, "cutoffs"),
           "SpEhsa": (dict(PARAMS["SpEhsa"], stroke=0.03), "stop_hits")}


# ------------------------------------------------------------------ a thin FMI 2 / 3 host
_UNZIPPED = {}


def unzipped(path):
    if path not in _UNZIPPED:
        _UNZIPPED[path] = extract(str(path))
    return _UNZIPPED[path]


class Instance:
    """One FMU instance through FMPy's low-level classes, FMI 2.0 or 3.0."""

    def __init__(self, path, name="contract", params=None, start=None, init=True, logging=False):
        self.md = md = read_model_description(str(path))
        self.fmi3 = md.fmiVersion.startswith("3")
        self.model = md.coSimulation.modelIdentifier
        self.vars = {v.name: v for v in md.modelVariables}
        self.outputs = [v for v in md.modelVariables if v.causality == "output"]
        cls = FMU3Slave if self.fmi3 else FMU2Slave
        token = md.instantiationToken if self.fmi3 else md.guid     # FMPy calls both guid
        self.fmu = cls(guid=token, unzipDirectory=unzipped(path), modelIdentifier=self.model, instanceName=name)
        self.fmu.instantiate(loggingOn=logging)
        self.t = 0.0
        self.params = dict(PARAMS.get(self.model, {}) if params is None else params)
        self.start = dict(start if start is not None else inputs(self.model, 0))
        if init:
            self.initialise()

    def initialise(self):
        if self.fmi3:
            self.fmu.enterInitializationMode(startTime=0.0)
        else:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        self.set({**self.params, **self.start})
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def set(self, values):
        f = self.fmu
        for name, value in values.items():
            v = self.vars[name]
            vr = [v.valueReference]
            if v.type in ("Real", "Float64"):
                (f.setFloat64 if self.fmi3 else f.setReal)(vr, [float(value)])
            elif self.fmi3 and v.type == "Enumeration":
                f.setInt64(vr, [int(value)])
            elif self.fmi3:
                f.setInt32(vr, [int(value)])
            else:
                f.setInteger(vr, [int(value)])

    def get_outputs(self):
        """Every output, Reals by their bits."""
        f, row = self.fmu, []
        for v in self.outputs:
            vr = [v.valueReference]
            if v.type in ("Real", "Float64"):
                row.append(struct.pack("<d", (f.getFloat64 if self.fmi3 else f.getReal)(vr)[0]))
            elif self.fmi3:
                row.append((f.getInt64 if v.type == "Enumeration" else f.getInt32)(vr)[0])
            else:
                row.append(f.getInteger(vr)[0])
        return tuple(row)

    def value(self, name):
        """The current value of one Real or Integer variable."""
        f, v = self.fmu, self.vars[name]
        vr = [v.valueReference]
        if v.type in ("Real", "Float64"):
            return (f.getFloat64 if self.fmi3 else f.getReal)(vr)[0]
        return (f.getInt32 if self.fmi3 else f.getInteger)(vr)[0]

    def step(self, h=H):
        if self.fmi3:
            self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        else:
            self.fmu.doStep(self.t, h)
        self.t += h

    def run(self, k0, k1, variant=0):
        rows = []
        for k in range(k0, k1):
            self.set(inputs(self.model, k, variant=variant))
            self.step()
            rows.append(self.get_outputs())
        return rows

    # state
    def get_state(self):
        return self.fmu.getFMUState() if self.fmi3 else self.fmu.getFMUstate()

    def set_state(self, s):
        (self.fmu.setFMUState if self.fmi3 else self.fmu.setFMUstate)(s)

    def serialize(self, s):
        return (self.fmu.serializeFMUState if self.fmi3 else self.fmu.serializeFMUstate)(s)

    def deserialize(self, blob):
        return (self.fmu.deserializeFMUState if self.fmi3 else self.fmu.deSerializeFMUstate)(blob)

    def free_state(self, s):
        (self.fmu.freeFMUState if self.fmi3 else self.fmu.freeFMUstate)(s)

    def reset(self):
        self.fmu.reset()
        self.initialise()

    def free(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def _model(path):
    return read_model_description(str(path)).coSimulation.modelIdentifier


# ------------------------------------------------------------------ description
@pytest.mark.parametrize("fmu", ALL, ids=IDS)
def test_validator_reports_nothing(fmu):
    assert validate_fmu(str(fmu)) == []


@pytest.mark.parametrize("fmu", ALL, ids=IDS)
def test_every_variable_has_a_description_and_a_unit_or_is_dimensionless_by_type(fmu):
    md = read_model_description(str(fmu))
    defined = {u.name for u in md.unitDefinitions}
    assert md.modelVariables, "no variables"
    for v in md.modelVariables:
        assert v.description and v.description.strip(), f"{v.name} has no description"
        if v.type in ("Real", "Float64"):
            assert v.unit in defined, f"{v.name}: unit {v.unit!r} is not in the UnitDefinitions"
        else:
            assert v.type in ("Integer", "Int32", "Int64", "Enumeration", "Boolean"), (v.name, v.type)
            assert v.unit is None or v.unit in defined, v.name
    cs = md.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    if not md.fmiVersion.startswith("3"):
        assert not cs.needsExecutionTool
        with zipfile.ZipFile(fmu) as zf:
            root = ET.fromstring(zf.read("modelDescription.xml"))
        assert root.find("ModelStructure/InitialUnknowns") is not None


def _guid(path):
    md = read_model_description(str(path))
    return md.instantiationToken if md.fmiVersion.startswith("3") else md.guid


@pytest.mark.parametrize("fmu", ALL, ids=IDS)
def test_guid_is_the_content_hash_and_a_rebuild_gives_the_same(fmu, tmp_path):
    model = _model(fmu)
    with zipfile.ZipFile(fmu) as zf:
        entries = {n: zf.read(n) for n in zf.namelist() if not n.endswith("/")}
    guid = _guid(fmu)
    xml = entries.pop("modelDescription.xml").replace(guid.encode(), model_description.PLACEHOLDER_GUID.encode())
    if fmu.parent.parent.name == "native":
        fmi = int(fmu.parent.name[-1])
        sources = {n: b for n, b in entries.items() if n.startswith("sources/") and n != "sources/include/guid.h"}
        assert model_description.content_guid(xml, sources) == guid
        # the sources and description the build would write now hash to the same GUID
        # (test_native_fmu.py checks that the committed binaries are what they compile to)
        srcs = native_build._sources(model, fmi)
        fresh = {f"sources/{k}": v for k, v in srcs.items()}
        if fmi == 3:
            fresh["sources/buildDescription.xml"] = native_build.build_description(model, fmi, srcs)
        assert model_description.content_guid(native_build.description(model, fmi), fresh) == guid
    else:
        assert model_description.content_guid(xml, entries) == guid
        assert _guid(build.build_model(model, tmp_path)) == guid, \
            f"fmus/{fmu.name} is not what the sources build: run `python -m harness build`"


# ------------------------------------------------------------------ behaviour
@pytest.mark.parametrize("serialize", [False, True], ids=["get-set", "serialized"])
@pytest.mark.parametrize("fmu", ALL, ids=IDS)
def test_state_round_trip_replays_bit_for_bit(fmu, serialize):
    """Saved at step 200, the state replays steps 200..700 (``THROUGH``: across a regime
    change): set back into the same instance, or serialized and set into a second
    instance that was initialised with other parameters and inputs."""
    model = _model(fmu)
    params, counter = THROUGH.get(model, (None, None))
    s = Instance(fmu, "state", params=params)
    other = None
    try:
        s.run(0, 200)
        state = s.get_state()
        t = s.t
        before = s.value(counter) if counter else None
        first = s.run(200, 700)
        after = s.value(counter) if counter else None
        if serialize:
            blob = s.serialize(state)
            s.free_state(state)
            assert len(blob) > 0
            other = Instance(fmu, "other", params=VARIANT_PARAMS[model], start=inputs(model, 0, variant=1))
            other.run(0, 50, variant=1)
            state = other.deserialize(blob)
            other.set_state(state)
            other.t = t
            again = other.run(200, 700)
            other.free_state(state)
        else:
            s.set_state(state)
            s.t = t
            again = s.run(200, 700)
            s.free_state(state)
    finally:
        s.free()
        if other is not None:
            other.free()
    assert first == again
    assert first[0] != first[-1], "the outputs do not move: the replay proves nothing"
    if counter:
        assert after > before, f"{counter} did not change in the replayed steps: no regime was crossed"


@pytest.mark.parametrize("fmu", ALL, ids=IDS)
def test_two_instances_are_independent(fmu):
    model = _model(fmu)
    pb = VARIANT_PARAMS[model]
    alone = []
    for name, params, variant in (("alone_a", None, 0), ("alone_b", pb, 1)):
        s = Instance(fmu, name, params=params, start=inputs(model, 0, variant=variant))
        try:
            alone.append(s.run(0, 300, variant))
        finally:
            s.free()
    a = Instance(fmu, "a")
    b = Instance(fmu, "b", params=pb, start=inputs(model, 0, variant=1))
    try:
        ra, rb = [], []
        for k in range(300):
            ra += a.run(k, k + 1)
            rb += b.run(k, k + 1, variant=1)
    finally:
        a.free()
        b.free()
    assert ra == alone[0] and rb == alone[1]
    assert ra != rb


@pytest.mark.parametrize("fmu", ALL, ids=IDS)
def test_reset_gives_a_fresh_instance(fmu):
    s = Instance(fmu, "reset")
    try:
        first = s.run(0, 200)
        s.reset()
        again = s.run(0, 200)
    finally:
        s.free()
    assert again == first


# ------------------------------------------------------------------ bad values
def _outside(v):
    """A value beyond the declared max (or below the min) of a variable."""
    if v.max is not None:
        hi = float(v.max)
        return hi + max(1.0, abs(hi))
    lo = float(v.min)
    return lo - max(1.0, abs(lo))


def _bad_cases():
    cases = []
    for path, id_ in zip(ALL, IDS):
        md = read_model_description(str(path))
        bounded = [v for v in md.modelVariables if v.type in ("Real", "Float64")
                   and (v.min is not None or v.max is not None)]
        for causality in ("input", "parameter"):
            v = next((v for v in bounded if v.causality == causality), None)
            if v is not None:
                cases.append(pytest.param(path, causality, v.name, _outside(v), id=f"{id_}-{v.name}"))
    return cases


CHILD = r"""
import json, sys
sys.path.insert(0, {tests!r})
sys.path.insert(0, {root!r})
from pathlib import Path
from fmpy.fmi1 import FMICallException
from test_fmu_contract import Instance, inputs
path, causality, name, value = Path({path!r}), {causality!r}, {name!r}, {value!r}
out = {{"refused": False}}
s = Instance(path, "bad", params={{name: value}} if causality == "parameter" else None, init=False)
try:
    s.initialise()
    if causality == "input":
        s.run(0, 5)
        s.set({{name: value}})
        s.step()
except FMICallException as e:
    out["refused"], out["status"] = True, int(e.status)
s.fmu.freeInstance()
out["alive"] = True
print(json.dumps(out))
"""


@pytest.mark.parametrize("fmu,causality,name,value", _bad_cases())
def test_a_value_outside_its_declared_range_is_refused_and_the_host_lives(fmu, causality, name, value):
    code = CHILD.format(tests=str(ROOT / "tests"), root=str(ROOT), path=str(fmu), causality=causality,
                        name=name, value=value)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, f"the host died ({r.returncode}): {r.stderr[-2000:]}"
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["refused"], f"{name} = {value!r} was accepted"
    allowed = {2, 3}           # discard (a refused step) or error
    if causality == "parameter" and fmu.parent == FMUS:
        # pythonfmu 0.7.0 ignores what exit_initialization_mode returns: a Python FMU can
        # refuse there only by raising, which its binary reports as fmi2Fatal (the
        # instance is then freed without the double release, as checked here)
        allowed.add(4)
    assert out["status"] in allowed, f"status {out['status']}, expected one of {sorted(allowed)}"
    assert out["alive"]


# ------------------------------------------------------------------ cross-parameter rules
#: per Python FMU, parameters each inside its range that its cross_check refuses
#: together, and the words the refusal must name
CROSS = {
    "SpEhsa": ({"K_i": 0.05}, ("K_i", "K_gen", "create energy")),
    "BatteryCircuit": ({"V_rec": 14.5}, ("V_rec", "V_max", "hysteresis")),
    "Motorcycle4Dof": ({"cg_from_rear": 1.5}, ("cg_from_rear", "wheelbase")),
    "RoadProfile": ({"n_min": 3.0}, ("n_min", "n_max")),
}

CROSS_CHILD = r"""
import json, sys
sys.path.insert(0, {tests!r})
sys.path.insert(0, {root!r})
from pathlib import Path
from fmpy.fmi1 import FMICallException
from test_fmu_contract import Instance
path, bad = Path({path!r}), {bad!r}
out = {{}}
s = Instance(path, "cross_init", params=bad, init=False, logging=True)
try:
    s.initialise()
    out["init"] = 0
except FMICallException as e:
    out["init"] = int(e.status)
s.fmu.freeInstance()
g = Instance(path, "cross_state", logging=True)
g.run(0, 50)
good, t = g.get_state(), g.t
blob = json.loads(g.serialize(good).decode("utf-8"))
blob["vars"].update(bad)
edited = g.deserialize(json.dumps(blob).encode("utf-8"))
ref = g.run(50, 80)
g.set_state(good)
g.t = t
print("--- setFMUstate", flush=True)
try:
    g.set_state(edited)
    out["state"] = 0
except FMICallException as e:
    out["state"] = int(e.status)
out["unchanged"] = g.run(50, 80) == ref
g.free()
out["alive"] = True
print(json.dumps(out))
"""


def test_every_python_fmu_has_a_cross_parameter_case():
    assert set(CROSS) == {_model(p) for p in ALL if p.parent == FMUS}


@pytest.mark.parametrize("fmu", [p for p in ALL if p.parent == FMUS], ids=lambda p: p.stem)
def test_parameters_refused_together_are_refused_at_initialisation_and_in_a_state(fmu):
    """The cross-parameter hook runs wherever parameters take effect: a set each inside
    its range that the FMU's cross_check refuses is refused at exitInitializationMode
    and, written into a saved state, by setFMUstate, which leaves the instance as it was
    (the run from the good state replays bit for bit); each time the message names the
    parameters, and the host lives through freeInstance."""
    bad, words = CROSS[_model(fmu)]
    code = CROSS_CHILD.format(tests=str(ROOT / "tests"), root=str(ROOT), path=str(fmu), bad=bad)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, f"the host died ({r.returncode}): {r.stderr[-2000:]}"
    out = json.loads(r.stdout.strip().splitlines()[-1])
    at_init, at_state = r.stdout.split("--- setFMUstate")
    # pythonfmu ignores exitInitializationMode's return value: the glue raises (fmi2Fatal,
    # the host kept alive); setFMUstate likewise
    assert out["init"] == 4 and out["state"] == 4, out
    for text, where in ((at_init, "parameters refused"), (at_state, "setFMUstate refused")):
        line = next((ln for ln in text.splitlines() if where in ln), "")
        assert line and all(w in line for w in words), (where, words, text[-1500:])
    assert out["unchanged"] and out["alive"]


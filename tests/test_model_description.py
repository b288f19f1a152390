"""The model descriptions as an FMI host reads them: default experiment, ModelStructure
dependencies (established by experiment), enumerations, display units, and the FMI 2.0
and FMI 3.0 dialects of harness/model_description.py agreeing variable by variable."""

import importlib
import io
import math
import zipfile
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from harness import build, system
from harness import model_description as md
from harness.fmi_host import Slave
from harness.motion import chord_velocity

MODELS = tuple(build.MODELS)
FMU = {m: build.FMUS / f"{m}.fmu" for m in MODELS}
CS3 = {"canHandleVariableCommunicationStepSize": True, "canGetAndSetFMUState": True,
       "canSerializeFMUState": True}


def slave_class(model):
    return getattr(importlib.import_module(f"fmu_src.{model}"), model)


def _by_name(fmu):
    return {v.name: v for v in read_model_description(str(fmu)).modelVariables}


# --- DefaultExperiment --------------------------------------------------------------

@pytest.mark.parametrize("model", MODELS)
def test_fmpy_defaults_step_at_1_ms(model):
    """simulate_fmu with no arguments takes the DefaultExperiment: 0..1 s in 1000 steps of
    1 ms (without it FMPy would pick 2 ms for 1 s; over more than 1000 steps it doubles
    the step, hence stopTime 1 s)."""
    steps = []
    res = simulate_fmu(str(FMU[model]), step_finished=lambda t, rec: steps.append(t) or True)
    t = res["time"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(1.0, abs=1e-12)
    assert len(t) == 1001 and np.allclose(np.diff(t), 1e-3, rtol=0, atol=1e-12)
    assert len(steps) == 1000
    for name in res.dtype.names:
        assert np.all(np.isfinite(res[name])), name


def test_ssp_default_experiment_and_step():
    """The SSP: start 0, stop 60 s, the 1 ms step in libcosim's annotation (what
    harness.system.read takes), and each embedded FMU steps at 1 ms by default."""
    with zipfile.ZipFile(system.SSP) as zf:
        root = ET.fromstring(zf.read("SystemStructure.ssd"))
        fmus = {n: zf.read(n) for n in zf.namelist() if n.endswith(".fmu")}
    de = root.find("{%s}DefaultExperiment" % system._NS["ssd"])
    assert float(de.get("startTime")) == 0.0 and float(de.get("stopTime")) == 60.0
    step = root.find(".//{%s}FixedStepAlgorithm" % system._NS["osp"])
    assert float(step.get("baseStepSize")) == 1e-3
    assert system.read()[2] == 1e-3
    assert len(fmus) == 3
    for name, data in fmus.items():
        mde = ET.fromstring(zipfile.ZipFile(io.BytesIO(data)).read("modelDescription.xml"))
        e = mde.find("DefaultExperiment")
        assert (float(e.get("startTime")), float(e.get("stopTime")), float(e.get("stepSize"))) == (0.0, 1.0, 1e-3), name


# --- value references ------------------------------------------------------------

@pytest.mark.parametrize("model", MODELS)
def test_value_references_are_the_ones_pythonfmu_assigns(model):
    """The generator numbers the variables as pythonfmu registers them on an instance of
    the slave, and the committed FMU carries those numbers."""
    inst = slave_class(model)(instance_name="vr")
    registered = {v.name: v.value_reference for v in inst.vars.values()}
    generated = {v.name: v.value_reference for v in md.variables(slave_class(model))}
    assert generated == registered
    assert {n: v.valueReference for n, v in _by_name(FMU[model]).items()} == registered


def test_a_renumbering_by_pythonfmu_is_refused():
    with zipfile.ZipFile(FMU["SpEhsa"]) as zf:
        xml = zf.read("modelDescription.xml")
    md.check_pythonfmu(xml, slave_class("SpEhsa"))
    root = ET.fromstring(xml)
    a, b = list(root.iter("ScalarVariable"))[:2]
    va, vb = a.get("valueReference"), b.get("valueReference")
    a.set("valueReference", vb)
    b.set("valueReference", va)
    with pytest.raises(ValueError, match="pythonfmu declares"):
        md.check_pythonfmu(ET.tostring(root), slave_class("SpEhsa"))


# --- ModelStructure: direct feedthrough at communication points -----------------------

def _inputs(model, k):
    """Input values at step k: a moving operating point of each FMU."""
    s = math.sin(0.05 * k)
    return {
        "SpEhsa": {"x": 0.02 + 0.01 * s, "v": 0.3 * math.cos(0.05 * k), "R_load": 5.0, "v_bus": 12.0},
        "Motorcycle4Dof": {"z_road_front": 0.01 * s, "z_road_rear": 0.008 * s, "dz_road_front": 0.1 * s,
                           "dz_road_rear": 0.08 * s, "F_shock": 300.0 * s},
        "BatteryCircuit": {"i_in": 1.0 + 0.5 * s},
        "RoadProfile": {},
    }[model]


FEEDTHROUGH_CASES = [("SpEhsa", {}), ("SpEhsa", {"load_mode": 1, "output_mode": 0}),
                     ("SpEhsa", {"load_mode": 2, "output_mode": 2}), ("Motorcycle4Dof", {}),
                     ("Motorcycle4Dof", {"rear_damper": 1}), ("BatteryCircuit", {}), ("RoadProfile", {})]


@pytest.mark.parametrize("model,params", FEEDTHROUGH_CASES, ids=[f"{m}-{p}" for m, p in FEEDTHROUGH_CASES])
def test_output_dependencies_hold_by_experiment(model, params):
    """Set an input, read every output without stepping: an output changes only if the
    FMU's ModelStructure lists that input in its dependencies (right after
    initialisation and after 40 steps), and every listed one does change."""
    mdesc = read_model_description(str(FMU[model]))
    declared = {u.variable.name: {d.name for d in u.dependencies} for u in mdesc.outputs}
    assert all(u.dependencies is not None for u in mdesc.outputs), "dependencies not declared"
    outputs = sorted(declared)
    inputs = [v.name for v in mdesc.modelVariables if v.causality == "input"]
    s = Slave(FMU[model], "feedthrough", params=params, start_values=_inputs(model, 0))
    try:
        for k in (0, 40):
            while s.t < k * 1e-3 - 1e-12:
                s.set(_inputs(model, round(s.t / 1e-3)))
                s.step(1e-3)
            before = {n: s.get(n) for n in outputs}
            for name in inputs:
                old = s.get(name)
                changed = set()
                for new in (old * 1.5 + 0.01, old * 0.5 - 0.003):
                    s.set({name: new})
                    changed |= {n for n in outputs if s.get(n) != before[n]}
                s.set({name: old})
                assert {n for n in outputs if name in declared[n]} <= changed, (k, name)
                assert {n for n in changed if name not in declared[n]} == set(), (k, name)
    finally:
        s.free()


# --- ModelStructure: initial unknowns ----------------------------------------------

#: second operating points, so that a dependency hidden at the defaults shows
INITIAL_BASES = {
    "SpEhsa": [{}, {"x": -0.004, "v": 0.3, "load_mode": 2, "backlash": 1e-3}],
    "Motorcycle4Dof": [{}, {"rear_damper": 1, "z_road_front": 0.01, "F_shock": 200.0}],
    "BatteryCircuit": [{}, {"soc0": 0.9, "P_aux_nom": 20.0, "i_in": 2.0}],
    "RoadProfile": [{}, {"mode": 1, "x_obstacle": 0.0, "speed": 20.0}],
}


def _initialised(cls, values):
    """A slave object of ``cls`` initialised as pythonfmu's binary does it; None if the
    values are refused."""
    s = cls(instance_name="initial")
    for k, v in values.items():
        setattr(s, k, v)
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    try:
        s.exit_initialization_mode()
    except ValueError:
        return None
    return s


def _nudged(value, integer):
    if integer:
        return [value + 1, value - 1]
    if value == 0.0:
        return [1e-3, -1e-3]
    return [value * 1.01, value * 0.99]


@pytest.mark.parametrize("model", MODELS)
def test_initial_unknown_dependencies_hold_by_experiment(model):
    """Change one known of Initialization Mode (an input or a parameter) at a time: an
    initial unknown changes only if the FMU's InitialUnknowns list that known (no list:
    every known); at two operating points. Every known is exercised at least once."""
    cls = slave_class(model)
    mdesc = read_model_description(str(FMU[model]))
    declared = {u.variable.name: (None if u.dependencies is None else {d.name for d in u.dependencies})
                for u in mdesc.initialUnknowns}
    knowns = [v for v in mdesc.modelVariables if v.causality in ("input", "parameter")]
    table = {p.name: p for p in cls.TABLE}
    exercised = set()
    for base in INITIAL_BASES[model]:
        ref = _initialised(cls, base)
        assert ref is not None, base
        start = {n: ref.vars[vr].getter() for n, vr in
                 ((v.name, v.valueReference) for v in mdesc.modelVariables)}
        unknown_vr = {v.name: v.valueReference for v in mdesc.modelVariables if v.name in declared}
        for known in knowns:
            old = base.get(known.name, start[known.name])
            for new in _nudged(old, known.type == "Integer"):
                p = table.get(known.name)
                if p is not None and p.check(new) is not None:
                    continue
                s = _initialised(cls, {**base, known.name: new})
                if s is None:
                    continue
                exercised.add(known.name)
                for name, vr in unknown_vr.items():
                    if declared[name] is not None and known.name not in declared[name]:
                        assert s.vars[vr].getter() == ref.vars[vr].getter(), (base, known.name, new, name)
    assert exercised == {k.name for k in knowns}


@pytest.mark.parametrize("model", MODELS)
def test_calculated_parameters_read_only_their_declared_parameters(model):
    """The parameters each calculated parameter's getter reads (traced) are among its
    declared dependencies."""
    cls = slave_class(model)
    mdesc = read_model_description(str(FMU[model]))
    declared = {u.variable.name: u.dependencies for u in mdesc.initialUnknowns}

    class Traced(dict):
        def __getitem__(self, key):
            read.add(key)
            return super().__getitem__(key)

    s = cls(instance_name="trace")
    for v in mdesc.modelVariables:
        if v.causality != "calculatedParameter":
            continue
        read = set()
        s.parameters = lambda: Traced({p.name: getattr(s, p.name) for p in cls.TABLE})
        s.vars[v.valueReference].getter()
        assert declared[v.name] is not None, v.name
        assert read and read <= {d.name for d in declared[v.name]}, v.name


# --- enumerations -----------------------------------------------------------------

SWITCHES = {"SpEhsa": ("load_mode", "efficiency_model", "output_mode"), "RoadProfile": ("mode", "road_class"),
            "Motorcycle4Dof": ("rear_damper", "rear_stops"), "BatteryCircuit": ("dump_latch",)}


@pytest.mark.parametrize("model", MODELS)
def test_switches_are_integers_with_their_range_in_fmi2_and_enumerations_in_fmi3(model, tmp_path):
    """FMI 2.0: Integer with min/max (libcosim ignores FMI 2.0 Enumerations); FMI 3.0:
    an Enumeration whose items cover min..max, named and described."""
    cls = slave_class(model)
    params = {p.name: p for p in cls.TABLE}
    v2 = _by_name(FMU[model])
    (tmp_path / "modelDescription.xml").write_bytes(md.fmi3(cls, {"modelIdentifier": model, **CS3}))
    v3 = _by_name(tmp_path)
    for name in SWITCHES[model]:
        p = params[name]
        assert p.items is not None, name
        assert v2[name].type == "Integer" and (int(v2[name].min), int(v2[name].max)) == (p.lo, p.hi)
        assert v3[name].type == "Enumeration" and v3[name].declaredType.name == name
        items = v3[name].declaredType.items
        assert [int(i.value) for i in items] == list(range(p.lo, p.hi + 1))
        assert all(i.name and i.description for i in items)
    enums = {p.name for p in cls.TABLE if p.items is not None}
    assert enums == set(SWITCHES[model])


def _sine(n=60, h=1e-3):
    t = np.arange(n + 1) * h
    x = 0.02 + 0.01 * np.sin(2 * np.pi * 3.0 * t)
    v = np.append(chord_velocity(x, h), 0.0)
    sig = np.zeros(n + 1, dtype=[("time", float), ("x", float), ("v", float), ("R_load", float), ("v_bus", float)])
    sig["time"], sig["x"], sig["v"], sig["R_load"], sig["v_bus"] = t, x, v, 5.0, 12.0
    return sig


def test_fmpy_sets_output_mode_with_the_meaning_of_its_items():
    """FMPy start_values reach the FMU: F is F_end (item "end"), F_mean ("mean"), or
    2 F_mean_k - F_mean_(k-1) ("extrapolated")."""
    runs = {k: simulate_fmu(str(FMU["SpEhsa"]), stop_time=0.06, input=_sine(), start_values={"output_mode": k},
                            output=["F", "F_end", "F_mean"]) for k in (0, 1, 2)}
    r0, r1, r2 = runs[0], runs[1], runs[2]
    assert np.array_equal(r0["F"], r0["F_end"]) and np.array_equal(r1["F"], r1["F_mean"])
    assert np.allclose(r2["F"][2:], 2 * r2["F_mean"][2:] - r2["F_mean"][1:-1], rtol=1e-12, atol=1e-9)
    assert np.max(np.abs(r1["F_mean"] - r1["F_end"])) > 1.0     # the three really differ
    assert np.array_equal(r0["F_mean"], r1["F_mean"]) and np.array_equal(r1["F_mean"], r2["F_mean"])


def test_fmpy_sets_the_road_class_and_mode():
    """ISO 8608: one class up is four times Gd, twice the height (the same phases);
    mode 3 is flat."""
    b = simulate_fmu(str(FMU["RoadProfile"]), start_values={"road_class": 2}, output=["z_front"])
    c = simulate_fmu(str(FMU["RoadProfile"]), start_values={"road_class": 3}, output=["z_front"])
    flat = simulate_fmu(str(FMU["RoadProfile"]), start_values={"mode": 3}, output=["z_front"])
    assert np.max(np.abs(b["z_front"])) > 1e-3
    assert np.allclose(c["z_front"], 2.0 * b["z_front"], rtol=1e-12, atol=1e-15)
    assert np.all(flat["z_front"] == 0.0)


def test_libcosim_sees_and_sets_every_switch():
    """libcosim lists each switch as an Integer (an FMI 2.0 Enumeration it would drop) and
    an initial value reaches the FMU: output_mode 0 gives F = F_end, 1 gives F = F_mean."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    for model, names in SWITCHES.items():
        ex = CosimExecution.from_step_size(1_000_000)
        idx = ex.add_local_slave(CosimLocalSlave(fmu_path=str(FMU[model]), instance_name=f"sw_{model}"))
        types = {v.name.decode(): v.type for v in ex.slave_variables(idx)}
        for name in names:
            assert types.get(name) == CosimVariableType.INTEGER.value, (model, name)
    forces = {}
    for mode in (0, 1):
        ex = CosimExecution.from_step_size(1_000_000)
        idx = ex.add_local_slave(CosimLocalSlave(fmu_path=str(FMU["SpEhsa"]), instance_name=f"om{mode}"))
        vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
        obs = CosimObserver.create_last_value()
        assert ex.add_observer(obs)
        assert ex.integer_initial_value(idx, vr["output_mode"], mode)
        assert ex.real_initial_value(idx, vr["v"], 0.3)
        assert ex.simulate_until(10_000_000)
        forces[mode] = obs.last_real_values(idx, [vr["F"], vr["F_end"], vr["F_mean"]])
    F, F_end, F_mean = forces[0]
    assert F == F_end and F != F_mean
    F, F_end, F_mean = forces[1]
    assert F == F_mean and F != F_end


# --- display units ------------------------------------------------------------------

MM = {"SpEhsa": ("x", "stroke", "backlash", "d_belt"),
      "Motorcycle4Dof": ("x_shock", "x_fork", "fork_travel", "sag_front", "stroke_rear", "sag_rear",
                         "preload_front", "preload_rear", "wheel_travel_rear")}


@pytest.mark.parametrize("model", tuple(MM))
def test_strokes_display_in_mm_and_stay_in_m(model):
    with zipfile.ZipFile(FMU[model]) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    unit_m = next(u for u in root.iter("Unit") if u.get("name") == "m")
    assert [(d.get("name"), float(d.get("factor"))) for d in unit_m.iter("DisplayUnit")] == [("mm", 1000.0)]
    vs = _by_name(FMU[model])
    for name in MM[model]:
        assert (vs[name].unit, vs[name].displayUnit) == ("m", "mm"), name
    assert {n for n, v in vs.items() if v.displayUnit} == set(MM[model])


def test_fmpy_converts_a_start_value_given_in_mm():
    res = simulate_fmu(str(FMU["SpEhsa"]), stop_time=0.002, start_values={"x": (25.0, "mm")}, output=["x"])
    assert res["x"][0] == pytest.approx(0.025, rel=1e-15)


def test_the_speed_is_in_km_per_h():
    """The vehicle speed's unit is km/h already (a contract): hosts show it as it is; its
    Unit says how it converts to SI."""
    v = _by_name(FMU["RoadProfile"])["speed"]
    assert v.unit == "km/h" and v.displayUnit is None
    with zipfile.ZipFile(FMU["RoadProfile"]) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    base = next(u for u in root.iter("Unit") if u.get("name") == "km/h").find("BaseUnit")
    assert (base.get("m"), base.get("s"), float(base.get("factor"))) == ("1", "-1", 1 / 3.6)


# --- the two dialects ---------------------------------------------------------------

def _fmi3_dir(model, tmp_path):
    d = tmp_path / model
    d.mkdir()
    (d / "modelDescription.xml").write_bytes(md.fmi3(slave_class(model), {"modelIdentifier": model, **CS3},
                                                     log_categories=[("logStatusError", "errors")]))
    return d


@pytest.mark.parametrize("model", MODELS)
def test_fmi3_description_validates(model, tmp_path):
    """FMPy validates it against the FMI 3.0 schema and its structure rules."""
    assert validate_fmu(str(_fmi3_dir(model, tmp_path))) == []


@pytest.mark.parametrize("model", MODELS)
def test_fmi2_and_fmi3_descriptions_agree_variable_by_variable(model, tmp_path):
    """What issue 9 needs to swap one FMU for the other: name, value reference, causality,
    variability, unit, display unit, start, min/max, description; and the same
    ModelStructure, the DefaultExperiment, the model attributes."""
    m2 = read_model_description(str(FMU[model]))
    m3 = read_model_description(str(_fmi3_dir(model, tmp_path)))
    v3 = {v.name: v for v in m3.modelVariables}
    assert v3.pop("time").causality == "independent"
    assert [v.name for v in m2.modelVariables] == list(v3)
    kinds = {"Real": {"Float64"}, "Integer": {"Int32", "Enumeration"}}
    for a in m2.modelVariables:
        b = v3[a.name]
        assert b.type in kinds[a.type], a.name
        for field in ("valueReference", "causality", "variability", "unit", "displayUnit", "description"):
            assert getattr(a, field) == getattr(b, field), (a.name, field)
        for field in ("start", "min", "max"):
            x, y = getattr(a, field), getattr(b, field)
            assert (x is None) == (y is None) and (x is None or float(x) == float(y)), (a.name, field)

    def structure(m):
        return {kind: [(u.variable.valueReference,
                        None if u.dependencies is None else sorted(d.valueReference for d in u.dependencies))
                       for u in getattr(m, kind)] for kind in ("outputs", "initialUnknowns")}
    assert structure(m2) == structure(m3)
    for field in ("startTime", "stopTime", "stepSize"):
        assert getattr(m2.defaultExperiment, field) == getattr(m3.defaultExperiment, field)
    for field in ("modelName", "description", "author", "version", "license"):
        assert getattr(m2, field) == getattr(m3, field)


def test_content_guid_follows_the_content():
    xml = md.fmi2(slave_class("SpEhsa"), {"modelIdentifier": "SpEhsa"})
    a = md.stamp_guid(xml, {"binaries/x.so": b"1"})
    assert a == md.stamp_guid(xml, {"binaries/x.so": b"1"})
    assert a != md.stamp_guid(xml, {"binaries/x.so": b"2"})
    assert md.PLACEHOLDER_GUID.encode() not in a
    with pytest.raises(ValueError):
        md.stamp_guid(a, {})


# --- declarations the generator refuses ---------------------------------------------

def _fake(table=(), variables=(), **attrs):
    return type("Fake", (), {"TABLE": table, "VARIABLES": variables, **attrs})


@pytest.mark.parametrize("make,match", [
    (lambda P, V: _fake((P("a", 1.0, "furlong", "d", "s"),)), "unit 'furlong'"),
    (lambda P, V: _fake((P("a", 1.0, "s", "d", "s", display_unit="mm"),)), "display unit 'mm' is not defined on 's'"),
    (lambda P, V: _fake((P("a", 0, "1", "d", "s", 0, 2, kind="integer", items=(("x", "y"),)),)), "1 items"),
    (lambda P, V: _fake((P("a", 0, "1", "d", "s", 0, 1, kind="integer", items=(("x", "y"), ("x", "z"))),)),
     "unique"),
    (lambda P, V: _fake((P("a", 1.0, "m", "", "s"),)), "no description"),
    (lambda P, V: _fake(variables=(V("y", "output", "m", "d"),), FEEDTHROUGH={"y": ("nope",)}), "FEEDTHROUGH"),
    (lambda P, V: _fake(variables=(V("y", "output", "m", "d"),), INITIAL_DEPENDENCIES={"z": ()}),
     "INITIAL_DEPENDENCIES"),
])
def test_generator_refuses_what_a_description_cannot_say(make, match):
    from fmu_src.fmi.slave import Var
    from fmu_src.params_table import Param
    with pytest.raises(ValueError, match=match):
        md.fmi2(make(Param, Var), {"modelIdentifier": "Fake"})

"""SpEhsa as an FMI citizen: build reproducibility, its GUID, its interface, its
refusals and warnings. (What every FMU keeps, validator, units, state, instances,
reset, out-of-range values: tests/test_fmu_contract.py.)"""

import math
import shutil
import zipfile

import pytest
from fmpy import read_model_description

from harness import build
from harness.fmi_host import FmiError, Slave

ALL_FMUS = sorted(build.FMUS.glob("*.fmu"))


def test_interface_contract(spehsa_fmu):
    """The names, causalities and units other FMUs and users' models rely on."""
    md = read_model_description(str(spehsa_fmu))
    v = {x.name: x for x in md.modelVariables}
    contract = {
        "x": ("input", "m"), "v": ("input", "m/s"), "R_load": ("input", "Ohm"), "v_bus": ("input", "V"),
        "F": ("output", "N"), "omega_gen": ("output", "rad/s"), "u_gen": ("output", "V"),
        "i_gen": ("output", "A"), "P_elec": ("output", "W"), "P_mech": ("output", "W"),
        "E_mech": ("output", "J"), "E_elec": ("output", "J"), "E_loss": ("output", "J"),
        "i_dc": ("output", "A"), "m_eq": ("calculatedParameter", "kg"),
        "c_eq_comp": ("calculatedParameter", "N.s/m"), "c_eq_ext": ("calculatedParameter", "N.s/m"),
    }
    for name, (caus, unit) in contract.items():
        assert v[name].causality == caus, name
        assert v[name].unit == unit, name
    for name in ("r_pp", "k_ec", "k_mul", "eta_pp", "eta_ec", "eta_mul", "J_pl", "J_pp", "J_ec",
                 "J_mul", "J_gen", "K_gen", "K_i", "R_i", "L_i", "R_comp", "R_ext", "T_cu", "f_vi",
                 "backlash", "stroke", "load_mode", "V_f", "efficiency_model"):
        assert v[name].causality == "parameter", name


def _entries(path):
    with zipfile.ZipFile(path) as zf:
        return {n: zf.read(n) for n in zf.namelist()}


def test_build_is_reproducible_and_fmus_are_fresh(tmp_path):
    """Two builds give byte-identical files, and fmus/ holds what fmu_src/ builds
    (a stale committed FMU fails here: run `python -m harness build`)."""
    a = build.build_all(tmp_path / "a")
    b = build.build_all(tmp_path / "b")
    for fa, fb in zip(a, b):
        assert fa.read_bytes() == fb.read_bytes(), fa.name
        committed = build.FMUS / fa.name
        assert committed.exists(), f"{fa.name} not committed in fmus/"
        assert _entries(committed) == _entries(fa), f"fmus/{fa.name} is stale: rebuild it"


def test_guid_changes_only_with_the_model(tmp_path, monkeypatch):
    src = tmp_path / "fmu_src"
    shutil.copytree(build.SRC, src, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(build, "SRC", src)
    g1 = read_model_description(str(build.build_model("SpEhsa", tmp_path / "1"))).guid
    g2 = read_model_description(str(build.build_model("SpEhsa", tmp_path / "2"))).guid
    assert g1 == g2
    friction = src / "sp_ehsa" / "friction.py"
    friction.write_text(friction.read_text() + "\n# a changed model\n")
    g3 = read_model_description(str(build.build_model("SpEhsa", tmp_path / "3"))).guid
    assert g3 != g1


def _sine_inputs(k, h=1e-3):
    w = 2 * math.pi * 2.0
    x0 = 0.02 + 0.012 * math.sin(w * k * h)
    x1 = 0.02 + 0.012 * math.sin(w * (k + 1) * h)
    return x0, (x1 - x0) / h


OUTS = ["F", "P_elec", "E_mech", "E_elec", "E_loss", "i_gen", "omega_gen", "u_gen", "d_belt"]


def _run(slave, k0, k1, h=1e-3):
    inp = slave.port(["x", "v"])
    out = slave.port(OUTS)
    rows = []
    for k in range(k0, k1):
        inp.set(_sine_inputs(k, h))
        slave.step(h)
        rows.append(out.get())
    return rows


@pytest.mark.parametrize("name,unit,value", [("x", "m", math.nan), ("v", "m/s", math.inf), ("v", "m/s", -math.inf)])
def test_non_finite_input_is_refused_with_a_message(spehsa_fmu, name, unit, value):
    """Refused at the step it is sent for, as not finite (not for a range or anything
    else), naming the input; the instance then steps on."""
    s = Slave(spehsa_fmu, "bad")
    try:
        _run(s, 0, 10)
        s.set({name: value})
        with pytest.raises(FmiError) as e:
            s.step(1e-3)
        assert str(e.value).endswith(f" s refused: input {name} = {value!r} {unit} is not finite"), str(e.value)
        # nothing was advanced: valid input continues normally, with finite outputs
        s.set(dict(zip(("x", "v"), _sine_inputs(10))))
        s.step(1e-3)
        assert all(math.isfinite(s.get(n)) for n in OUTS)
    finally:
        s.free()


@pytest.mark.parametrize("h", [0.0, -1e-3])
def test_non_positive_step_is_refused(spehsa_fmu, h):
    s = Slave(spehsa_fmu, "badstep")
    try:
        with pytest.raises(FmiError) as e:
            s.step(h)
        assert str(e.value).endswith(f"refused: communication step size = {h!r} s refused: must be finite and > 0")
    finally:
        s.free()


_R_LOAD_RANGE = " Ohm is out of range (0, 1e+09] (load_mode 1; 1e+09 Ohm is an open circuit)"


@pytest.mark.parametrize("params,inputs,needle", [
    ({"load_mode": 1}, {"R_load": 0.0}, "R_load = 0.0" + _R_LOAD_RANGE),
    ({"load_mode": 1}, {"R_load": 1e12}, "R_load = 1000000000000.0" + _R_LOAD_RANGE),
    ({"load_mode": 1}, {"R_load": math.nan}, "R_load = nan" + _R_LOAD_RANGE),
    ({"load_mode": 2}, {"v_bus": -1.0}, "v_bus = -1.0 V is out of range [0, 1000] (load_mode 2)"),
])
def test_bad_mode_inputs_are_refused(spehsa_fmu, params, inputs, needle):
    """The input of the load mode in use, outside the range that mode takes, is refused
    at the step naming it, its value and the whole range (the message in full)."""
    s = Slave(spehsa_fmu, "badmode", params=params)
    try:
        s.set(inputs)
        with pytest.raises(FmiError) as e:
            s.step(1e-3)
        assert str(e.value).endswith("doStep at t = 0.0 s refused: input " + needle), str(e.value)
    finally:
        s.free()


@pytest.mark.parametrize("R_load", [1e-6, 10.0, 1e9])
def test_energy_audit_holds_up_to_the_largest_accepted_load(spehsa_fmu, R_load):
    """From a short (1 uOhm) to the largest R_load accepted (1e9 Ohm, open terminals):
    E_mech = E_elec + E_loss + E_stored within 0.1 % of E_mech over 3 s of a 10 mm, 1 Hz
    sine. (Far above 1e9 the electrical pole is so fast that the audit drifts, which is
    why larger values are refused.)"""
    from harness.drive import drive
    from harness.motion import Sine
    names = ("E_mech", "E_elec", "E_loss", "E_stored")
    r = drive(Sine(0.01, 1.0, 0.02), 3.0, 1e-3, params={"load_mode": 1}, outputs=names,
              inputs={"R_load": R_load}, fmu=spehsa_fmu, name="audit")
    e_mech = r["E_mech"][-1]
    # a floor even on open terminals: the Coulomb friction on the generator shaft alone
    # dissipates T_cu G x (rotor travel) = 0.0327 * 675 * (3 cycles x 40 mm) = 2.65 J
    assert e_mech > 0.0327 * 675.0 * 0.12
    audit = e_mech - r["E_elec"][-1] - r["E_loss"][-1] - r["E_stored"][-1]
    assert abs(audit) < 1e-3 * e_mech


def _out_of_range(name, text):
    """The refusal of parameter ``name`` sent as ``text``: its unit and its range as
    the table documents them (the README tables)."""
    from fmu_src.sp_ehsa.params import TABLE
    p = {q.name: q for q in TABLE}[name]
    unit = "" if p.unit == "1" else f" {p.unit}"
    return f"{name} = {text}{unit} is out of range {p.range_text()}"


@pytest.mark.parametrize("params,needle", [
    ({"R_comp": -1.0}, _out_of_range("R_comp", "-1.0")),
    ({"R_i": 0.0}, _out_of_range("R_i", "0.0")),
    ({"eta_mul": 1.2}, _out_of_range("eta_mul", "1.2")),
    ({"eta_pp": 0.0}, _out_of_range("eta_pp", "0.0")),
    ({"r_pp": 0.0}, _out_of_range("r_pp", "0.0")),
    ({"J_gen": -1e-5}, _out_of_range("J_gen", "-1e-05")),
    ({"load_mode": 5}, _out_of_range("load_mode", "5")),
    ({"T_cu": math.nan}, "T_cu = nan is not a finite number"),
    ({"K_i": 0.05}, "K_i = 0.05 N.m/A is below K_gen = 0.098 V.s/rad: the machine would create energy"),
])
def test_bad_parameter_is_refused_at_initialisation(spehsa_fmu, params, needle):
    """Refused at exitInitializationMode for its own reason alone (the message in full):
    out of its range, not a number, or against another parameter (the cross check)."""
    with pytest.raises(FmiError) as e:
        Slave(spehsa_fmu, "badparam", params=params)
    assert str(e.value).endswith("): parameters refused: " + needle), str(e.value)


def test_leaving_the_stroke_is_warned_once_per_excursion(spehsa_fmu):
    s = Slave(spehsa_fmu, "stops")
    try:
        inp = s.port(["x", "v"])
        h = 1e-3
        w = 2 * math.pi
        for k in range(3000):  # 3 cycles reaching 4 mm beyond both ends
            x0 = 0.02 + 0.024 * math.sin(w * k * h)
            x1 = 0.02 + 0.024 * math.sin(w * (k + 1) * h)
            inp.set((x0, (x1 - x0) / h))
            s.step(h)
        warnings = [m for st, m in s.messages if st == 1 and "stroke left" in m]
        assert len(warnings) == 6
        assert s.get("stop_hits") == 6
        assert any("full compression" in m for m in warnings)
        assert any("full extension" in m for m in warnings)
    finally:
        s.free()


def test_long_step_is_warned_once(spehsa_fmu):
    s = Slave(spehsa_fmu, "longstep")
    try:
        s.step(5e-3)
        s.step(5e-3)
        msgs = [m for st, m in s.messages if st == 1 and "h_warn" in m]
        assert len(msgs) == 1
    finally:
        s.free()


def test_input_ranges_are_declared_where_the_slaves_check_them():
    """A host sees in the model description the input ranges the slaves enforce:
    SpEhsa R_load in [0, 1e9] (0 itself refused, see above), v_bus in [0, 1 kV], x in
    [-1, 2] m and v in [-100, 100] m/s (the physical envelope, docs/hosts.md "Error
    rules"); BatteryCircuit i_in >= 0 (the bridge only delivers current)."""
    from fmu_src.SpEhsa import R_LOAD_MAX, V_BUS_MAX, V_MAX, X_MAX, X_MIN
    spehsa = {v.name: v for v in read_model_description(str(build.FMUS / "SpEhsa.fmu")).modelVariables}
    assert float(spehsa["R_load"].min) == 0.0 and float(spehsa["R_load"].max) == R_LOAD_MAX
    assert float(spehsa["v_bus"].min) == 0.0 and float(spehsa["v_bus"].max) == V_BUS_MAX == 1e3
    assert (float(spehsa["x"].min), float(spehsa["x"].max)) == (X_MIN, X_MAX) == (-1.0, 2.0)
    assert (float(spehsa["v"].min), float(spehsa["v"].max)) == (-V_MAX, V_MAX) == (-100.0, 100.0)
    bat = {v.name: v for v in read_model_description(str(build.FMUS / "BatteryCircuit.fmu")).modelVariables}
    assert float(bat["i_in"].min) == 0.0

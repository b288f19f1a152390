"""Nothing a host sends may crash it, create energy or fail silently.

Each crash reproducer runs in a child process (a crash then fails the test instead of
killing pytest) through FMPy with the stock pythonfmu 0.7.0 binary of the committed
FMUs: refused parameters then freeInstance, truncated and foreign state blobs, huge
inputs, reading outputs after a refusal. The rules themselves are docs/hosts.md,
"Error rules"; each is checked here with the message the host sees.
"""

import json
import math
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from fmpy import read_model_description

from conftest import require_tool
from harness.fmi_host import FmiError, Slave
from test_exit_c_host import valgrind_records

ROOT = Path(__file__).resolve().parent.parent
FMUS = ROOT / "fmus"
NAMES = ("SpEhsa", "BatteryCircuit", "RoadProfile", "Motorcycle4Dof")

# ---------------------------------------------------------------- child processes
PRELUDE = """
import ctypes, gc, math, sys
sys.path.insert(0, {root!r})
from fmpy import read_model_description, extract
from fmpy.fmi2 import FMU2Slave
import tempfile
def open_fmu(name):
    d = extract({fmus!r} + "/" + name + ".fmu", unzipdir=tempfile.mkdtemp())
    md = read_model_description(d)
    vr = {{v.name: v.valueReference for v in md.modelVariables}}
    types = {{v.name: v.type for v in md.modelVariables}}
    return d, md, vr, types
def new(d, md, k=0):
    f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="i%d" % k, fmiCallLogger=None)
    f.instantiate(loggingOn=True, callbacks=None)
    return f
def setv(f, vr, types, name, value):
    if types[name] == "Integer":
        f.setInteger([vr[name]], [int(value)])
    else:
        f.setReal([vr[name]], [float(value)])
def status_of(call, *a):
    try:
        call(*a)
        return 0
    except Exception as e:
        return getattr(e, "status", -1)
"""


def run_child(body, timeout=600):
    """Run ``body`` after PRELUDE in a fresh interpreter; (returncode, stdout, stderr)."""
    code = PRELUDE.format(root=str(ROOT), fmus=str(FMUS)) + textwrap.dedent(body)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    return r.returncode, r.stdout, r.stderr


def assert_clean(rc, out, err):
    assert rc == 0, f"child died with {rc}:\nstdout: {out[-2000:]}\nstderr: {err[-3000:]}"


# ---------------------------------------------------------------- 1. no crash
def test_refused_parameter_then_free_200_instances():
    """stroke = 0 refused on every 10th of 200 instances, each freed (crashed 6 of 6
    runs before: the instance's Python objects were released twice, and the cyclic
    collector met them). Every refusal is fmi2Fatal with the message naming stroke;
    the others run and free normally."""
    rc, out, err = run_child("""
        d, md, vr, types = open_fmu("SpEhsa")
        refused = 0
        for k in range(200):
            f = new(d, md, k)
            f.setupExperiment(startTime=0.0)
            f.enterInitializationMode()
            if k % 10 == 0:
                setv(f, vr, types, "stroke", 0.0)
            st = status_of(f.exitInitializationMode)
            if k % 10 == 0:
                assert st == 4, st
                refused += 1
                # reading after the refusal is safe: parameters as set, outputs 0
                assert f.getReal([vr["stroke"]]) == [0.0]
                assert f.getReal([vr["F"]]) == [0.0]
            else:
                assert st == 0, st
                f.doStep(0.0, 1e-3)
                f.terminate()
            f.freeInstance()
            # the collector is what meets an instance released twice (it sits in a
            # reference cycle: its variables' getters): main's build crashed here 3/3
            if k % 10 == 0:
                gc.collect()
        print("refused", refused)
    """)
    assert_clean(rc, out, err)
    assert "refused 20" in out
    # FMPy's default logger prints what the FMU logged: the reason, once per refusal
    assert out.count("[ERROR] parameters refused: stroke = 0.0 m is out of range [0.001, 1]\n") == 20


def test_bad_state_blobs_are_refused_and_the_host_survives():
    """A truncated blob (aborted 3 of 10 runs before), bytes that are no JSON, a
    SpEhsa blob given to BatteryCircuit, valid JSON with stroke = -1 or NaN content, a
    state outside the envelope, every physics number -1 (negative losses), a negative
    count: each setFMUstate is fmi2Fatal with its own reason logged (checked case by
    case: a refusal for another reason fails), the instance is unchanged (it steps on
    exactly as an untouched twin) and frees cleanly."""
    rc, out, err = run_child("""
        import json
        d, md, vr, types = open_fmu("SpEhsa")
        db, mdb, vrb, typesb = open_fmu("BatteryCircuit")
        def started(dd, mm, k):
            f = new(dd, mm, k)
            f.setupExperiment(startTime=0.0)
            f.enterInitializationMode()
            f.exitInitializationMode()
            return f
        for rep in range(10):
            a, twin = started(d, md, 2 * rep), started(d, md, 2 * rep + 1)
            for f in (a, twin):
                f.setReal([vr["x"], vr["v"]], [0.02, 0.05]); f.doStep(0.0, 1e-3)
            blob = bytes(a.serializeFMUstate(a.getFMUstate()))
            bad = {"truncated": blob[: len(blob) // 2], "no json": b"\\xff\\xfe not json", "a list": b"[1, 2]"}
            for label, name, value in (("stroke -1", "stroke", -1.0), ("stroke nan", "stroke", float("nan"))):
                s2 = json.loads(blob); s2["vars"][name] = value; bad[label] = json.dumps(s2).encode()
            s3 = json.loads(blob); s3["physics"]["u"] = float("nan"); bad["u nan"] = json.dumps(s3).encode()
            s4 = json.loads(blob); s4["physics"]["x"] = 5.0; bad["x 5"] = json.dumps(s4).encode()
            s5 = json.loads(blob); s5["model"] = "BatteryCircuit"; bad["model"] = json.dumps(s5).encode()
            s7 = json.loads(blob); del s7["guid"]; bad["no guid"] = json.dumps(s7).encode()
            s6 = json.loads(blob)        # every physics number -1: books no run can reach
            s6["physics"] = {k: (-1.0 if isinstance(v, float) else
                                 {e: -1.0 for e in v} if isinstance(v, dict) else v)
                             for k, v in s6["physics"].items()}
            bad["all -1"] = json.dumps(s6).encode()
            s8 = json.loads(blob); s8["physics"]["stop_hits"] = -3; bad["stop_hits -3"] = json.dumps(s8).encode()
            for label, b in bad.items():
                print("CASE", label, flush=True)      # FMPy's logger prints the refusal after it
                st = a.deSerializeFMUstate(b)            # never fails: bytes are only read
                assert status_of(a.setFMUstate, st) == 4
                a.freeFMUstate(st)
            # the foreign blob in the other FMU
            bc = started(db, mdb, 100 + rep)
            print("CASE foreign", flush=True)
            st = bc.deSerializeFMUstate(blob)
            assert status_of(bc.setFMUstate, st) == 4
            bc.freeFMUstate(st)
            bc.doStep(0.0, 1e-3)
            bc.terminate(); bc.freeInstance()
            # the refused instance is unchanged
            outs = [vr[n] for n in ("F", "E_mech", "E_elec", "omega_gen")]
            for f in (a, twin):
                f.setReal([vr["x"], vr["v"]], [0.02005, 0.05]); f.doStep(1e-3, 1e-3)
            assert a.getReal(outs) == twin.getReal(outs), (a.getReal(outs), twin.getReal(outs))
            for f in (a, twin):
                f.terminate(); f.freeInstance()
            gc.collect()
        print("survived")
    """)
    assert_clean(rc, out, err)
    assert "survived" in out
    # each blob refused for its own reason: the first log line after its marker, every time
    refusal = "[ERROR] setFMUstate refused: "
    expected = {
        "truncated": "the state blob (", "no json": "the state blob (11 bytes) is not a valid FMU state: ",
        "a list": "the state blob is a JSON list, not an FMU state; the instance is unchanged",
        "stroke -1": "parameter stroke = -1.0 m is out of range [0.001, 1]; the instance is unchanged",
        "stroke nan": "parameter stroke = nan is not a finite number; the instance is unchanged",
        "u nan": "state u = nan is not finite; the instance is unchanged",
        "x 5": "its physics state is outside the envelope: x_end = 5.0 m left its envelope [-2, 2.04] m (the stroke"
               " at the end of the step's hold x + v h, 2 m past an end stop); the instance is unchanged",
        "model": "the FMU state belongs to model 'BatteryCircuit', not SpEhsa; the instance is unchanged",
        "no guid": "the FMU state carries no guid: it was not saved by this build of SpEhsa; the instance is"
                   " unchanged",
        "all -1": "state E_elec = -1.0 J is out of range [0, inf) (it only ever grows from 0); the instance is"
                  " unchanged",
        "stop_hits -3": "state stop_hits = -3 is out of range [0, inf) (a count since start); the instance is"
                        " unchanged",
        "foreign": "the FMU state belongs to model 'SpEhsa', not BatteryCircuit; the instance is unchanged",
    }
    sections = out.split("CASE ")[1:]
    seen = {}
    for section in sections:
        label, _, rest = section.partition("\n")
        seen[label] = seen.get(label, 0) + 1
        first = rest.splitlines()[0] if rest else ""
        assert first.startswith(refusal + expected[label]), (label, first)
        if label == "truncated":
            assert "bytes) is not a valid FMU state: " in first, first
    assert seen == dict.fromkeys(expected, 10), seen


def test_a_refused_set_changes_nothing_and_a_nan_start_time_is_refused():
    """setReal of (x, stroke) after initialisation: stroke is a fixed parameter, so the
    call is refused (fmi2Fatal, message naming stroke) and x keeps its value: every
    value is checked before any is stored (the FMU then steps as an untouched twin).
    setupExperiment with a NaN or infinite start time is refused naming the value.
    Both instances free cleanly."""
    rc, out, err = run_child("""
        d, md, vr, types = open_fmu("SpEhsa")
        def started(k):
            f = new(d, md, k)
            f.setupExperiment(startTime=0.0)
            f.enterInitializationMode()
            f.exitInitializationMode()
            f.setReal([vr["x"], vr["v"]], [0.02, 0.05]); f.doStep(0.0, 1e-3)
            return f
        a, twin = started(0), started(1)
        assert status_of(a.setReal, [vr["x"], vr["stroke"]], [0.031, 0.05]) == 4
        outs = [vr[n] for n in ("F", "E_mech", "E_elec", "omega_gen")]
        for f in (a, twin):
            f.setReal([vr["v"]], [0.05]); f.doStep(1e-3, 1e-3)
        assert a.getReal(outs) == twin.getReal(outs), (a.getReal(outs), twin.getReal(outs))
        for k, t0 in enumerate((float("nan"), float("inf"))):
            g = new(d, md, 10 + k)
            assert status_of(lambda: g.setupExperiment(startTime=t0)) == 4
            g.freeInstance()
        for f in (a, twin):
            f.terminate(); f.freeInstance()
        gc.collect()
        print("survived")
    """)
    assert_clean(rc, out, err)
    assert "survived" in out
    for needle in ("parameter stroke cannot be set after initialisation",
                   "start time = nan s refused", "start time = inf s refused"):
        assert needle in out, needle


def test_huge_inputs_and_reads_after_refusals_never_crash():
    """x or v = 1e300 (accepted before, then inf energies, a getter raising, the next
    getReal segfaulting): refused at doStep with fmi2Discard naming the input and its
    envelope; every output still reads finite afterwards; unknown value references
    and setting an output are fmi2Fatal and the instance still frees."""
    rc, out, err = run_child("""
        d, md, vr, types = open_fmu("SpEhsa")
        reals = [v.valueReference for v in md.modelVariables if v.type == "Real"]
        for k, (name, value) in enumerate([("x", 1e300), ("v", 1e300), ("v", -1e300), ("x", -1e300)]):
            f = new(d, md, k)
            f.setupExperiment(startTime=0.0); f.enterInitializationMode(); f.exitInitializationMode()
            f.doStep(0.0, 1e-3)
            f.setReal([vr[name]], [value])
            assert status_of(f.doStep, 1e-3, 1e-3) == 2          # fmi2Discard
            assert all(math.isfinite(x) for x in f.getReal(reals))
            assert status_of(f.getReal, [10_000]) == 4
            assert status_of(f.setReal, [vr["F"]], [1.0]) == 4
            assert all(math.isfinite(x) for x in f.getReal(reals))
            f.setReal([vr["x"], vr["v"]], [0.02, 0.0])
            f.doStep(1e-3, 1e-3)
            f.terminate(); f.freeInstance(); gc.collect()
        print("survived")
    """)
    assert_clean(rc, out, err)
    assert "survived" in out
    assert "refused: input x = 1e+300 m is out of range [-1, 2] (at most 1 m past the end stops" in out
    assert "refused: input x = -1e+300 m is out of range [-1, 2] (at most 1 m past the end stops" in out
    assert "refused: input v = 1e+300 m/s is out of range [-100, 100] (no suspension moves at 100 m/s)" in out
    assert "refused: input v = -1e+300 m/s is out of range [-100, 100] (no suspension moves at 100 m/s)" in out
    assert "value reference 10000 is not a Real variable" in out
    assert "F is an output and cannot be set" in out


# ---------------------------------------------------------------- 5. value references
#: value references of every variable as released (the committed model descriptions
#: before any variable was added): they must never move
PINNED = {
    "SpEhsa": "r_pp r_pl k_ec k_mul eta_pp eta_ec eta_mul J_pl J_pp J_ec J_mul J_gen K_gen K_i R_i L_i R_comp"
              " R_ext V_f T_cu f_vi omega_eps k_c c_c backlash stroke k_stop c_stop load_mode efficiency_model"
              " output_mode h_max h_warn x v R_load v_bus F F_end F_mean F_stop omega_gen u_gen i_gen i_dc"
              " P_elec P_mech E_mech E_elec E_loss E_stored E_gear E_fric E_copper d_belt stop_hits m_eq"
              " c_eq_comp c_eq_ext",
    "BatteryCircuit": "C_bus Q_nom soc0 R_0 R_1 C_1 R_s V_max V_rec dump_latch V_dump R_slope R_dump P_aux_nom"
                      " V_lvd V_lvd_on h_int R_src i_in v_bus v_batt u_oc v_1 soc i_batt i_dump i_aux v_set"
                      " P_in P_batt P_dump P_aux E_in E_batt E_dump E_aux E_loss E_stored charge_open aux_on"
                      " cutoffs h_couple_max tau_bus",
    "RoadProfile": "mode road_class seed speed wheelbase n_min n_max waviness length dx ramp x_obstacle"
                   " bump_length bump_height cleat_length cleat_height z_front z_rear dz_front dz_rear s delay"
                   " sigma_z dx_grid",
    "Motorcycle4Dof": "m_body J_body m_wheel_front m_wheel_rear wheelbase cg_from_rear g k_tyre_front k_tyre_rear"
                      " c_tyre_front c_tyre_rear fork_angle k_fork c_fork_comp c_fork_ext fork_travel sag_front"
                      " k_stop_front c_stop_front leverage_ratio k_rear stroke_rear sag_rear rear_damper"
                      " c_oil_comp c_oil_ext rear_stops k_stop_rear c_stop_rear h_max max_depth max_depth_dir"
                      " v_eps z_road_front z_road_rear dz_road_front dz_road_rear F_shock x_shock v_shock"
                      " a_body z_body pitch dz_body pitch_rate z_wheel_front z_wheel_rear x_fork v_fork"
                      " F_tyre_front F_tyre_rear contact_front contact_rear F_spring_rear F_oil P_front E_front"
                      " P_tyre E_tyre P_rear E_rear E_stop W_road W_shock E_mech E_residual preload_front"
                      " preload_rear F_tyre_front_static F_tyre_rear_static wheel_rate_front wheel_rate_rear"
                      " wheel_travel_rear zeta_rear_comp zeta_rear_ext zeta_front_comp zeta_front_ext",
}


@pytest.mark.parametrize("name", NAMES)
def test_value_references_never_move(name):
    """Every released variable keeps its value reference (0, 1, 2, ... in the pinned
    order) in the committed FMU; anything new comes after them."""
    md = read_model_description(str(FMUS / f"{name}.fmu"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    pinned = PINNED[name].split()
    assert [vr[n] for n in pinned] == list(range(len(pinned)))
    assert all(r >= len(pinned) for n, r in vr.items() if n not in pinned)


def test_a_later_release_goes_after_every_released_variable():
    """The declaration order is append-only: a parameter of release 1 added to the
    table's front still gets a value reference after all release-0 variables."""
    from fmu_src.params_table import Param
    from fmu_src.SpEhsa import SpEhsa

    class Later(SpEhsa):
        TABLE = [Param("new_param", 1.0, "1", "added later", "test", 0.0, 2.0, release=1)] + list(SpEhsa.TABLE)
        VARIABLES = SpEhsa.VARIABLES

    names = [d.name for d in Later.declarations()]
    assert names[:-1] == PINNED["SpEhsa"].split() and names[-1] == "new_param"


# ---------------------------------------------------------------- 3. divergence is loud
def test_a_diverging_coupled_system_fails_instead_of_printing_1e30():
    """FMPy's simulate_ssp on the SSP at its default 10 ms step used to finish "OK"
    with F = 1.7e30 N and x_shock = 4.9e24 m: the Jacobi loop through the belt diverges
    at that step. Now a doStep is refused (fmi2Discard) and FMPy raises; at 1 ms the
    same system runs through with every force below 200 kg at 50 g (1e5 N, a tenth of
    the envelope; the start from the table's x = 20 mm, not the sag, gives 29 kN)."""
    rc, out, err = run_child("""
        from fmpy.ssp.simulation import simulate_ssp
        ssp = {root!r} + "/systems/MotorcycleEhsa.ssp"
        try:
            r = simulate_ssp(ssp, stop_time=1.0, step_size=1e-2)
            print("finished", float(abs(r["absorber.F"]).max()))
        except Exception as e:
            print("raised:", e)
        r = simulate_ssp(ssp, stop_time=0.3, step_size=1e-3)
        print("fine", float(abs(r["absorber.F"]).max()), float(abs(r["bike.x_shock"]).max()))
    """.replace("{root!r}", repr(str(ROOT))))
    assert_clean(rc, out, err)
    assert "raised:" in out and "discard" in out.lower(), out[-2000:]
    line = [ln for ln in out.splitlines() if ln.startswith("fine")][0]
    F_max, x_max = map(float, line.split()[1:])
    assert F_max < 1e5 and x_max < 0.05


#: per FMU: parameters (in range), warm-up inputs, the inputs that drive the state out of
#: its envelope, the step, the envelope variable that trips (with its range as the
#: message writes it), and whether the refusal advises a shorter step (the bound's
#: ``coupling``): a 1 m stroke jump at 100 m/s over 20 ms (SpEhsa: 1.3 MN); 1 kA into a
#: 1 mF link whose dump path takes 10 A (BatteryCircuit); a class H road of waviness 4
#: fading in at 100 km/h... 360 km/h (RoadProfile: 100 m within 0.3 s, the road's own
#: parameters: no advice); a meganewton on the shock (Motorcycle4Dof)
ENVELOPE_CASES = {
    "SpEhsa": ({}, {"x": 0.02, "v": 0.05}, {"x": 1.04, "v": 100.0}, 0.02, "F", "N", (-1e6, 1e6), True),
    "BatteryCircuit": ({"R_dump": 1000.0, "R_slope": 100.0, "C_bus": 1e-3}, {"i_in": 5.0}, {"i_in": 1000.0},
                       1e-3, "v_bus", "V", (0.0, 1000.0), True),
    "RoadProfile": ({"road_class": 8, "waviness": 4.0, "n_min": 1e-4, "n_max": 0.01, "length": 2e4, "dx": 1.0,
                     "ramp": 100.0, "speed": 360.0}, {}, {}, 1e-3, "z_front", "m", (-100.0, 100.0), False),
    "Motorcycle4Dof": ({}, {"F_shock": 100.0}, {"F_shock": 1e6}, 1e-3, "v_shock", "m/s", (-100.0, 100.0), True),
}
PUT_BACK = "; the state is left as it was before the step"
SHORTEN = " (a diverging coupling: shorten the step)"


@pytest.mark.parametrize("name", NAMES)
def test_a_state_leaving_its_envelope_is_refused_by_each_fmu(name):
    """Each FMU through FMPy directly (not the SSP): ten normal steps, then inputs that
    drive its state out of its envelope. The step is refused with fmi2Discard, the log
    names the variable, its value (outside the range) and the envelope range; every
    output and the serialized FMU state are bit for bit as after the last accepted step
    (the state is put back, the time does not advance: the same step is refused again);
    freeInstance then returns and the process exits cleanly."""
    params, warm, force, h, var, unit, (lo, hi), advice = ENVELOPE_CASES[name]
    rc, out, err = run_child(f"""
        import json
        d, md, vr, types = open_fmu({name!r})
        f = new(d, md)
        f.setupExperiment(startTime=0.0); f.enterInitializationMode()
        for k, v in {params!r}.items():
            setv(f, vr, types, k, v)
        f.exitInitializationMode()
        reals = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
        ints = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Integer"]
        def snapshot():
            st = f.getFMUstate()
            blob = bytes(f.serializeFMUstate(st))
            f.freeFMUstate(st)
            return f.getReal(reals), f.getInteger(ints), blob
        for k, v in {warm!r}.items():
            setv(f, vr, types, k, v)
        t = 0.0
        for k in range(10):
            f.doStep(t, 1e-3); t += 1e-3
        for k, v in {force!r}.items():
            setv(f, vr, types, k, v)
        for k in range(2000):
            before = snapshot()
            status = status_of(f.doStep, t, {h!r})
            if status != 0:
                break
            t += {h!r}
        after = snapshot()
        again = status_of(f.doStep, t, {h!r})
        print("RESULT", json.dumps({{"status": status, "again": again, "steps": k, "same_outputs": before[:2] == after[:2],
                                    "same_blob": before[2] == after[2], "finite": all(math.isfinite(x) for x in after[0])}}))
        f.terminate(); f.freeInstance(); gc.collect()
        print("freed")
    """)
    assert_clean(rc, out, err)
    assert out.rstrip().endswith("freed")
    result = json.loads(out.split("RESULT ", 1)[1].splitlines()[0])
    assert result["status"] == 2 and result["again"] == 2, result           # fmi2Discard, twice
    assert result["same_outputs"] and result["same_blob"] and result["finite"], result
    lines = [ln for ln in out.splitlines() if "left its envelope" in ln]
    assert lines, out[-2000:]
    m = re.search(r"refused: (\w+) = (\S+) (\S+) left its envelope \[(\S+), (\S+)\] (\S+) ", lines[0])
    assert m, lines[0]
    assert (m.group(1), m.group(3), m.group(6)) == (var, unit, unit), lines[0]
    assert (float(m.group(4)), float(m.group(5))) == (lo, hi), lines[0]
    assert not lo <= float(m.group(2)) <= hi, lines[0]
    assert "[ERROR]" in lines[0] and lines[0].endswith(PUT_BACK + (SHORTEN if advice else "")), lines[0]


def test_a_shorter_step_is_advised_only_where_a_diverging_coupling_leaves_the_envelope():
    """Motorcycle4Dof climbing a 1.3 m ramp under the front wheel at 0.5 m/s (1 ms steps,
    the chord rate sent): the pitch passes 1 rad after 2.6 s with every speed below 1 m/s
    -- the vehicle tipping over, a road the model is not for, which no shorter step
    changes -- and the refusal names pitch without advising one. A meganewton on the
    shock sends v_shock past 100 m/s within a step: that refusal advises a shorter step.
    Each refusal is LeftEnvelope (the harness's parse of the message) for its variable."""
    from harness.fmi_host import LeftEnvelope

    fmu = FMUS / "Motorcycle4Dof.fmu"
    s = Slave(fmu, "ramp")
    try:
        rate, h = 0.5, 1e-3
        with pytest.raises(LeftEnvelope) as e:
            for k in range(4000):
                s.set({"z_road_front": rate * k * h, "dz_road_front": rate})
                s.step(h)
        assert e.value.variable == "pitch" and e.value.value < -1.0 and 2.5 < e.value.t < 2.7, e.value
        assert e.value.reason.startswith("pitch = ") and "left its envelope [-1, 1] rad" in e.value.reason
        assert str(e.value).endswith(PUT_BACK), str(e.value)
        assert SHORTEN not in str(e.value) and abs(s.get("v_shock")) < 1.0 and abs(s.get("dz_body")) < 1.0
    finally:
        s.free()
    s = Slave(fmu, "kick")
    try:
        s.step(h)
        s.set({"F_shock": 1e6})
        with pytest.raises(LeftEnvelope) as e:
            for k in range(100):
                s.step(h)
        assert e.value.variable == "v_shock" and abs(e.value.value) > 100.0, e.value
        assert str(e.value).endswith(PUT_BACK + SHORTEN), str(e.value)
    finally:
        s.free()


LONG_STEP_CHILD = """
    import numpy as np
    from fmpy import simulate_fmu
    t = np.arange(0.0, 2.0005, 1e-3)
    w = 2 * np.pi * 2.0
    sig = np.array(list(zip(t, 0.02 + 0.01 * np.sin(w * t), 0.01 * w * np.cos(w * t))),
                   dtype=[("time", float), ("x", float), ("v", float)])
    py, native = FMUS_DIR + "/SpEhsa.fmu", FMUS_DIR + "/native/fmi2/SpEhsa.fmu"
    def run(fmu, dt, **kw):
        r = simulate_fmu(fmu, stop_time=2.0, output_interval=dt, input=sig, output=["E_mech"], **kw)
        return float(r["time"][-1]), float(r["E_mech"][-1])
    print("LONG", *run(py, 0.25, debug_logging=True))
    print("FINE", *run(py, 1e-3), *run(py, 0.02))
    print("RAISED", *run(py, 0.25, start_values={"h_warn": 0.1}))
    try:
        run(native, 0.25)
        print("NATIVE finished")
    except Exception as e:
        print("NATIVE raised:", e)
    print("DEFAULT", float(simulate_fmu(py)["time"][-1]))
"""


def test_a_step_longer_than_ten_h_warn_is_refused_in_simulate_fmu():
    """FMPy's simulate_fmu steps a co-simulation FMU at its output_interval: 0.25 s with
    the stroke held over each step gave E_mech = 221 J for 12 J, with a warning only the
    debug log showed. Now a step longer than 10 h_warn (20 ms) is refused before any
    physics: the Python FMU returns fmi2Discard, on which pythonfmu's binary reports the
    slave terminated, so FMPy ends the run at the last accepted time (t = 0 here) and the
    log names the step and the limit; the native FMU returns fmi2Error and FMPy raises.
    1 ms (the DefaultExperiment) and 20 ms (FMPy's t_(k+1) - t_k, a few ulps above
    0.02) run through; raising h_warn to 0.1 s lets 0.25 s steps through."""
    rc, out, err = run_child(f"FMUS_DIR = {str(FMUS)!r}\n" + textwrap.dedent(LONG_STEP_CHILD))
    assert_clean(rc, out, err)
    vals = {ln.split()[0]: ln.split()[1:] for ln in out.splitlines()
            if ln.split()[:1] and ln.split()[0] in ("LONG", "FINE", "RAISED", "DEFAULT")}
    assert [float(x) for x in vals["LONG"]] == [0.0, 0.0]          # ended at the last accepted time
    t1, e1, t20, e20 = map(float, vals["FINE"])
    assert t1 == t20 == 2.0 and abs(e20 - e1) < 0.1 * e1         # 20 ms is taken (and close)
    assert float(vals["RAISED"][0]) == 2.0
    assert "NATIVE raised:" in out and "status 3" in out, out[-2000:]
    assert float(vals["DEFAULT"][0]) == 1.0
    needle = ("doStep at t = 0.0 s refused: communication step 0.25 s exceeds 10 h_warn = 0.02 s: the inputs are"
              " held over a step")
    assert out.count(needle) == 2, out[-3000:]                  # the Python FMU's debug log, the native's log


# ---------------------------------------------------------------- 1. pools, exit
def test_refusals_in_a_process_pool_and_at_exit():
    """Workers of a process pool that meet refusals (start value v_bus = inf with
    load_mode 2, crashed at exit before; a refused parameter never freed; a truncated
    blob) return their results, and each process exits cleanly without freeing its
    instances."""
    rc, out, err = run_child("""
        from concurrent.futures import ProcessPoolExecutor
        def task(k):
            d, md, vr, types = open_fmu("SpEhsa" if k % 2 else "BatteryCircuit")
            f = new(d, md, k)
            f.setupExperiment(startTime=0.0); f.enterInitializationMode()
            if md.coSimulation.modelIdentifier == "SpEhsa":
                setv(f, vr, types, "load_mode", 2); setv(f, vr, types, "v_bus", float("inf"))
            else:
                setv(f, vr, types, "V_rec", 20.0)
            st = status_of(f.exitInitializationMode)
            g = new(d, md, 1000 + k)
            g.setupExperiment(startTime=0.0); g.enterInitializationMode(); g.exitInitializationMode()
            g.doStep(0.0, 1e-3)
            blob = bytes(g.serializeFMUstate(g.getFMUstate()))
            s2 = status_of(g.setFMUstate, g.deSerializeFMUstate(blob[:7]))
            gc.collect()
            return (k, st, s2)                  # nothing freed: the worker exits so
        if __name__ == "__main__":
            with ProcessPoolExecutor(2) as pool:
                results = sorted(pool.map(task, range(8)))
            assert all(st == 4 and s2 == 4 for _, st, s2 in results), results
            print("pool ok", len(results))
            task(99)                            # and this process exits with them alive
    """)
    assert_clean(rc, out, err)
    assert "pool ok 8" in out
    # each refusal for its own reason (9 tasks: 8 in the pool, one in the parent); the
    # workers share the pipe, and a line's end may come after another worker's text
    assert out.count("[ERROR] start values refused: input v_bus = inf V is out of range [0, 1000] (load_mode 2)") == 5
    assert out.count("[ERROR] parameters refused: V_rec = 20.0 V must be below V_max = 14.4 V") == 4
    assert out.count("[ERROR] setFMUstate refused: the state blob (7 bytes) is not a valid FMU state: ") == 9


def test_no_freed_memory_is_used_at_process_exit():
    """pythonfmu 0.7.0's binary, still mapped at exit, released its static PyState once
    more from its ELF destructor after the C++ static destructor had freed it (valgrind:
    "Invalid read of size 4 at finalizePythonInterpreter ... free'd ... in
    __run_exit_handlers"; a test process aborted now and then with "corrupted
    double-linked list"). fmu_src/fmi/binary_exit.py releases it at interpreter exit: a
    host that instantiated, met a Fatal at initialisation, freed, instantiated again,
    stepped and exited shows no invalid access from an FMU binary."""
    valgrind = require_tool("valgrind", install="apt-get install valgrind")
    code = PRELUDE.format(root=str(ROOT), fmus=str(FMUS)) + textwrap.dedent("""
        d, md, vr, types = open_fmu("SpEhsa")
        f = new(d, md, 0)
        f.setupExperiment(startTime=0.0); f.enterInitializationMode()
        setv(f, vr, types, "load_mode", 2); setv(f, vr, types, "v_bus", float("inf"))
        assert status_of(f.exitInitializationMode) == 4
        f.freeInstance()
        g = new(d, md, 1)
        g.setupExperiment(startTime=0.0); g.enterInitializationMode(); g.exitInitializationMode()
        g.doStep(0.0, 1e-3)
        g.terminate(); g.freeInstance()
        print("child ok")
    """)
    r = subprocess.run([valgrind, "--error-limit=no", "--num-callers=12", sys.executable, "-c", code],
                       capture_output=True, text=True, timeout=1200, cwd=ROOT,
                       env={**os.environ, "PYTHONMALLOC": "malloc"})
    assert r.returncode == 0 and "child ok" in r.stdout, r.stderr[-3000:]
    binary = re.compile(r"binaries/linux64/\w+\.so\)")
    bad = [rec for rec in valgrind_records(r.stderr)
           if re.match(r"Invalid (read|write|free)", rec[0]) and any(binary.search(x) for x in rec)]
    assert bad == [], "\n\n".join("\n".join(rec) for rec in bad)

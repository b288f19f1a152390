"""Property-based fuzzing of the four FMUs and the native builds, each case in a child process.

The builds fuzzed (``fuzz_runner.TARGETS``) are the Python FMUs in fmus/ (FMI 2.0) and the
native FMI 3.0 build in fmus/native/fmi3 (SpEhsa, BatteryCircuit), or the directories
``SPEHSA_FUZZ_FMUS`` lists (``make fuzz``: those and fmus/native/fmi2). Each FMU is driven
through its own FMI version's calls (``fuzz_host``: fmi3InstantiateCoSimulation,
fmi3EnterInitializationMode with the start time, fmi3DoStep and its outputs,
Float64 / Int32 / Int64 for the Enumerations, fmi3Get/SetFMUState and serialization,
fmi3FreeInstance) and checked against the same properties.

What is drawn (hypothesis): parameter sets (a few parameters moved inside and outside the
min/max of each model description, and to the edge floats 0, 5e-324, 1e-300, -1, 1e300,
NaN, +-inf), start values, input sequences (jumps, sine waves with their rates, edge
values), start times (0, others, NaN), step sizes (0, negative, subnormal, NaN, inf,
1 ms ... 1e6 s) and communication points that go backwards or jump, and call orders
(inputs set between steps, FMU state taken and restored, also after a refusal with Error,
serialized and deserialized, a truncated / garbage / foreign / poisoned state blob or one
of the other FMI version's build offered, a fixed parameter written after initialisation,
a variable read or written through another type's function (not on pythonfmu's binary,
where that is Fatal by design: a reproducer covers it), reset and re-initialisation,
terminate and a doStep after it), always ended by freeInstance as FMPy does.

What must hold (``tests/fuzz_runner.py`` checks it in the child, the test asserts it):
the host process survives every case, freeInstance included, and answers within the
timeout; an OK status never comes with a non-finite output or a failing getter; SpEhsa
(efficiency model 1) never delivers more electrical energy than the work put in plus the
energy stored at the start (E_elec + E_stored <= E_mech, margin 1e-9 of the books +
1e-12 J); BatteryCircuit's books close (E_in = E_batt + E_dump + E_aux + E_stored +
E_loss, same margin); a refused call (Discard, Error) leaves every output and the
serialized state bit for bit unchanged, and no refusal is silent; only pythonfmu's binary
returns Fatal (and never from doStep); a doStep after terminate and an access through
the wrong type are refused, and terminate changes no output; FMI 3.0's doStep reports no early return, no event
and the FMU's time as lastSuccessfulTime; a restored state gives back the outputs it was
taken with, and reset plus the same initialisation gives the first initialisation's outputs.

`make test` runs a bounded, derandomized number of examples per FMU of each build (25
per Python FMU, 100 per native FMU, repeatable in CI); `make fuzz` (``SPEHSA_FUZZ_PROFILE=fuzz``, ``SPEHSA_FUZZ_EXAMPLES``,
default 1000 per FMU) runs many more with random seeds and keeps failures in
``.hypothesis/``. A failure prints the case as JSON (with its build); ``python
tests/fuzz_runner.py --replay 'CASE'`` reruns it. The explicit cases at the end are
reproducers of defects found this way, run against every build that has their FMU.
"""

import math
import os

import pytest
from fmpy import read_model_description
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from fuzz_host import DISCARD, ERROR, INT32_RANGE, INT64_RANGE, OK, is_integer
from fuzz_runner import TARGETS, Pool, fmu_path, step_output_faults

PROFILE = os.environ.get("SPEHSA_FUZZ_PROFILE", "ci")
if PROFILE == "fuzz":
    SETTINGS = settings(max_examples=int(os.environ.get("SPEHSA_FUZZ_EXAMPLES", "1000")), deadline=None,
                        suppress_health_check=list(HealthCheck), print_blob=True)
    TIMEOUT = 30.0  # CPU seconds of the child per case
else:  # CI: repeatable, bounded; no shrinking (each try is a child run), the case is printed
    SETTINGS = settings(max_examples=int(os.environ.get("SPEHSA_FUZZ_EXAMPLES", "25")), deadline=None,
                        derandomize=True, database=None, suppress_health_check=list(HealthCheck),
                        print_blob=True, phases=[Phase.explicit, Phase.generate])
    TIMEOUT = 10.0  # CPU seconds of the child per case (a case takes well under 1 s)
#: examples per native FMU in CI, unless SPEHSA_FUZZ_EXAMPLES says: a native case costs
#: about a tenth of a Python one (no interpreter), and the first 25 derandomized examples
#: are the simplest (a handful of steps in all), so 100 reach the state restores, blobs and
#: sines for some 5 s per FMU
NATIVE_CI_EXAMPLES = 100

NAN, INF = float("nan"), float("inf")
#: floats that break naive numerics
EDGE_FLOATS = (0.0, -0.0, 5e-324, 1e-300, 1e-12, -1.0, 1e300, -1e300, NAN, INF, -INF)

#: physically sensible ranges of each input (what a host sends most of the time)
INPUTS = {
    "SpEhsa": {"x": (-0.01, 0.06), "v": (-3.0, 3.0), "R_load": (0.05, 1e4), "v_bus": (0.0, 30.0)},
    "BatteryCircuit": {"i_in": (0.0, 60.0)},
    "RoadProfile": {},
    "Motorcycle4Dof": {"z_road_front": (-0.1, 0.1), "z_road_rear": (-0.1, 0.1),
                       "dz_road_front": (-5.0, 5.0), "dz_road_rear": (-5.0, 5.0),
                       "F_shock": (-5e3, 5e3)},
}
#: sine waves: signal -> (offset range, amplitude range); rate inputs follow their signal
WAVES = {
    "SpEhsa": ({"x": ((0.0, 0.04), (0.0, 0.03))}, {"v": "x"}),
    "BatteryCircuit": ({"i_in": ((0.0, 20.0), (0.0, 20.0))}, {}),
    "RoadProfile": ({}, {}),
    "Motorcycle4Dof": ({"z_road_front": ((-0.02, 0.02), (0.0, 0.08)),
                        "z_road_rear": ((-0.02, 0.02), (0.0, 0.08)),
                        "F_shock": ((-500.0, 500.0), (0.0, 2000.0))},
                       {"dz_road_front": "z_road_front", "dz_road_rear": "z_road_rear"}),
}

#: (build, model) -> its model description; a build is a directory of FMUs (fuzz_runner.TARGETS)
_MD = {target: read_model_description(str(fmu_path({"fmus": target[0], "fmu": target[1]}))) for target in TARGETS}


def _parameters(target):
    return [v for v in _MD[target].modelVariables if v.causality == "parameter"]


def _float(lo=-1e6, hi=1e6):
    return st.floats(min_value=lo, max_value=hi, allow_nan=False, allow_infinity=False)


def _param_value(var):
    """A value for one parameter: in range, on or just past a bound, scaled, or an edge float."""
    lo = float(var.min) if var.min is not None else -1e6
    hi = float(var.max) if var.max is not None else 1e6
    if is_integer(var):
        # an FMI 3.0 Enumeration is written as an Int64: values past the Int32 range too
        edges = INT64_RANGE + (INT32_RANGE[0] - 1, INT32_RANGE[1] + 1) if var.type == "Enumeration" else ()
        return st.one_of(st.integers(int(lo), int(hi)), st.integers(int(lo) - 3, int(hi) + 3),
                         st.sampled_from(INT32_RANGE + edges))
    start = float(var.start)
    near = [lo, hi, math.nextafter(lo, -INF), math.nextafter(hi, INF), hi * (1 + 1e-9), lo - 1.0]
    scaled = [start * f for f in (1e-9, 1e-3, 0.1, 10.0, 1e3, 1e9)] if start else [1e-9, 1e-3]
    return st.one_of(_float(lo, hi), st.sampled_from(near), st.sampled_from(scaled),
                     st.sampled_from(EDGE_FLOATS))


def _switch_values(target):
    """In-range values for every switch (small integer range): each case picks a mode."""
    out = {}
    for v in _parameters(target):
        if is_integer(v) and v.max is not None and int(v.max) - int(v.min) <= 8:
            out[v.name] = st.integers(int(v.min), int(v.max))
    return st.fixed_dictionaries(out)


def _input_value(name, inp):
    lo, hi = INPUTS[name][inp]
    return st.one_of(_float(lo, hi), _float(lo, hi), _float(lo, hi), st.sampled_from(EDGE_FLOATS),
                     _float(-1e9, 1e9))


GOOD_STEPS = (1e-4, 5e-4, 1e-3, 1e-3, 1e-3, 2e-3, 5e-3)
BAD_STEPS = (0.0, -1e-3, 5e-324, 1e-300, NAN, INF, -INF, 0.05, 1.0, 10.0, 1e6)
SHIFTS = (-1e-3, 1e-3, -1e-9, 0.5, -1e300, NAN)


def _step():
    h = st.one_of(st.sampled_from(GOOD_STEPS), st.sampled_from(GOOD_STEPS), st.sampled_from(GOOD_STEPS),
                  st.sampled_from(BAD_STEPS), _float(1e-6, 2e-3))
    shift = st.one_of(st.just(0.0), st.just(0.0), st.just(0.0), st.just(0.0), st.just(0.0),
                      st.sampled_from(SHIFTS))
    return st.builds(lambda h, s: {"op": "step", "h": h, **({"shift": s} if s else {})}, h, shift)


def _sine(name):
    waves, rates = WAVES[name]
    if not waves:
        return st.builds(lambda n, h: {"op": "sine", "n": n, "h": h, "f": 1.0, "wave": {}, "rates": {}},
                         st.integers(1, 60), st.sampled_from(GOOD_STEPS))
    wave = st.fixed_dictionaries({k: st.tuples(_float(*o), _float(*a)) for k, (o, a) in waves.items()})
    return st.builds(lambda n, h, f, w, chord: {"op": "sine", "n": n, "h": h, "f": f,
                                                "wave": {k: list(v) for k, v in w.items()},
                                                "rates": rates, "chord": chord},
                     st.integers(1, 80), st.sampled_from(GOOD_STEPS), _float(0.2, 40.0), wave, st.booleans())


#: what a host with a wrong type table sends
WRONG_TYPE_VALUES = (0, 1, 2, -1, 0.5, 2**40, NAN)


def _pythonfmu(target):
    """Whether the build's FMU runs on pythonfmu's binary (Fatal for every refusal but doStep's)."""
    return "pythonfmu" in (_MD[target].generationTool or "").lower()


def _ops(target):
    name = target[1]
    inputs = list(INPUTS[name])
    params = [v for v in _parameters(target)]
    choices = [_step(), _step(), _step(), _sine(name),
               st.just({"op": "get_state"}), st.just({"op": "set_state"}), st.just({"op": "roundtrip"}),
               st.builds(lambda k: {"op": "bad_blob", "kind": k},
                         st.sampled_from(["truncated", "empty", "garbage", "foreign", "other-version",
                                          "json:nan", "json:-1", "json:1e300", "json:0"])),
               st.sampled_from(params).flatmap(
                   lambda v: _param_value(v).map(lambda x: {"op": "set_param", "name": v.name, "value": x})),
               st.just({"op": "reset"}), st.just({"op": "terminate"})]
    if not _pythonfmu(target):
        # a read or write through another type's function: refused (pythonfmu's binary
        # can only refuse it with Fatal, which ends the case: its reproducer covers it)
        variables = [v for v in _MD[target].modelVariables if v.causality != "independent"]
        choices.append(st.builds(lambda v, x, get: {"op": "wrong_type", "name": v.name, "value": x, "get": get},
                                 st.sampled_from(variables), st.sampled_from(WRONG_TYPE_VALUES), st.booleans()))
    if inputs:
        choices.append(st.lists(st.sampled_from(inputs), min_size=1, unique=True).flatmap(
            lambda names: st.fixed_dictionaries({n: _input_value(name, n) for n in names})).map(
            lambda values: {"op": "set", "values": values}))
        choices.append(choices[-1])
    return st.lists(st.one_of(*choices), min_size=1, max_size=20)


#: defects known in a build (its directory): each has a reproducer below, marked xfail
#: (strict) for that build; a call-sequence defect the runner knows by name
#: (``fuzz_runner.run_case``'s ``known``) is not reported by the drawn cases of the build
#: either (every other property still holds), a physics defect is, by any case meeting it.
#: When one is fixed its reproducer passes, which fails the test, and the entry goes
KNOWN_DEFECTS = {}

#: start times of the experiment: mostly 0, sometimes another finite time, rarely NaN
#: (refused by setupExperiment / enterInitializationMode)
START_TIMES = (0.25, -1.5, 100.0, NAN)


@st.composite
def cases(draw, target):
    """One fuzz case of the FMU ``target`` (build, model): parameters, start values, the
    start time and a call sequence."""
    build, name = target
    params = draw(_switch_values(target))
    moved = draw(st.lists(st.sampled_from(_parameters(target)), max_size=3, unique_by=lambda v: v.name))
    for v in moved:
        params[v.name] = draw(_param_value(v))
    start = {}
    for inp in INPUTS[name]:
        if draw(st.integers(0, 5)) == 0:
            start[inp] = draw(_input_value(name, inp))
    t0 = draw(st.one_of(st.just(0.0), st.just(0.0), st.just(0.0), st.sampled_from(START_TIMES)))
    return {"fmu": name, "fmus": build, "t0": t0, "params": params, "start": start, "ops": draw(_ops(target)),
            **({"known": list(KNOWN_DEFECTS[build])} if build in KNOWN_DEFECTS else {})}


@pytest.fixture(scope="module")
def pool():
    p = Pool(timeout=TIMEOUT)
    yield p
    p.close()


def _target_id(target):
    return f"{target[0]}/{target[1]}"


@pytest.mark.skipif("SPEHSA_FUZZ_FMUS" in os.environ, reason="SPEHSA_FUZZ_FMUS names the builds")
def test_default_builds():
    """By default both FMI versions are fuzzed: the four Python FMUs (FMI 2.0) and the
    native FMI 3.0 build, each FMU through the calls of its model description's version."""
    assert [t for t in TARGETS if t[0] == "fmus"] == [("fmus", n) for n in INPUTS]
    assert {n for b, n in TARGETS if b == "fmus/native/fmi3"} == {"SpEhsa", "BatteryCircuit"}
    for target in TARGETS:
        assert _MD[target].fmiVersion == ("3.0" if target[0].endswith("fmi3") else "2.0"), target


def test_step_output_faults():
    """FMI 3.0's doStep outputs are judged as the runner's docstring says: the end of the
    step after OK, inside the step after Discard, undefined after Error; FMI 2.0 has none."""
    good = {"eventHandlingNeeded": False, "terminateSimulation": False, "earlyReturn": False,
            "lastSuccessfulTime": 1.001}
    assert step_output_faults(OK, good, 1.0, 1.001) == []
    assert step_output_faults(OK, {}, 1.0, 1.001) == []                                    # FMI 2.0
    assert step_output_faults(ERROR, dict(good, earlyReturn=True, lastSuccessfulTime=NAN), 1.0, 1.001) == []
    assert step_output_faults(DISCARD, dict(good, lastSuccessfulTime=1.0), 1.0, 1.001) == []
    for bad in ({"earlyReturn": True}, {"eventHandlingNeeded": True}, {"terminateSimulation": True},
                {"lastSuccessfulTime": NAN}, {"lastSuccessfulTime": 1.0}):   # NaN: not written by the FMU
        assert len(step_output_faults(OK, dict(good, **bad), 1.0, 1.001)) == 1, bad
    assert len(step_output_faults(DISCARD, dict(good, lastSuccessfulTime=1.5), 1.0, 1.001)) == 1


def _settings(target):
    """The hypothesis settings of one FMU: SETTINGS, with NATIVE_CI_EXAMPLES for a native
    FMU in CI."""
    if PROFILE == "fuzz" or "SPEHSA_FUZZ_EXAMPLES" in os.environ or _pythonfmu(target):
        return SETTINGS
    return settings(SETTINGS, max_examples=NATIVE_CI_EXAMPLES)


@pytest.mark.parametrize("target", TARGETS, ids=_target_id)
def test_fuzz(pool, target):
    """Every drawn case of this FMU (of either FMI version) keeps the host alive and every
    property of fuzz_runner holds (see the module docstring)."""

    @_settings(target)
    @given(cases(target))
    def check(case):
        pool.check(case)

    check()
    pool.flush()


# ------------------------------------------------------------------ reproducers
def _stroke_sine(n, amp=0.022, f=2.0, h=1e-3, offset=0.02):
    """A stroke sine with instantaneous velocity (what a coupled vehicle sends)."""
    return {"op": "sine", "n": n, "h": h, "f": f, "wave": {"x": [offset, amp]}, "rates": {"v": "x"}}


_ETAS = {"eta_pp": 1e-300, "eta_ec": 1e-300, "eta_mul": 1e-300}
_NO_INERTIA = {k: 0.0 for k in ("J_pl", "J_pp", "J_ec", "J_mul", "J_gen")}

#: explicit cases, each a defect the fuzzing (or the reliability review before it) found;
#: ``repeat`` runs the case that many times in one process
REPRODUCERS = {
    # a refused parameter comes back as fmi2Fatal; freeInstance after it released
    # pythonfmu's objects twice (heap corruption, SIGSEGV within a few instances)
    "spehsa-refused-parameter-then-free": {"fmu": "SpEhsa", "params": {"stroke": 0.0}, "ops": [], "repeat": 20},
    "battery-refused-parameter-then-free": {"fmu": "BatteryCircuit", "params": {"V_rec": 20.0}, "ops": [],
                                            "repeat": 20},
    # a huge finite input was accepted with OK and the books became inf
    "spehsa-x-1e300": {"fmu": "SpEhsa", "ops": [{"op": "set", "values": {"x": 1e300}}, {"op": "step", "h": 1e-3}]},
    "spehsa-v-1e300": {"fmu": "SpEhsa", "ops": [{"op": "set", "values": {"v": 1e300}}, {"op": "step", "h": 1e-3}]},
    # energy from nothing with status OK
    "spehsa-L_i-1e-300": {"fmu": "SpEhsa", "params": {"L_i": 1e-300}, "ops": [_stroke_sine(100)]},
    "spehsa-eta-1e-300": {"fmu": "SpEhsa", "params": _ETAS, "ops": [_stroke_sine(50)]},
    "spehsa-eta_mul-subnormal": {"fmu": "SpEhsa", "params": {"eta_mul": 5e-324}, "ops": []},
    "spehsa-no-inertia": {"fmu": "SpEhsa", "params": _NO_INERTIA, "ops": [_stroke_sine(5)]},
    # an internal substep of 1e-300 s never ends
    "spehsa-h_max-1e-300": {"fmu": "SpEhsa", "params": {"h_max": 1e-300}, "ops": [{"op": "step", "h": 1e-3}]},
    # a step whose cost is unbounded (1e9 substeps of h_max)
    "spehsa-step-1e6": {"fmu": "SpEhsa", "ops": [{"op": "step", "h": 1e6}]},
    "battery-step-1e6": {"fmu": "BatteryCircuit", "ops": [{"op": "step", "h": 1e6}]},
    "motorcycle-step-1e6": {"fmu": "Motorcycle4Dof", "ops": [{"op": "step", "h": 1e6}]},
    # communication points that go backwards or jump were accepted with OK
    "spehsa-time-backwards": {"fmu": "SpEhsa", "ops": [{"op": "step", "h": 1e-3},
                                                       {"op": "step", "h": 1e-3, "shift": -1e-3}]},
    "spehsa-time-nan": {"fmu": "SpEhsa", "ops": [{"op": "step", "h": 1e-3, "shift": NAN}]},
    "road-time-jump": {"fmu": "RoadProfile", "ops": [{"op": "step", "h": 1e-3, "shift": 0.5}]},
    # foreign or poisoned state blobs were accepted, then a bare KeyError / NaN with OK
    "battery-takes-spehsa-blob": {"fmu": "BatteryCircuit", "ops": [{"op": "bad_blob", "kind": "foreign"},
                                                                   {"op": "step", "h": 1e-3}]},
    "spehsa-blob-nan": {"fmu": "SpEhsa", "ops": [{"op": "step", "h": 1e-3}, {"op": "bad_blob", "kind": "json:nan"},
                                                 {"op": "step", "h": 1e-3}]},
    "spehsa-blob-negative": {"fmu": "SpEhsa", "ops": [{"op": "step", "h": 1e-3},
                                                      {"op": "bad_blob", "kind": "json:-1"},
                                                      {"op": "step", "h": 1e-3}]},
    "spehsa-blob-truncated": {"fmu": "SpEhsa", "ops": [{"op": "bad_blob", "kind": "truncated"}], "repeat": 10},
    # a subnormal step was accepted with OK, and every output was NaN from then on
    "spehsa-subnormal-step": {"fmu": "SpEhsa", "ops": [{"op": "set", "values": {"v": 0.5}}, {"op": "step", "h": 1e-3},
                                                       {"op": "step", "h": 5e-324}, {"op": "step", "h": 1e-3}]},
    # an in-range C_1 of 1e-12 F (R_1 C_1 = 1e-14 s) made the first 0.1 ms step endless
    "battery-C_1-1e-12": {"fmu": "BatteryCircuit", "params": {"C_1": 1e-12}, "ops": [{"op": "step", "h": 1e-4}]},
    # the stiffest belt of the range with a large power pulley (k_c = 1e10 N/m, r_pp =
    # 0.28 m, both in range) at the default h_max = 1 ms: the gear-loss book goes negative
    # (E_gear = -5 mJ at v = 0.5 m/s) with status OK, and on a fast stroke sine E_elec +
    # E_stored exceeds E_mech; h_max = 1e-5 s held (the substep now resolves the belt mode)
    "spehsa-stiff-belt-large-pulley": {"fmu": "SpEhsa", "params": {"k_c": 1e10, "r_pp": 0.28},
                                       "ops": [{"op": "set", "values": {"v": 0.5}}, {"op": "step", "h": 1e-3},
                                               {"op": "step", "h": 1e-3}]},
    # a moving start with a strong generator: the rotor braked within a sliver of the first
    # piece, whose trapezoids booked 51 J delivered for 8 J released (K = 1, r_pp = 1 mm)
    # and 0.06 J beyond the work at K = 0.3, 0.5 m/s, status OK
    "spehsa-moving-start-strong-generator": {"fmu": "SpEhsa", "params": {"K_gen": 1.0, "K_i": 1.0, "r_pp": 0.001},
                                             "start": {"x": 0.02, "v": 0.0628}, "ops": [{"op": "step", "h": 1e-3}]},
    "spehsa-moving-start-K-0.3": {"fmu": "SpEhsa", "params": {"K_gen": 0.3, "K_i": 0.3}, "start": {"x": 0.02, "v": 0.5},
                                  "ops": [{"op": "step", "h": 1e-3}, {"op": "step", "h": 1e-3}]},
    # a doStep after terminate (FMI allows none) was taken with OK by the Python FMUs
    "step-after-terminate": {"fmu": "SpEhsa", "ops": [{"op": "step", "h": 1e-3}, {"op": "terminate"},
                                                      {"op": "step", "h": 1e-3}]},
    # a variable read or written through another type's function: refused, and the host
    # survives (pythonfmu's binary: Fatal, then freeInstance)
    "spehsa-wrong-type": {"fmu": "SpEhsa", "ops": [{"op": "step", "h": 1e-3},
                                                   {"op": "wrong_type", "name": "load_mode", "value": 1}]},
    "battery-wrong-type": {"fmu": "BatteryCircuit", "ops": [{"op": "step", "h": 1e-3},
                                                            {"op": "wrong_type", "name": "i_in", "value": 1,
                                                             "get": True}]},
    # a fixed parameter written after initialisation was taken silently, and a state
    # round trip then built the physics with it (unchecked)
    "battery-R_src-after-init": {"fmu": "BatteryCircuit", "ops": [{"op": "step", "h": 1e-3},
                                                                  {"op": "set_param", "name": "R_src", "value": -0.0},
                                                                  {"op": "roundtrip"}]},
}


#: what the host must see for the reproducers of parameters the numerics cannot honour
#: (energy from nothing, NaN, a bare ZeroDivisionError, a step that never ended before):
#: exitInitializationMode refused, and a log line naming each variable, the value sent
#: and its whole documented range (the README table)
EXPECTED_LOG = {
    "spehsa-L_i-1e-300": ["parameters refused: L_i = 1e-300 H is out of range [1e-05, 1]"],
    "spehsa-eta-1e-300": ["parameters refused: eta_pp = 1e-300 is out of range [0.5, 1]; eta_ec = 1e-300"
                          " is out of range [0.5, 1]; eta_mul = 1e-300 is out of range [0.5, 1]"],
    "spehsa-eta_mul-subnormal": ["parameters refused: eta_mul = 5e-324 is out of range [0.5, 1]"],
    # J_pl .. J_mul may be 0 (massless stages); the rotor may not: the drivetrain needs a mass
    "spehsa-no-inertia": ["parameters refused: J_gen = 0.0 kg.m2 is out of range [1e-07, 1]"],
    "spehsa-h_max-1e-300": ["parameters refused: h_max = 1e-300 s is out of range [1e-06, 1]"],
}


def _reproducer_run(build, name):
    """One (build, reproducer) parameter; xfail (strict) where the defect is known."""
    marks = [pytest.mark.xfail(strict=True, reason=f"known defect of {build} (KNOWN_DEFECTS)")
             for known in KNOWN_DEFECTS.get(build, ()) if known == name]
    return pytest.param(build, name, marks=marks, id=f"{build}/{name}")


#: (build, reproducer) for every build that has the reproducer's FMU
REPRODUCER_RUNS = [_reproducer_run(build, name) for build in dict.fromkeys(b for b, _ in TARGETS)
                   for name in REPRODUCERS if (build, REPRODUCERS[name]["fmu"]) in TARGETS]


@pytest.mark.parametrize("build, name", REPRODUCER_RUNS)
def test_reproducer(pool, build, name):
    """Each reproducer keeps the host alive and every property of fuzz_runner holds, in
    every build fuzzed (either FMI version); those of EXPECTED_LOG are refused at
    exitInitializationMode (Error, or Fatal from pythonfmu's binary, which has no other
    way) with exactly that message."""
    result = pool.check({"params": {}, **REPRODUCERS[name], "fmus": build})
    pool.flush()
    if name in EXPECTED_LOG:
        init = [s for k, op, s in result["trace"] if k == -1 and op == "init"]
        assert init in (["Error"], ["Fatal"]), result["trace"]                                  # refused
        assert not any(s in ("OK", "Warning") for _, _, s in result["trace"]), result["trace"]  # no step taken
        for needle in EXPECTED_LOG[name]:
            assert any(line.startswith("Error: " + needle) for line in result["log"]), (needle, result["log"])

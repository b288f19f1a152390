"""BatteryCircuit alone: the physics (fmu_src/battery) and the FMU as an FMI citizen.

Coupled runs with SpEhsa are in test_fig19.py.
"""

import math
import struct

import pytest
from fmpy import read_model_description

from fmu_src.battery import cell, controller, coupling, ocv
from fmu_src.battery.circuit import Circuit
from fmu_src.battery.params import DEFAULTS, TABLE
from fmu_src.fmi.units import UNITS
from harness import build
from harness.fmi_host import FmiError, Slave

FMU = build.FMUS / "BatteryCircuit.fmu"
R_I, L_I = 0.108, 5.0e-5          # SpEhsa's generator (paper V; L_i assumed there)


def params(**over):
    p = dict(DEFAULTS)
    p.update(over)
    return p


def run(c, i_in, t_end, h=1e-3, record=None):
    """Step a Circuit with a constant (or callable) input; collect the event texts."""
    msgs = []
    for k in range(int(round(t_end / h))):
        i = i_in(k * h) if callable(i_in) else i_in
        msgs += c.step(i, h)
        if record is not None:
            record(c)
    return msgs


# ------------------------------------------------------------------ tables
def test_parameter_table_has_provenance_units_and_ranges():
    for p in TABLE:
        assert p.unit in UNITS, p.name
        assert p.description, p.name
        assert p.source.split(":")[0] in ("paper V", "assumed", "numerics", "design"), (p.name, p.source)
        if p.source.startswith("assumed"):
            assert "range" in p.source or "off by default" in p.source, p.name
        assert p.check(p.value) is None, p.name


def test_ocv_table_is_a_lifepo4_4s_pack():
    socs = [s for s, _ in ocv.LFP_CELL]
    volts = [u for _, u in ocv.LFP_CELL]
    assert socs[0] == 0.0 and socs[-1] == 1.0
    assert all(b > a for a, b in zip(socs, socs[1:]))
    assert all(b > a for a, b in zip(volts, volts[1:])), "OCV must rise with soc"
    assert ocv.U_oc(0.5) == pytest.approx(4 * 3.27)
    # the LiFePO4 plateau: 20..90 % within 3.20..3.34 V per cell
    assert 3.19 < ocv.U_cell(0.2) and ocv.U_cell(0.9) < 3.35
    # the end-of-charge knee reaches the 3.60 V/cell termination
    assert ocv.U_oc(1.0) == pytest.approx(DEFAULTS["V_max"])
    for s in (0.03, 0.37, 0.5, 0.985, 0.999):
        assert ocv.soc_at(ocv.U_oc(s)) == pytest.approx(s, abs=1e-12)
    # extrapolated beyond the table with the end slopes
    assert ocv.U_oc(1.01) > ocv.U_oc(1.0) and ocv.U_oc(-0.01) < ocv.U_oc(0.0)


def test_terminal_rows_solve_the_thevenin_network():
    R_0, g_s, G = 0.02, 100.0, 0.1
    r = cell.terminal_rows(g_s, G, R_0)
    v, v1, U = 14.0, 0.05, 13.1
    z = (v, v1, U)
    vt, ic, ia, ib = (sum(a * b for a, b in zip(r[k], z)) for k in ("v_t", "i_c", "i_aux", "i_b"))
    assert ic == pytest.approx(g_s * (v - vt))
    assert ia == pytest.approx(G * vt)
    assert ib == pytest.approx(ic - ia)
    assert vt == pytest.approx(U + v1 + R_0 * ib)


# ------------------------------------------------------------------ physics
def test_constant_current_charge_counts_charge_and_builds_polarisation():
    """Q_nom counts charge; the bus settles to U + v_1 + (R_0 + R_s) i; v_1 follows
    R_1 i (1 - exp(-t/tau_1))."""
    p = params(soc0=0.5)
    c = Circuit(p)
    v0 = c.v
    I, T = 10.0, 20.0
    run(c, I, T, h=1e-2)
    assert c.closed
    # charge conservation: what the capacitor did not keep went into the battery
    q = I * T - p["C_bus"] * (c.v - v0)
    assert c.soc == pytest.approx(0.5 + q / (3600.0 * p["Q_nom"]), rel=1e-12)
    tau = p["R_1"] * p["C_1"]
    # the battery takes I less what keeps C_bus following the slowly rising battery voltage
    assert c.i_b == pytest.approx(I, rel=1e-4) and c.i_b < I
    assert c.v1 == pytest.approx(p["R_1"] * I * (1.0 - math.exp(-T / tau)), rel=2e-3)
    assert c.v_t == pytest.approx(c.U + c.v1 + p["R_0"] * c.i_b, rel=1e-12)
    assert c.v == pytest.approx(c.v_t + p["R_s"] * c.i_b, rel=1e-9)
    assert c.E["batt"] == pytest.approx(I * T * c.U, rel=2e-3)


def test_bus_time_constant_with_the_battery():
    """A current step charges C_bus and hands over to the battery path with
    tau = C_bus (R_s + R_0 || ...), about C_bus (R_s + R_0)."""
    p = params(soc0=0.5)
    c = Circuit(p)
    v0 = c.v
    I = 20.0
    tau = p["C_bus"] * (p["R_s"] + p["R_0"])
    run(c, I, tau, h=tau / 50)
    dv_final = I * (p["R_s"] + p["R_0"])
    assert (c.v - v0) / dv_final == pytest.approx(1.0 - math.exp(-1.0), abs=0.01)


def test_capacitor_alone_integrates_the_held_input_exactly():
    """Charge path open and no dump (fixed setpoint far away): dv = i h / C."""
    p = params(soc0=1.0, dump_latch=0, V_dump=60.0)
    c = Circuit(p)
    assert not c.closed, "a battery at V_max starts with the charge path open"
    v0 = c.v
    run(c, 5.0, 0.01, h=1e-3)
    assert c.v - v0 == pytest.approx(5.0 * 0.01 / p["C_bus"], rel=1e-12)
    assert c.i_b == pytest.approx(0.0, abs=1e-12) and c.E["dump"] == 0.0


def test_dump_chopper_regulates_then_saturates():
    p = params(soc0=1.0, dump_latch=0, V_dump=14.5)
    c = Circuit(p)
    run(c, 10.0, 0.2)
    assert c.dump_mode == controller.DUMP_REGULATING
    assert c.v == pytest.approx(14.5 + p["R_slope"] * 10.0, rel=1e-6)
    assert c.i_dump == pytest.approx(10.0, rel=1e-6)
    c = Circuit(p)
    run(c, 80.0, 0.6)        # beyond what the chopper's law reaches at full duty
    assert c.dump_mode == controller.DUMP_FULL
    assert c.v == pytest.approx(80.0 * p["R_dump"], rel=1e-6)
    assert controller.duty(c.v, c.i_dump, p["R_dump"]) == pytest.approx(1.0)
    assert c.v > controller.V_sat(14.5, p["R_slope"], p["R_dump"])


def test_cut_off_at_v_max_and_the_dump_continues_the_battery():
    """Charging a nearly full battery: the charge path opens when v_batt reaches V_max
    (located within the step), the chopper's setpoint is the battery's voltage then,
    and the bus -- so the rectifier's operating point -- does not step."""
    p = params(soc0=0.996, Q_nom=0.2)
    c = Circuit(p)
    I = 10.0
    seen = []
    msgs = run(c, I, 0.2, record=lambda c: seen.append((c.closed, c.v, c.v_t, c.V_set)))
    assert c.cutoffs == 1 and not c.closed
    k = next(j for j, s in enumerate(seen) if not s[0])
    assert seen[k - 1][2] < p["V_max"]
    assert any("charge path opened" in m and "V_max = 14.4" in m for m in msgs)
    # latched setpoint = U + v_1 at the cut-off (no current in R_0 with the path open)
    assert c.V_set == pytest.approx(c.U + c.v1, abs=2e-3)
    # the bus is continuous through the cut-off (the dump has the battery's characteristic):
    # the step there is no larger than the steps before, where U_oc climbs the knee
    jump = abs(seen[k][1] - seen[k - 1][1])
    assert jump < 2e-3 and jump < 1.5 * abs(seen[k - 1][1] - seen[k - 2][1])
    assert c.v == pytest.approx(c.V_set + p["R_slope"] * I, rel=1e-6)
    assert c.i_dump == pytest.approx(I, rel=1e-6) and c.i_b == 0.0
    # a fixed setpoint instead: the bus steps to V_dump + R_slope I
    c = Circuit(params(soc0=0.996, Q_nom=0.2, dump_latch=0, V_dump=14.0))
    run(c, I, 0.2)
    assert c.v == pytest.approx(14.0 + p["R_slope"] * I, rel=1e-6)


def test_aux_load_discharges_reconnects_the_charge_path_and_has_a_low_voltage_disconnect():
    p = params(soc0=0.995, Q_nom=0.002, P_aux_nom=50.0, V_rec=13.7)
    c = Circuit(p)
    msgs = run(c, 10.0, 0.6)           # charge to the cut-off
    assert c.cutoffs >= 1
    msgs += run(c, 0.0, 20.0)          # the aux load runs the battery down
    assert any("charge path closed" in m for m in msgs), msgs
    assert c.E["aux"] > 0.0
    # low-voltage disconnect
    c = Circuit(params(soc0=0.08, Q_nom=0.002, P_aux_nom=50.0))
    assert c.aux_on
    msgs = run(c, 0.0, 20.0)
    assert not c.aux_on and any("disconnected" in m for m in msgs)
    assert c.v_t <= p["V_lvd"] + 0.05


def test_no_zeno_chatter_when_closing_would_exceed_V_max():
    """A nearly full battery (soc0 0.98) under a 100 W aux load with V_rec = 13.6 V, fed
    rectifier pulses 70 |sin(2 pi 2.5 t)|^3 A for 2 s (10 pulses). Each pulse drives v_t
    to V_max and the path opens; with the path open the aux load holds v_t below V_rec,
    while the bus, held up by the chopper, would put the battery over V_max again the
    moment the path closed. The controller recloses only once the closed-path terminal
    voltage is below V_max, i.e. on the pulse's falling edge: one cut-off per pulse
    (measured 10, each open 63 ms; the law without that condition switched 160 680 times,
    at every located substep). The energy books still close to round-off."""
    p = params(soc0=0.98, P_aux_nom=100.0, V_rec=13.6)
    c = Circuit(p)
    f, peak = 2.5, 70.0
    opened, closed = [], []

    def i_in(t):
        return peak * abs(math.sin(2 * math.pi * f * t)) ** 3

    h = 1e-3
    for k in range(2000):
        for m in c.step(i_in(k * h), h):
            if m.startswith("charge path opened"):
                opened.append(c.t)
            elif m.startswith("charge path closed"):
                closed.append(c.t)
    assert len(opened) == c.cutoffs == 10          # one per pulse
    assert len(closed) == 10 and all(a < b for a, b in zip(opened, closed))
    # open for a good part of each pulse (tens of ms), not a substep
    assert min(b - a for a, b in zip(opened, closed)) > 0.03
    # opening on the rising edge, closing on the falling edge, in the same pulse
    for a, b in zip(opened, closed):
        assert math.floor(a * 2 * f) == math.floor(b * 2 * f)
        assert (a * 2 * f) % 1.0 < 0.5 < (b * 2 * f) % 1.0
    assert c.E["batt"] > 0.0 and c.E["dump"] > 0.0 and c.E["aux"] > 0.0
    assert abs(c.balance_residual()) < 1e-12 * c.E["in"]


def test_energy_balance_closes_to_round_off_through_every_regime():
    """Cut-off, dump regulating and full, aux load, reconnect: the books balance."""
    p = params(soc0=0.99, Q_nom=0.003, P_aux_nom=30.0, V_rec=13.9)

    def i_in(t):
        return 60.0 * max(0.0, math.sin(2 * math.pi * t)) ** 3

    c = Circuit(p)
    msgs = run(c, i_in, 12.0)
    assert c.cutoffs >= 1 and any("closed" in m for m in msgs)
    for k in ("in", "batt", "dump", "aux", "R_s", "R_0", "R_1"):
        assert c.E[k] != 0.0, k
    assert abs(c.balance_residual()) < 1e-9 * c.E["in"]


def test_soc_outside_the_table_is_reported():
    c = Circuit(params(soc0=0.999, Q_nom=0.0005, V_max=20.0))
    msgs = run(c, 20.0, 0.5)
    assert c.soc > 1.0 and any("left [0, 1]" in m for m in msgs)


# ------------------------------------------------------------------ coupling theory
def _jacobi_loop(h, C, g, n_sub, steps, di0=1.0):
    """Brute force of the linearised exchange: exact L-R source, implicit-midpoint bus."""
    a = math.exp(-h * R_I / L_I)
    i, v = di0, 0.0
    hs = h / n_sub
    for _ in range(steps):
        i_new = a * i - (1.0 - a) / R_I * v
        vv = v
        for _ in range(n_sub):
            vv = (vv * (1.0 - g * hs / (2 * C)) + hs / C * i) / (1.0 + g * hs / (2 * C))
        i, v = i_new, vv
    return math.hypot(i, v)


@pytest.mark.parametrize("g", [0.0, 1.0, 33.3])
def test_jacobi_matrix_matches_a_brute_force_loop(g):
    h, C, n = 1e-3, 0.1, 2
    m = coupling.jacobi_matrix(h, R_I, L_I, C, g, n)
    rho = coupling.spectral_radius(m)
    growth = _jacobi_loop(h, C, g, n, 400) / _jacobi_loop(h, C, g, n, 200)
    assert growth ** (1.0 / 200) == pytest.approx(rho, rel=1e-3)


def test_stability_condition_is_h_below_R_i_C_bus():
    C = 0.1
    hs = coupling.h_stable(R_I, C)
    assert hs == pytest.approx(0.0108)
    rad = lambda h: coupling.spectral_radius(coupling.jacobi_matrix(h, R_I, L_I, C, 0.0, 1))  # noqa: E731
    assert rad(0.95 * hs) < 1.0 < rad(1.05 * hs)
    # the battery and dump conductances only add damping
    rho0 = rad(1e-3)
    for g in (1.0, 10.0, 33.3, 300.0):
        assert coupling.spectral_radius(coupling.jacobi_matrix(1e-3, R_I, L_I, C, g, 2)) < rho0
    # and at 1 ms the exchange's slowest mode is within 2 % of the circuit's own
    assert rho0 == pytest.approx(coupling.exact_radius(1e-3, R_I, L_I, C, 0.0), rel=0.02)


FMU_LOOP = {"soc0": 1.0, "dump_latch": 0, "V_dump": 5.0, "R_slope": 0.1, "R_dump": 2.0, "R_src": R_I}


def _fmu_jacobi(h, C, steps, e=16.0, rel0=1e-4):
    """BatteryCircuit FMU (charge path open, chopper at full duty: the bus is C_bus
    with g = 1/R_dump = 0.5 S) against a linear R_i-L_i source in Python, exchanged
    Jacobi-fashion about the equilibrium. Returns |deviation of v_bus| per step."""
    g = 1.0 / FMU_LOOP["R_dump"]
    v_eq = (e / R_I) / (1.0 / R_I + g)
    i_eq = (e - v_eq) / R_I
    s = Slave(FMU, "jacobi", params=dict(FMU_LOOP, C_bus=C))
    try:
        port = s.port(["i_in"])
        port.set((i_eq,))
        for _ in range(int(round(20.0 * C / g / h))):     # settle on the held equilibrium current
            s.step(h)
        v = s.get("v_bus")
        assert v == pytest.approx(v_eq, rel=1e-6)
        a = math.exp(-h * R_I / L_I)
        i = i_eq * (1.0 + rel0)
        out = []
        for _ in range(steps):
            port.set((i,))
            i = a * i + (1.0 - a) * (e - v) / R_I        # the source holds v over the step
            s.step(h)
            v = s.get("v_bus")
            out.append(abs(v - v_eq))
        return out
    finally:
        s.free()


@pytest.mark.parametrize("ratio, steps", [(0.5, 60), (1.5, 30)])
def test_fmu_exchange_decays_below_and_grows_above_the_condition(ratio, steps):
    """h = ratio * R_i C_bus: the FMU's exchange error shrinks (ratio < 1) or grows
    (ratio > 1) per step by the spectral radius the analysis predicts."""
    h = 1e-3
    C = h / (ratio * R_I)
    dev = _fmu_jacobi(h, C, steps)
    n_sub = max(1, math.ceil(h / Circuit(params(**FMU_LOOP, C_bus=C)).h_sub - 1e-9))
    rho = coupling.spectral_radius(coupling.jacobi_matrix(h, R_I, L_I, C, 1.0 / FMU_LOOP["R_dump"], n_sub))
    measured = (dev[-1] / dev[steps // 2]) ** (1.0 / (steps - 1 - steps // 2))
    assert measured == pytest.approx(rho, rel=0.02)
    assert (rho < 1.0) == (ratio < 1.0)


# ------------------------------------------------------------------ FMU
def test_fmu_interface_contract():
    """Names, causalities and units other FMUs and users depend on (units defined and
    descriptions present: tests/test_fmu_contract.py, for every FMU)."""
    md = read_model_description(str(FMU))
    v = {x.name: x for x in md.modelVariables}
    contract = {"i_in": ("input", "A"), "v_bus": ("output", "V"), "v_batt": ("output", "V"),
                "soc": ("output", "1"), "i_batt": ("output", "A"), "P_batt": ("output", "W"),
                "P_dump": ("output", "W"), "P_aux": ("output", "W"), "E_batt": ("output", "J"),
                "E_dump": ("output", "J"), "E_aux": ("output", "J"), "E_in": ("output", "J"),
                "E_loss": ("output", "J"), "E_stored": ("output", "J")}
    for name, (caus, unit) in contract.items():
        assert v[name].causality == caus and v[name].unit == unit, name
    assert v["charge_open"].causality == "output" and v["charge_open"].type == "Integer"
    for p in TABLE:
        assert v[p.name].causality == "parameter", p.name


def _bits(x):
    return struct.pack("<d", x)


def _drive(s, currents, h=1e-3, names=("v_bus", "v_batt", "soc", "i_batt", "E_in", "E_dump")):
    inp, out = s.port(["i_in"]), s.port(names)
    rows = []
    for i in currents:
        inp.set((i,))
        s.step(h)
        rows.append(tuple(_bits(x) for x in out.get()) + (s.get("charge_open"),))
    return rows


def test_fmu_matches_the_physics_bit_for_bit():
    cur = [30.0 * abs(math.sin(7.0 * k * 1e-3)) for k in range(300)]
    s = Slave(FMU, "same", params={"soc0": 0.995, "Q_nom": 0.01})
    try:
        rows = _drive(s, cur, names=("v_bus", "soc", "E_in"))
    finally:
        s.free()
    c = Circuit(params(soc0=0.995, Q_nom=0.01))
    ref = []
    for i in cur:
        c.step(i, 1e-3)
        ref.append((_bits(c.v), _bits(c.soc), _bits(c.E["in"]), int(not c.closed)))
    assert rows == ref
    assert rows[-1][-1] == 1, "this run goes through the cut-off"


@pytest.mark.parametrize("bad, words", [
    ({"C_bus": -0.1}, ("parameters refused: C_bus = -0.1 F is out of range [0.001, 100]",)),
    ({"C_bus": 0.0}, ("parameters refused: C_bus = 0.0 F is out of range [0.001, 100]",)),
    ({"soc0": 1.2}, ("parameters refused: soc0 = 1.2 is out of range [0, 1]",)),
    ({"soc0": -0.01}, ("parameters refused: soc0 = -0.01 is out of range [0, 1]",)),
    ({"Q_nom": float("nan")}, ("Q_nom", "not a finite number")),
    ({"V_rec": 14.5}, ("V_rec", "V_max")),
    ({"R_slope": 0.5}, ("R_slope", "R_dump")),
    ({"dump_latch": 2}, ("parameters refused: dump_latch = 2 is out of range [0, 1]",)),
])
def test_bad_parameters_are_refused_with_a_message(bad, words):
    with pytest.raises(FmiError) as e:
        Slave(FMU, "bad", params=bad)
    for w in words:
        assert w in str(e.value), (w, str(e.value))


@pytest.mark.parametrize("value, words", [
    (float("nan"), ("i_in", "nan", "not finite")),
    (float("inf"), ("i_in", "inf")),
    (-1.0, ("input i_in = -1.0 A is out of range [0, 1000] (a bridge cannot draw current",)),
])
def test_bad_input_is_refused_with_a_message(value, words):
    s = Slave(FMU, "badin")
    try:
        s.set({"i_in": value})
        with pytest.raises(FmiError) as e:
            s.step(1e-3)
    finally:
        s.free()
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_coupling_warning_for_a_small_capacitor():
    s = Slave(FMU, "warn", params={"C_bus": 0.005})
    try:
        assert s.get("h_couple_max") == pytest.approx(0.108 * 0.005)
        s.step(1e-3)
        s.step(1e-3)
    finally:
        s.free()
    warns = [m for st, m in s.messages if "R_src*C_bus" in m]
    assert len(warns) == 1, s.messages


def test_docs_list_every_variable_and_parameter():
    """docs/battery.md carries the tables generated from the same sources as the FMU."""
    from harness.docs import parameter_table, variable_table
    from fmu_src.BatteryCircuit import VARIABLES

    text = (build.ROOT / "docs" / "battery.md").read_text()
    assert variable_table(VARIABLES) in text, "docs/battery.md variable table is stale"
    assert parameter_table(TABLE) in text, "docs/battery.md parameter table is stale"


@pytest.mark.parametrize("name, value, reason", [
    ("V_set", -1e300, "state V_set = -1e+300 V is out of range [0, 100] (a terminal voltage or V_dump)"),
    ("dump_mode", 2 ** 63, "state dump_mode = 9223372036854775808 is out of range {0, 1, 2} (off, regulating, full)"),
    ("steps", -5, "state steps = -5 is out of range [0, inf) (a count since start)"),
    ("cutoffs", -1, "state cutoffs = -1 is out of range [0, inf) (a count since start)"),
])
def test_a_state_with_a_controller_no_run_reaches_is_refused(name, value, reason):
    """setFMUstate checks the controller's part of a state as it checks the books: a
    setpoint outside the v_batt envelope, a chopper mode that does not exist or a negative
    count is refused with its reason, and the instance steps on as it was."""
    import copy

    from fmu_src.BatteryCircuit import BatteryCircuit
    from fmu_src.fmi.refusal import Refused
    s = BatteryCircuit(instance_name="blob")
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.exit_initialization_mode()
    s.do_step(0.0, 1e-3)
    state = s._get_fmu_state()
    bad = copy.deepcopy(state)
    bad["physics"][name] = value
    with pytest.raises(Refused) as refused:
        s._set_fmu_state(bad)
    assert str(refused.value) == f"setFMUstate refused: {reason}; the instance is unchanged"
    assert s._get_fmu_state() == state
    good = copy.deepcopy(state)
    s._set_fmu_state(good)                      # the untouched state is taken
    assert s.do_step(1e-3, 1e-3)

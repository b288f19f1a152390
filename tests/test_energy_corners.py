"""No energy from nothing at the corners of the parameter box (SpEhsa, BatteryCircuit).

The slaves are driven in this process (the Python classes the FMUs carry, through the
same doStep glue: envelope refusals included) with every electrical parameter at a
corner of its documented range or at its default, switching loads and buses, and the
steps and substeps a host may choose. What must hold after every accepted step:

- SpEhsa: ``E_elec + E_stored <= E_mech + tol``: the energy delivered never exceeds the
  work put in plus the energy stored at the start (E_stored is the change since the
  start), tol = 1e-9 of the books + 1e-12 J (round-off);
- the SpEhsa audit ``E_mech - E_elec - E_loss - E_stored`` within ``AUDIT_RTOL`` of the
  books (the trapezoidal loss books of a piece; 0.1 % at the paper's parameters);
- BatteryCircuit: ``E_in = E_batt + E_dump + E_aux + E_stored + E_loss`` to 1e-9 of the
  books (the implicit midpoint rule closes it to round-off), with the input current on
  and off at any rate.

The corner that broke this before: a load that switches while current flows (R_load from
5 Ohm to an open circuit, or R_comp = 1e9 Ohm against R_ext = 3 Ohm at each reversal):
the trapezoid of R i^2 over a piece many electrical time constants long booked
R h/2 i0^2 for an energy of L_i i0^2/2 (57 kJ delivered for 1.3 J of work). Such a
piece now books the loop's power balance (``sp_ehsa.absorber.STIFF_PIECE``). And on
the bridge, a rotor-inductance mode ringing through zero within a piece ran the diode
pair backwards where the piece's end read as conducting again (61 % of the books from
nothing): the block is now located as a regime change.
"""

import math

import pytest
from hypothesis import HealthCheck, Phase, example, given, settings
from hypothesis import strategies as st

from fmu_src.BatteryCircuit import BatteryCircuit
from fmu_src.battery.params import TABLE as BATTERY_TABLE
from fmu_src.SpEhsa import SpEhsa
from fmu_src.sp_ehsa.absorber import BELT_RESOLVE, Absorber
from fmu_src.sp_ehsa.params import DEFAULTS

SETTINGS = settings(max_examples=40, deadline=None, derandomize=True, database=None,
                    suppress_health_check=list(HealthCheck), phases=[Phase.explicit, Phase.generate])
#: round-off margin of the passivity check, as tests/fuzz_runner.py
ENERGY_RTOL, ENERGY_ATOL = 1e-9, 1e-12
#: audit bound over the box: the loss books are trapezoidal per piece, and a load that
#: switches every few steps leaves a transient they over-count (never under: the
#: passivity check above is the one that matters for energy from nothing)
AUDIT_RTOL = 0.35

#: corners of the electrical parameters (low end, the paper's value, high end); an
#: open lower bound (K_gen, K_i, R_comp, R_ext) is taken 1e-3 of the way to the default
CORNERS = {
    "K_gen": (1e-4, 0.098, 1.0),
    "R_i": (0.01, 0.108, 1e4),
    "L_i": (1e-5, 5e-5, 1.0),
    "R_comp": (6.8e-6, 6.8, 1e9),
    "R_ext": (3.01e-6, 3.01, 1e9),
}
LOADS = (1e-6, 0.05, 5.0, 1e4, 1e9)


def electromechanical_mode(p):
    """(omega_e h_max, zeta) of the rotor-inductance mode at the smallest loop resistance
    the load mode allows: omega_e^2 = B K_i K_gen G / (M L_i) (stroke side), zeta =
    R_min / (2 L_i omega_e); R_min = R_i (+ min(R_comp, R_ext) in load_mode 0; R_load
    may go to 0 in load_mode 1)."""
    a = Absorber(p)
    w2 = max(a.B[f] * p["K_i"] * p["K_gen"] * a.G / (a.M[f] * p["L_i"]) for f in (True, False))
    we = math.sqrt(w2)
    R_min = p["R_i"] + (min(p["R_comp"], p["R_ext"]) if p["load_mode"] == 0 else 0.0)
    return we * p["h_max"], R_min / (2.0 * p["L_i"] * we)


@st.composite
def spehsa_cases(draw):
    p = {name: draw(st.sampled_from(values)) for name, values in CORNERS.items()}
    p["K_i"] = draw(st.sampled_from(sorted({p["K_gen"], 1.0})))     # K_i >= K_gen (slave check)
    p["load_mode"] = draw(st.integers(0, 2))
    p["h_max"] = draw(st.sampled_from((1e-3, 1e-4)))
    loads = draw(st.lists(st.sampled_from(LOADS), min_size=1, max_size=3))
    every = draw(st.integers(1, 10))
    amp, f = draw(st.sampled_from(((0.01, 2.0), (0.02, 10.0), (0.003, 30.0))))
    h = draw(st.sampled_from((1e-3, 2e-3, 1e-4)))
    v_bus = draw(st.sampled_from((0.0, 12.0, 48.0)))
    return p, loads, every, amp, f, h, v_bus


def run_spehsa(p, loads, every, amp, f, h, v_bus, n=100):
    """Drive the SpEhsa slave with a stroke sine (instantaneous v) and R_load switching
    through ``loads`` every ``every`` steps; yield the absorber after each accepted step
    (the run ends at the first refused one)."""
    s = SpEhsa(instance_name="corners")
    for k, v in p.items():
        setattr(s, k, v)
    s.x, s.v, s.R_load, s.v_bus = 0.02, 0.0, loads[0], v_bus
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.exit_initialization_mode()
    w = 2.0 * math.pi * f
    for k in range(n):
        t = k * h
        s.x, s.v = 0.02 + amp * math.sin(w * t), amp * w * math.cos(w * t)
        s.R_load = loads[(k // every) % len(loads)]
        if not s.do_step(t, h):
            return
        yield s.physics


def books(a):
    """(passivity excess, audit residual, scale) of an absorber's energy books [J]."""
    stored = a.stored_energy() - a.E_stored0
    loss = a.loss_energy()
    scale = abs(a.E_mech) + a.E_elec + abs(loss) + abs(stored)
    return a.E_elec + stored - a.E_mech, a.E_mech - a.E_elec - loss - stored, scale


@SETTINGS
@given(spehsa_cases())
@example((dict(DEFAULTS, load_mode=1), (5.0, 1e9), 10, 0.01, 2.0, 1e-3, 12.0))   # the defect below
def test_spehsa_never_delivers_more_than_it_is_given(case):
    """E_elec + E_stored <= E_mech (+ round-off) and the audit within AUDIT_RTOL after every
    accepted step, at the corners of the electrical box, the rotor-inductance mode
    overdamped, resolved by the substep or ringing many times within it."""
    p, *drive = case
    params = dict(DEFAULTS, **p)
    for a in run_spehsa(p, *drive):
        excess, residual, scale = books(a)
        assert excess <= ENERGY_RTOL * scale + ENERGY_ATOL, (excess, scale, a.E)
        assert abs(residual) <= AUDIT_RTOL * scale + ENERGY_ATOL, (residual, scale, a.E)


@pytest.mark.parametrize("loads", [(5.0, 1e9), (1e-6, 1e9), (1e9, 5.0)])
def test_a_load_switched_while_current_flows_creates_nothing(loads):
    """The defect's own case: the paper's parameters in load_mode 1, R_load switching
    between 5 Ohm and an open circuit every 10 ms. Before: E_elec = 57 kJ for E_mech =
    1.3 J. Now the books close to 2e-3 of E_mech (measured 1.0e-3 short <-> open, 1e-4
    5 Ohm <-> open) and E_elec stays below the work."""
    p = {"load_mode": 1}
    last = None
    for last in run_spehsa(p, loads, 10, 0.01, 2.0, 1e-3, 12.0, n=200):
        excess, residual, scale = books(last)
        assert excess <= ENERGY_RTOL * scale + ENERGY_ATOL
    assert last is not None and last.steps == 200
    assert 0.0 < last.E_elec < last.E_mech
    assert abs(books(last)[1]) <= 2e-3 * last.E_mech


def test_underdamped_fast_mode():
    """The books of a mode that rings many times per substep: K_gen = K_i = 1, R_i = 0.01
    Ohm, L_i = 1e-5 H, a near-short load, omega_e h_max = 68. The trapezoid of i^2 over
    such a piece delivered 9 % of the books more than it was given at the default 1 ms;
    the loop's power balance (``absorber.STIFF_EXCESS``) bounds it now."""
    p = {"K_gen": 1.0, "K_i": 1.0, "R_i": 0.01, "L_i": 1e-5, "R_comp": 1e-6, "load_mode": 1}
    for a in run_spehsa(p, (1e9, 0.05, 1e4), 7, 0.01, 2.0, 1e-3, 0.0):
        excess, residual, scale = books(a)
        assert excess <= ENERGY_RTOL * scale + ENERGY_ATOL, (excess, scale)


@pytest.mark.parametrize("K", [0.3, 1.0])
def test_a_mode_ringing_through_zero_on_the_bridge_converges(K):
    """The bridge (load_mode 2: the loop resistance is R_i alone) at R_i = 0.01 Ohm, K_gen
    = K_i = K: the rotor-inductance mode rings (zeta 0.011 / 0.003, omega_e h_max 9 / 30)
    and its current swings through zero while the EMF is still above v_bus + 2 V_f, so a
    piece ends conducting again. The pair blocking at the zero was not located there: the
    piece ran the pair backwards (the bus driving the rotor) and booked it as delivered:
    at K = 0.3, 61 % of the books more than given, E_mech 113 J for 199 J. Now: no
    energy from nothing after any step, and the default h_max = 1 ms within 1 % (E_mech)
    and 2 % (E_elec) of h_max = 10 us (measured 0.03 % / 0.7 %, 0.004 % / 0.2 %), the
    audit within 1 %."""
    p = {"K_gen": K, "K_i": K, "R_i": 0.01, "L_i": 5e-5, "load_mode": 2}
    drive = ((1e-6, 1e9), 7, 0.003, 30.0, 2e-3, 48.0)
    assert electromechanical_mode(dict(DEFAULTS, **p))[1] < 0.05
    for a in run_spehsa(p, *drive):
        excess, residual, scale = books(a)
        assert excess <= ENERGY_RTOL * scale + ENERGY_ATOL, (excess, scale)
    assert a.steps == 100 and abs(residual) <= 1e-2 * scale
    for ref in run_spehsa(dict(p, h_max=1e-5), *drive):
        pass
    assert ref.steps == 100 and ref.E_elec > 0.1 * ref.E_mech
    assert a.E_mech == pytest.approx(ref.E_mech, rel=1e-2)
    assert a.E_elec == pytest.approx(ref.E_elec, rel=2e-2)


@pytest.mark.parametrize("k_c, r_pp, load_mode", [(1e10, 0.28, 1), (1e7, 0.1, 0), (8.33e6, 0.1, 2), (1e9, 0.02, 0)])
def test_a_belt_mode_ringing_within_h_max_is_resolved(k_c, r_pp, load_mode):
    """A stiff belt on a light reflected mass rings at omega_b = sqrt(k_c / M) several
    times per h_max (omega_b h_max = 425, 5.5, 5.0, 11): the sign changes of the belt
    power inside a substep went unseen, the piece ran with the wrong direction's
    efficiency and booked negative gear losses (-14 % of the books at k_c = 1e10 N/m,
    r_pp = 0.28 m) or, on a fast sine, more energy than it was given. The substep is now
    at most BELT_RESOLVE / omega_b where the belt mode rings: every loss book >= 0 and
    nothing from nothing after every step, and 1 ms steps within 1 % (E_mech) of a run
    at a tenth of the substep (or 1 us, the lowest h_max)."""
    p = {"k_c": k_c, "r_pp": r_pp, "load_mode": load_mode}
    a0 = Absorber(dict(DEFAULTS, **p))
    assert a0.omega_b * DEFAULTS["h_max"] > 4.0                     # the corner rings within h_max
    assert a0.h_max == pytest.approx(BELT_RESOLVE / a0.omega_b, rel=1e-15)
    for drive in ((0.01, 2.0, 1e-3), (0.02, 10.0, 1e-3), (0.003, 30.0, 1e-3)):
        for a in run_spehsa(p, (5.0, 0.05), 7, *drive, 12.0):
            excess, residual, scale = books(a)
            assert excess <= ENERGY_RTOL * scale + ENERGY_ATOL, (excess, scale)
            for term in ("gear", "fric", "machine", "copper", "diode", "belt"):
                assert getattr(a, "E_" + term) >= -ENERGY_RTOL * scale, (term, a.E)
        assert a.steps == 100
        for ref in run_spehsa(dict(p, h_max=max(1e-6, 0.1 * a.h_max)), (5.0, 0.05), 7, *drive, 12.0):
            pass
        assert a.E_mech == pytest.approx(ref.E_mech, rel=1e-2)


def test_the_paper_parameter_sets_keep_h_max():
    """The belt cap leaves every parameter set of the paper at its h_max (omega_b h_max
    0.41 .. 1.10 with either efficiency model), so their results are unchanged."""
    from fmu_src.sp_ehsa.params import parameter_set
    for name in ("motorcycle", "prototype"):
        for em in (0, 1):
            a = Absorber(dict(parameter_set(name), efficiency_model=em))
            assert a.omega_b * a.p["h_max"] < 0.6 * BELT_RESOLVE and a.h_max == a.p["h_max"]


@pytest.mark.parametrize("p, v0", [({"K_gen": 1.0, "K_i": 1.0, "r_pp": 0.001}, 0.0628),
                                   ({"K_gen": 0.3, "K_i": 0.3}, 0.5), ({"K_gen": 0.3, "K_i": 0.3, "load_mode": 1}, 0.5),
                                   ({"K_gen": 0.3, "K_i": 0.3, "load_mode": 2}, 0.5), ({}, 0.5)])
def test_a_moving_start_with_a_strong_generator_creates_nothing(p, v0):
    """A start at a stroke speed (the rotor at it, the belt slack, the current at its
    quasi-static value) with a strong generator: the rotor is braked within a sliver of
    the first piece, where the trapezoids of i^2 and of e i booked R h/2 i0^2 (51 J
    delivered for 8 J released at K_gen = K_i = 1, r_pp = 1 mm; 0.06 J beyond the work
    at K = 0.3, 0.5 m/s). Such a piece now books its exact dissipation (the work less
    the energy stored): nothing from nothing after any step, the audit within 1 % after
    the first steps, and the paper's parameters unchanged (their pieces never deliver
    more than they dissipate)."""
    a = Absorber(dict(DEFAULTS, **p))
    a.start(0.02, v0, 5.0, 12.0)
    for k in range(20):
        a.step(0.02 + v0 * k * 1e-3, v0, 5.0, 12.0, 1e-3)
        excess, residual, scale = books(a)
        assert excess <= ENERGY_RTOL * scale + ENERGY_ATOL, (k, excess, scale)
    assert abs(residual) <= 1e-2 * scale, (residual, scale)
    assert a.E_elec > 0.0


# ------------------------------------------------------------------ BatteryCircuit
_BATTERY = [p for p in BATTERY_TABLE if p.kind == "real"]


def _corner(p):
    lo = p.lo * (1.0 + 1e-3) if p.lo_open and p.lo != 0.0 else (1e-3 * p.value if p.lo_open else p.lo)
    return (lo, p.value, p.hi if math.isfinite(p.hi) else 10.0 * p.value)


@st.composite
def battery_cases(draw):
    moved = draw(st.lists(st.sampled_from(_BATTERY), min_size=1, max_size=4, unique_by=lambda p: p.name))
    p = {q.name: draw(st.sampled_from(_corner(q))) for q in moved}
    p["dump_latch"] = draw(st.integers(0, 1))
    currents = draw(st.lists(st.sampled_from((0.0, 0.5, 5.0, 60.0, 1000.0)), min_size=1, max_size=3))
    every = draw(st.integers(1, 20))
    h = draw(st.sampled_from((1e-3, 1e-4, 5e-3)))
    return p, currents, every, h


@SETTINGS
@given(battery_cases())
def test_battery_gives_out_no_more_than_it_takes(case):
    """BatteryCircuit at the corners of its parameter box (up to four parameters at once
    at an end of their range), the bridge current switching between 0 and 1 kA: after
    every accepted step the books balance to round-off and every dissipating book (dump,
    auxiliary load, resistive loss) is >= 0, so nothing leaves the circuit (battery
    included) that was not put in or stored in it at the start."""
    p, currents, every, h = case
    s = BatteryCircuit(instance_name="corners")
    for k, v in p.items():
        setattr(s, k, v)
    s.i_in = currents[0]
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    try:
        s.exit_initialization_mode()
    except ValueError:
        return          # a cross-check refused the set (V_rec above V_max, ...): not a run
    for k in range(200):
        s.i_in = currents[(k // every) % len(currents)]
        if not s.do_step(k * h, h):
            break
        c = s.physics
        E = c.E
        stored = c.stored_energy() - c.E_stored0
        scale = sum(abs(x) for x in E.values()) + abs(stored) + abs(c.E_stored0)
        margin = ENERGY_RTOL * scale + ENERGY_ATOL
        loss = c.loss_energy()
        total = E["batt"] + E["dump"] + E["aux"] + stored + loss
        assert abs(E["in"] - total) <= margin, (E, stored)
        for name in ("in", "dump", "aux", "R_s", "R_0", "R_1"):
            assert E[name] >= -margin, (name, E)

"""SP-EHSA physics: eq. (4)-(5), asymmetry, energy audit, passivity, numerics.

Expected values come from the paper's equations written out here or in
tests/reference_spehsa.py (eq4_mass, eq5_damping, Reference), never from the model's
own functions. Hand numbers for the default table: G = 13.5/0.020 = 675 rad/m,
eta = 0.98 * 0.95 * 0.87 = 0.80997, the Coulomb force while the stroke drives the
train T_cu G/eta = 0.0327 * 675/0.80997 = 27.25 N.
"""

import math

import numpy as np
import pytest

from conftest import run_sine
from fmu_src.sp_ehsa import drivetrain, generator
from fmu_src.sp_ehsa.absorber import Absorber
from reference_spehsa import Reference, eq4_mass, eq5_damping

G_HAND = 13.5 / 0.020
ETA_HAND = 0.98 * 0.95 * 0.87
F_COULOMB = 0.0327 * G_HAND / ETA_HAND          # 27.25 N


def _ideal(p, **kw):
    """Paper conditions: no friction, no backlash, paper efficiency convention."""
    q = dict(p)
    q.update(T_cu=0.0, f_vi=0.0, backlash=0.0, efficiency_model=0)
    q.update(kw)
    return q


def _record_force():
    rows = []

    def rec(a, t):
        rows.append((t, a.F_mean))
    return rows, rec


def _fit_sine_force(rows, amp, freq, h, t_skip=1.0, select=None):
    t = np.array([r[0] for r in rows]) - 0.5 * h  # F_mean belongs to the step midpoint
    f = np.array([r[1] for r in rows])
    w = 2 * np.pi * freq
    v = amp * w * np.cos(w * t)
    a = -amp * w * w * np.sin(w * t)
    m = t > t_skip
    if select is not None:
        m &= select(v)
    A = np.c_[a, v, np.ones_like(t)][m]
    coef, *_ = np.linalg.lstsq(A, f[m], rcond=None)
    return coef


@pytest.mark.parametrize("R", [2.0, 5.0, 15.0, 94.0])
def test_damping_slope_is_eq5(motorcycle, R):
    """The fitted force-velocity slope equals eq. (5) at every load (rigid belt)."""
    p = _ideal(motorcycle, load_mode=1, k_c=1e9)
    rows, rec = _record_force()
    run_sine(p, amp=0.01, freq=1.0, t_end=3.0, R_load=R, record=rec)
    m, c, _ = _fit_sine_force(rows, 0.01, 1.0, 1e-3)
    assert c == pytest.approx(eq5_damping(p, R, 2 * np.pi), rel=2e-3)
    assert m == pytest.approx(eq4_mass(p, 1 / 0.98, 1 / 0.95, 1 / 0.87), rel=1e-2)


@pytest.mark.parametrize("R", [2.0, 15.0])
def test_efficiency_by_power_flow_gives_eq5_while_the_stroke_drives(motorcycle, R):
    """efficiency_model 1 (the default): while the belt drives the generator (both
    strokes, the electrical force dominating) each stage takes 1/eta, so the slope is
    eq. (5) exactly as in the paper's convention; friction adds +-T_cu G/eta."""
    p = dict(motorcycle, load_mode=1, k_c=1e9, backlash=0.0, efficiency_model=1)
    rows, rec = _record_force()
    run_sine(p, amp=0.01, freq=1.0, t_end=3.0, R_load=R, record=rec)
    amp, w = 0.01, 2 * np.pi
    t = np.array([r[0] for r in rows]) - 0.5e-3
    f = np.array([r[1] for r in rows])
    v, a = amp * w * np.cos(w * t), -amp * w * w * np.sin(w * t)
    keep = (t > 1.0) & (np.abs(v) > 0.3 * amp * w)      # the rotor well out of the friction band
    A = np.c_[a, v, np.sign(v)][keep]
    (m, c, fc), *_ = np.linalg.lstsq(A, f[keep], rcond=None)
    assert c == pytest.approx(eq5_damping(p, R, w), rel=2e-3)
    assert fc == pytest.approx(F_COULOMB, rel=1e-2)


def test_eq4_matches_hand_value(motorcycle):
    """Eq. (4) written out by hand for the default table."""
    p = motorcycle
    r, k_ec, k_mul = p["r_pp"], p["k_ec"], p["k_mul"]
    e_pp, e_ec, e_mul = p["eta_pp"], p["eta_ec"], p["eta_mul"]
    hand = (k_ec ** 2 * k_mul ** 2 * (p["J_gen"] + p["J_mul"]) / (r ** 2 * e_pp * e_ec * e_mul)
            + k_ec ** 2 * p["J_ec"] / (r ** 2 * e_pp * e_ec) + p["J_pp"] / (r ** 2 * e_pp)
            + p["J_pl"] / (p["r_pl"] ** 2 * e_pp))
    assert drivetrain.m_eq(p) == pytest.approx(hand, rel=1e-12)
    # eq. (5) at omega = 0 for Section V's compression load
    G = k_ec * k_mul / r
    c_hand = G ** 2 * p["K_i"] * p["K_gen"] / ((p["R_i"] + 6.80) * e_pp * e_ec * e_mul)
    assert generator.c_eq(p, 6.80) == pytest.approx(c_hand, rel=1e-12)


def test_compression_extension_asymmetry(motorcycle):
    """load_mode 0: c_comp / c_ext = (R_ext + R_i) / (R_comp + R_i)."""
    p = _ideal(motorcycle, load_mode=0, k_c=1e9)
    rows, rec = _record_force()
    amp, freq = 0.01, 1.0
    run_sine(p, amp=amp, freq=freq, t_end=4.0, record=rec)
    v_min = 0.2 * amp * 2 * np.pi * freq  # keep away from the switch at v = 0
    _, c_comp, _ = _fit_sine_force(rows, amp, freq, 1e-3, select=lambda v: v > v_min)
    _, c_ext, _ = _fit_sine_force(rows, amp, freq, 1e-3, select=lambda v: v < -v_min)
    expected = (3.01 + 0.108) / (6.80 + 0.108)
    assert c_comp / c_ext == pytest.approx(expected, rel=1e-2)
    assert c_comp == pytest.approx(eq5_damping(p, 6.80), rel=1e-2)
    assert c_ext == pytest.approx(eq5_damping(p, 3.01), rel=1e-2)


def _closure(a):
    E = a.E
    return E["mech"] - E["elec"] - a.loss_energy() - (a.stored_energy() - a.E_stored0)


CASES = {
    "mode0 default": ({}, dict(amp=0.01, freq=1.0)),
    "mode1 5 ohm": ({"load_mode": 1}, dict(amp=0.01, freq=2.0)),
    "mode2 bridge 5 V": ({"load_mode": 2}, dict(amp=0.015, freq=2.0, v_bus=5.0)),
    "backlash 1 mm": ({"backlash": 1e-3}, dict(amp=0.01, freq=2.0)),
    "end stops hit": ({}, dict(amp=0.024, freq=1.0)),
    "paper efficiency": ({"efficiency_model": 0}, dict(amp=0.01, freq=3.0)),
}


@pytest.mark.parametrize("case", list(CASES))
def test_energy_audit_10s(motorcycle, case):
    """E_mech = E_elec + E_loss + change of stored energy within 0.1 % over 10 s,
    with every loss computed from its own mechanism."""
    over, sig = CASES[case]
    p = dict(motorcycle, **over)
    a = run_sine(p, t_end=10.0, **sig)
    assert a.E["mech"] > 1.0
    assert abs(_closure(a)) < 1e-3 * a.E["mech"]
    if case == "end stops hit":
        assert a.E["stop"] > 0.0 and a.stop_hits == 20
    if case == "mode2 bridge 5 V":
        assert a.E["elec"] > 0.1 * a.E["mech"] and a.E["diode"] > 0.0


@pytest.mark.parametrize("freq", [1.0, 2.0])
def test_energy_audit_with_end_stops_and_instantaneous_velocities(motorcycle, freq):
    """A 22 mm sine on the 40 mm stroke (2 mm into each stop) sent as x(t_k) and the
    instantaneous x'(t_k), as a coupled vehicle does: the audit closes to 0.1 % over
    10 s as with chord velocities. It holds because belt clamp and end stops follow one
    path between the mounts, x_end + v_c t (README, "Input reconstruction"), so the
    work done on the absorber is v_c times the whole impulse. (Stops on the plain hold
    x_k + v_k t while the clamp moves at v_c left 0.51 % at 1 Hz, 0.56 % at 2 Hz.)
    Measured: 3.6e-6 at 1 Hz, 1.0e-5 at 2 Hz. Each period enters both stops once."""
    a = run_sine(motorcycle, amp=0.022, freq=freq, t_end=10.0, instantaneous=True)
    assert a.E["mech"] > 100.0 and a.E["stop"] > 0.01 * a.E["mech"]
    assert abs(_closure(a)) < 1e-3 * a.E["mech"], _closure(a) / a.E["mech"]
    assert a.stop_hits == 2 * round(10.0 * freq)
    # the same stroke with chord velocities: the stops take the same energy to 1 %
    # (v_c is the step-mean velocity to second order)
    b = run_sine(motorcycle, amp=0.022, freq=freq, t_end=10.0)
    assert a.E["stop"] == pytest.approx(b.E["stop"], rel=1e-2)
    assert a.E["mech"] == pytest.approx(b.E["mech"], rel=1e-2)


@pytest.mark.parametrize("period", [0.5, 0.04])
def test_energy_audit_with_R_load_switching(motorcycle, period):
    """load_mode 1 with R_load stepping 3 <-> 8 Ohm every ``period`` (a host's load
    switch), 10 mm at 2 Hz for 10 s: the audit closes to 0.1 %. The current settles to a
    new R_load within L_i/(R_i + R_load) = 6-16 us, so a change is a regime switch at
    the step's start and the first piece is located to h/128; booked trapezoidally over
    the whole 1 ms piece it left -0.14 % (0.5 s) and -0.87 % (40 ms). Measured: -2.8e-5
    and -1.05e-4."""
    p = dict(motorcycle, load_mode=1)
    a = Absorber(p)
    h, n, w = 1e-3, 10000, 2 * math.pi * 2.0
    x = [0.02 + 0.01 * math.sin(w * k * h) for k in range(n + 1)]
    R = [3.0 if (k * h // period) % 2 == 0 else 8.0 for k in range(n)]
    a.start(x[0], (x[1] - x[0]) / h, R[0], 12.0)
    for k in range(n):
        a.step(x[k], (x[k + 1] - x[k]) / h, R[k], 12.0, h)
    assert a.E["mech"] > 100.0 and a.E["elec"] > 0.5 * a.E["mech"]
    assert abs(_closure(a)) < 1e-3 * a.E["mech"], _closure(a) / a.E["mech"]


@pytest.mark.parametrize("case", ["mode0 default", "mode2 bridge 5 V", "backlash 1 mm", "end stops hit"])
def test_passive_at_every_step(motorcycle, case):
    """E_elec <= E_mech (+ the energy stored at the start, zero from rest) at every
    communication point, and no loss term ever decreases."""
    over, sig = CASES[case]
    p = dict(motorcycle, **over)
    prev = {}
    bad = []

    def rec(a, t):
        if a.E["elec"] > a.E["mech"] + a.E_stored0 + 1e-12:
            bad.append(("elec>mech", t))
        for k, v in a.E.items():
            if k not in ("mech",) and v < prev.get(k, 0.0) - 1e-12:
                bad.append((k, t))
            prev[k] = v
    run_sine(p, t_end=4.0, record=rec, phase=-math.pi / 2, **sig)
    assert not bad, bad[:5]


def test_moving_start_gives_back_at_most_its_initial_energy(motorcycle):
    """Started at full stroke speed the rotor holds kinetic energy; what the load gets
    beyond E_mech is bounded by it."""
    worst = []

    def rec(a, t):
        worst.append(a.E["elec"] - a.E["mech"] - a.E_stored0)
    a = run_sine(dict(motorcycle), amp=0.01, freq=1.0, t_end=1.0, record=rec)
    assert a.E_stored0 > 0.0
    assert max(worst) <= 1e-12


def test_direction_dependent_efficiency_never_creates_energy(motorcycle):
    """Open circuit (inertia only): the rotor gives back its kinetic energy twice per
    cycle. The paper's 1/eta-always convention then books a gear gain as large as the
    loss; efficiency by power flow loses in both directions."""
    base = dict(motorcycle, load_mode=1, T_cu=0.0)
    a0 = run_sine(dict(base, efficiency_model=0), amp=0.01, freq=3.0, t_end=2.0, R_load=1e8)
    a1 = run_sine(dict(base, efficiency_model=1), amp=0.01, freq=3.0, t_end=2.0, R_load=1e8)
    ke_peak = 0.5 * eq4_mass(base, 1.0, 1.0, 1.0) * (0.01 * 2 * np.pi * 3.0) ** 2
    assert abs(a0.E["gear"]) < 0.05 * ke_peak            # no net loss: energy was created back
    assert a1.E["gear"] > 0.5 * ke_peak                   # a real train loses every stroke
    assert a1.E["mech"] > a0.E["mech"]                    # the loss is drawn from the stroke


def test_piecewise_linear_input_independent_of_communication_step(motorcycle):
    """A stroke that is exactly piecewise linear on a 10 ms grid is the same input at
    1, 2, 5 and 10 ms steps, and the FMU cuts the longer steps into the same 1 ms
    (h_max) pieces: F_end, E_elec, E_mech and the rotor speed at every knot agree to
    round-off (1e-10 of their scale)."""
    p = dict(motorcycle)
    rng = np.random.default_rng(3)
    knots = 0.02 + np.cumsum(rng.normal(0.0, 6e-4, 301))  # 3 s of 10 ms segments
    knots = np.clip(knots, 0.004, 0.036)

    def run(h):
        rows = []
        a = Absorber(p)
        sub = int(round(0.01 / h))
        v0 = (knots[1] - knots[0]) / 0.01
        a.start(knots[0], v0, 5.0, 0.0)
        for j in range(len(knots) - 1):
            v = (knots[j + 1] - knots[j]) / 0.01
            for s in range(sub):
                a.step(knots[j] + v * s * h, v, 5.0, 0.0, h)
            rows.append((a.F_end, a.E["elec"], a.E["mech"], a.u))
        return np.array(rows)

    ref = run(1e-3)
    assert ref[-1, 1] > 1.0
    for h in (2e-3, 5e-3, 1e-2):
        got = run(h)
        assert np.all(np.abs(got - ref) <= 1e-10 * np.abs(ref).max(axis=0)), (h, np.abs(got - ref).max(axis=0))


def test_substep_convergence(motorcycle):
    """h_max 1 ms, 0.25 ms, 62.5 us (backlash 0.5 mm): the harvested energy, booked by
    the trapezoidal rule, converges at second order (successive differences shrink
    16x; 10..25 accepted); the absorbed energy, an impulse exact within a regime, at
    first order, through the switches located to h_max/128 (4x; 2..8 accepted)."""
    p = dict(motorcycle, backlash=5e-4)
    runs = [run_sine(dict(p, h_max=hm), amp=0.01, freq=2.0, t_end=1.0) for hm in (1e-3, 2.5e-4, 6.25e-5)]
    e = [a.E["elec"] for a in runs]
    m = [a.E["mech"] for a in runs]
    assert 10.0 < (e[0] - e[1]) / (e[1] - e[2]) < 25.0, e
    assert 2.0 < (m[0] - m[1]) / (m[1] - m[2]) < 8.0, m
    assert abs(e[0] - e[2]) < 2e-5 * e[2]


@pytest.mark.parametrize("L_i", [1e-6, 5e-5, 1e-3])
def test_current_never_limits_the_step(motorcycle, L_i):
    """The electrical time constant L_i/(R_i+R) is 0.2 us .. 0.2 ms here; at the default
    1 ms step (h_max 1 ms) the exact update follows the independent reference (scipy,
    stiff) for every L_i: force and current at every step within 2e-4 of their peaks,
    E_elec within its trapezoidal booking error (1e-3). An explicit update would need
    steps below the time constant."""
    p = dict(motorcycle, load_mode=1, L_i=L_i)
    h, T_seg, R = 1e-3, 5e-3, 5.0
    t = np.arange(51) * T_seg
    knots = 0.02 + 0.01 * np.sin(2 * np.pi * 4.0 * t)
    ref = Reference(load_mode=1, L_i=L_i).run(knots, T_seg, h, R_load=R)
    a = Absorber(p)
    slopes = np.diff(knots) / T_seg
    a.start(knots[0], slopes[0], R, 0.0)
    F, i = [], []
    for k in range(250):
        j = k // 5
        a.step(knots[j] + slopes[j] * (k - 5 * j) * h, slopes[j], R, 0.0, h)
        F.append(a.F_mean)
        i.append(a.i)
    assert np.abs(np.array(F) - ref["F_mean"]).max() < 2e-4 * np.abs(ref["F_mean"]).max()
    assert np.abs(np.array(i) - ref["i_gen"]).max() < 2e-4 * np.abs(ref["i_gen"]).max()
    assert a.E["elec"] == pytest.approx(ref["E_elec"][-1], rel=1e-3)


def test_friction_does_not_chatter_at_rest(motorcycle):
    """Stop the stroke after a compression: the rotor spins down and stays, with
    no sign reversals of the force beyond the belt's decaying ring-down."""
    p = dict(motorcycle)
    a = Absorber(p)
    h = 1e-3
    a.start(0.02, 0.05, 6.8, 0.0)
    for k in range(100):
        a.step(0.02 + 0.05 * k * h, 0.05, 6.8, 0.0, h)
    u_hist = []
    for k in range(2000):
        a.step(0.025, 0.0, 6.8, 0.0, h)
        u_hist.append(a.u)
    tail = np.array(u_hist[1000:])
    assert np.max(np.abs(tail)) < 1e-6
    assert abs(a.F_end) <= F_COULOMB * 1.01  # the belt holds at most the friction at standstill


def test_quasi_static_force_is_friction_plateau(motorcycle):
    """At 1.2 mm/s (the paper's 10 mm, 0.03 Hz triangle, 10 ohm) the rotor turns at
    675 * 0.0012 = 0.81 rad/s, above omega_eps, and the force settles at the Coulomb
    level plus a small electrical part, by hand:
        T_cu G/(eta_pp eta_ec eta_mul) + G^2 K_i K_gen v/((R_i + R) eta)
        = 0.0327 * 675/0.80997 + 675^2 * 0.098^2 * 0.0012/(10.108 * 0.80997) = 27.89 N."""
    p = dict(motorcycle, load_mode=1)
    a = Absorber(p)
    h = 1e-2
    v = 0.0012
    a.start(0.02, v, 10.0, 0.0)
    f = []
    for k in range(500):
        a.step(0.02 + v * k * h, v, 10.0, 0.0, h)
        f.append(a.F_end)
    f = np.array(f[100:])
    hand = 0.0327 * 675.0 / 0.80997 + 675.0 ** 2 * 0.098 ** 2 * v / (10.108 * 0.80997)
    assert hand == pytest.approx(27.89, abs=0.005)
    assert np.all(np.abs(f - hand) < 1e-9 * hand)       # settled: the belt rings down in 23 ms


def test_end_stop_force_and_hits(spehsa_fmu):
    """Through the FMU: the stroke runs 3 mm into the compression stop at 50 mm/s and
    back, then 3 mm into the extension stop and back (chord velocities). At the end of
    each step in contact the stop pushes with max(0, k_stop p + c_stop p'), p the
    penetration: k p + c V going in; coming out at 50 mm/s it lets go while
    p < c_stop V/k_stop = 0.2 mm (the rubber recovers slower than it is released).
    Outside, F_stop = 0. stop_hits counts the two excursions."""
    from harness.drive import drive
    k, c, s, V = 5e5, 2000.0, 0.040, 0.05
    legs = [(0.036, +1), (0.043, -1), (0.020, -1), (-0.003, +1), (0.020, 0)]

    def motion(t):
        x = np.empty_like(t)
        for n, tn in enumerate(t):
            pos, tt = 0.036, tn
            for (a, _), (b, _) in zip(legs, legs[1:]):
                dur = abs(b - a) / V
                if tt <= dur:
                    pos = a + np.sign(b - a) * V * tt
                    break
                tt -= dur
                pos = b
            x[n] = pos
        return x
    r = drive(motion, 1.2, 1e-3, outputs=("F_stop", "stop_hits"), fmu=spehsa_fmu, name="stops")
    x, v = r["x"], r["v"]
    pen_c, pen_e = x - s, -x
    hand = np.where(pen_c > 0, np.maximum(0.0, k * pen_c + c * v), 0.0) \
        - np.where(pen_e > 0, np.maximum(0.0, k * pen_e - c * v), 0.0)
    assert np.allclose(r["F_stop"], hand, rtol=1e-9, atol=1e-9), np.abs(r["F_stop"] - hand).max()
    assert r["F_stop"].max() == pytest.approx(k * 0.003 + c * V, rel=1e-6)     # 1600 N at 3 mm going in
    assert r["F_stop"].min() == pytest.approx(-(k * 0.003 + c * V), rel=1e-6)
    released = (pen_c > 0) & (pen_c < c * V / k) & (v < 0)
    assert released.any() and np.all(r["F_stop"][released] == 0.0)
    assert r["stop_hits"][-1] == 2 and r["stop_hits"].min() == 0

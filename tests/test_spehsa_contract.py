"""What the README promises a host about SpEhsa, checked through FMPy with the values
written out by hand: output modes, signs, steady states, the calculated parameters
(eq. (4), (5)), the input reconstruction, where a regime switch is located, bad input.

Hand numbers for the default (motorcycle) table, README:
    G = k_ec k_mul / r_pp = 1 * 13.5 / 0.020 = 675 rad/m
    eta = eta_pp eta_ec eta_mul = 0.98 * 0.95 * 0.87 = 0.80997
    B = G / eta = 833.364 /m (the belt drives the generator)
"""

import math

import numpy as np
import pytest

from harness.fmi_host import FmiError, Slave
from harness.motion import chord_hold

from conftest import step_through
from reference_spehsa import Reference

G = 1.0 * 13.5 / 0.020
ETA = 0.98 * 0.95 * 0.87
B = G / ETA
K, R_I, T_CU, V_F = 0.098, 0.108, 0.0327, 0.7
C_C = 500.0
#: a near-rigid, critically damped belt for the steady states: the drivetrain settles
#: within 0.3 ms (the default belt rings down with 2 M/(c_c + c_eq) = 19 ms)
RIGID = {"k_c": 1e9, "c_c": 2e5}
H = 1e-3


def eq4(p):
    """Paper eq. (4) plus the idler pulley behind the belt stage [kg]."""
    r = p["r_pp"]
    return (p["k_ec"] ** 2 * p["k_mul"] ** 2 * (p["J_gen"] + p["J_mul"]) / (r ** 2 * p["eta_pp"] * p["eta_ec"] * p["eta_mul"])
            + p["k_ec"] ** 2 * p["J_ec"] / (r ** 2 * p["eta_pp"] * p["eta_ec"]) + p["J_pp"] / (r ** 2 * p["eta_pp"])
            + p["J_pl"] / (p["r_pl"] ** 2 * p["eta_pp"]))


def eq5(p, R_c):
    """Paper eq. (5) at omega = 0 [N.s/m]."""
    g = p["k_ec"] * p["k_mul"] / p["r_pp"]
    return g * g * p["K_i"] * p["K_gen"] / ((p["R_i"] + R_c) * p["eta_pp"] * p["eta_ec"] * p["eta_mul"])


TABLE = {"r_pp": 0.020, "r_pl": 0.020, "k_ec": 1.0, "k_mul": 13.5, "eta_pp": 0.98, "eta_ec": 0.95,
         "eta_mul": 0.87, "J_pl": 6e-6, "J_pp": 8e-6, "J_ec": 3e-6, "J_mul": 1.5e-6, "J_gen": 2e-5,
         "K_gen": 0.098, "K_i": 0.098, "R_i": 0.108, "L_i": 5e-5}


def drive(fmu, xs, vs, params=None, inputs=None, outputs=("F",), name="contract", h=H):
    """Step through (x_k, v_k) pairs (None: leave the input alone); one row per step."""
    start = {}
    if xs[0] is not None:
        start["x"] = xs[0]
    if vs[0] is not None:
        start["v"] = vs[0]
    start.update(inputs or {})
    s = Slave(fmu, name, params=params, start_values=start)
    try:
        return step_through(s, {n: col for n, col in (("x", xs), ("v", vs)) if col[0] is not None}, outputs, h)
    finally:
        s.free()


def chord(x_of_t, n, h=H):
    """x at the first n communication points and the chord slope of each step (the
    harness's stroke hold, ``harness.motion.chord_hold``)."""
    _t, x, v = chord_hold(x_of_t, n * h, h)
    return x[:-1], v


# ------------------------------------------------------------------ calculated parameters
@pytest.mark.parametrize("over", [{}, {"R_comp": 10.0, "R_ext": 2.0, "J_gen": 3e-5, "eta_mul": 0.9, "k_mul": 12.0,
                                      "k_ec": 1.2, "r_pp": 0.025, "K_i": 0.11, "J_pl": 1e-5, "r_pl": 0.03}])
def test_calculated_parameters_are_eq4_and_eq5(spehsa_fmu, over):
    """m_eq, c_eq_comp, c_eq_ext read from the FMU: eq. (4) (plus the idler), eq. (5)
    with R_comp and with R_ext, for the table and for a changed one."""
    p = dict(TABLE, R_comp=6.80, R_ext=3.01)
    p.update(over)
    s = Slave(spehsa_fmu, "calc", params=over)
    try:
        got = {n: s.get(n) for n in ("m_eq", "c_eq_comp", "c_eq_ext")}
    finally:
        s.free()
    assert got["m_eq"] == pytest.approx(eq4(p), rel=1e-12)
    assert got["c_eq_comp"] == pytest.approx(eq5(p, p["R_comp"]), rel=1e-12)
    assert got["c_eq_ext"] == pytest.approx(eq5(p, p["R_ext"]), rel=1e-12)
    if not over:   # the README's figures
        assert got["m_eq"] == pytest.approx(12.1, abs=0.05)
        # 675^2 0.098^2 / (6.908 * 0.80997) and / (3.118 * 0.80997)
        assert got["c_eq_comp"] == pytest.approx(675 ** 2 * 0.098 ** 2 / (6.908 * 0.80997), rel=1e-12)
        assert got["c_eq_ext"] == pytest.approx(675 ** 2 * 0.098 ** 2 / (3.118 * 0.80997), rel=1e-12)


# ------------------------------------------------------------------ signs and steady states
def _steady(fmu, v, params, inputs, n_ramp=20, n_hold=60):
    """Ramp to the stroke speed v over n_ramp steps (from rest), hold it (RIGID belt);
    the outputs after the last step."""
    speeds = np.r_[np.linspace(0.0, v, n_ramp), np.full(n_hold, v)]
    x = 0.02 - np.sign(v) * 0.007 + np.r_[0.0, np.cumsum(speeds[:-1] * H)]
    r = drive(fmu, x, speeds, params=dict(params, **RIGID), inputs=inputs, name="steady",
              outputs=("F", "F_end", "omega_gen", "u_gen", "i_gen", "i_dc", "d_belt"))
    return {k: a[-1] for k, a in r.items()}


@pytest.mark.parametrize("v", [0.2, -0.2])
def test_signs_and_steady_state_mode0(spehsa_fmu, v):
    """Compressing (v > 0) at 0.2 m/s: omega_gen = G v = +135 rad/s, the current and the
    terminal voltage positive on R_comp; extending: all negative on R_ext. F resists the
    motion (F v > 0): F = B (K_i i + T_cu sign v), and the belt stretch is F/k_c."""
    s = _steady(spehsa_fmu, v, {}, {})
    R = 6.80 if v > 0 else 3.01
    w = G * v
    i = K * w / (R_I + R)
    F = B * (K * i + math.copysign(T_CU, v))
    assert s["omega_gen"] == pytest.approx(w, rel=1e-9)
    assert s["i_gen"] == pytest.approx(i, rel=1e-9) and np.sign(s["i_gen"]) == np.sign(v)
    assert s["u_gen"] == pytest.approx(R * i, rel=1e-9) and np.sign(s["u_gen"]) == np.sign(v)
    assert s["i_dc"] == 0.0
    assert s["F"] == pytest.approx(F, rel=1e-9) and s["F"] * v > 0.0
    assert s["F_end"] == pytest.approx(F, rel=1e-9)
    assert s["d_belt"] == pytest.approx(F / RIGID["k_c"], rel=1e-6)
    # the numbers: 135 rad/s, 1.9152 A at 6.80 Ohm, F = 833.36 (0.098 i + 0.0327) N
    assert abs(s["omega_gen"]) == pytest.approx(135.0, rel=1e-9)


@pytest.mark.parametrize("v", [0.2, -0.2])
def test_signs_and_steady_state_bridge(spehsa_fmu, v):
    """load_mode 2 onto 5 V: the bridge conducts above v_th = (5 + 1.4) 0.02/(0.098 13.5) =
    0.0967 m/s. At 0.2 m/s the current is (K G |v| - v_bus - 2 V_f)/R_i = (13.23 - 6.4)/0.108
    = 63.2 A: i_gen with the sign of v, i_dc = |i_gen| >= 0, u_gen = +-(v_bus + 2 V_f)."""
    v_bus = 5.0
    s = _steady(spehsa_fmu, v, {"load_mode": 2}, {"v_bus": v_bus})
    i = (K * G * abs(v) - v_bus - 2 * V_F) / R_I
    assert i == pytest.approx(63.24, abs=0.01)
    assert s["omega_gen"] == pytest.approx(G * v, rel=1e-9)
    assert s["i_gen"] == pytest.approx(math.copysign(i, v), rel=1e-9)
    assert s["i_dc"] == pytest.approx(i, rel=1e-9)
    assert s["u_gen"] == pytest.approx(math.copysign(v_bus + 2 * V_F, v), rel=1e-12)
    assert s["F"] == pytest.approx(B * (K * s["i_gen"] + math.copysign(T_CU, v)), rel=1e-9)


def test_bridge_blocks_below_the_dead_band_velocity(spehsa_fmu):
    """Just below v_th the bridge never conducts: i_dc = 0, the terminal voltage is the
    emf K G v, and the force is friction alone, T_cu B = 27.25 N."""
    v_th = (5.0 + 2 * V_F) * 0.020 / (K * 13.5)
    s = _steady(spehsa_fmu, 0.98 * v_th, {"load_mode": 2}, {"v_bus": 5.0})
    assert s["i_dc"] == 0.0 and s["i_gen"] == 0.0
    assert s["u_gen"] == pytest.approx(K * G * 0.98 * v_th, rel=1e-9)
    assert s["F"] == pytest.approx(T_CU * B, rel=1e-9)
    assert T_CU * B == pytest.approx(27.25, abs=0.01)


# ------------------------------------------------------------------ output modes
def test_output_modes(spehsa_fmu):
    """F is F_end (output_mode 0), F_mean (1), 2 F_mean_k - F_mean_(k-1) (2; F_mean on the
    first step), and the mode changes nothing else (backlash and stops included)."""
    x, v = chord(lambda t: 0.02 + 0.023 * np.sin(2 * np.pi * 3.0 * t), 400)
    runs = {m: drive(spehsa_fmu, x, v, params={"output_mode": m, "backlash": 5e-4}, name=f"om{m}",
                     outputs=("F", "F_end", "F_mean", "E_elec")) for m in (0, 1, 2)}
    assert np.array_equal(runs[0]["F"], runs[0]["F_end"])
    assert np.array_equal(runs[1]["F"], runs[1]["F_mean"])
    Fm = runs[2]["F_mean"]
    assert runs[2]["F"][0] == Fm[0]
    assert np.array_equal(runs[2]["F"][1:], 2.0 * Fm[1:] - Fm[:-1])
    for m in (0, 2):
        for q in ("F_end", "F_mean", "E_elec"):
            assert np.array_equal(runs[m][q], runs[1][q]), (m, q)
    assert not np.array_equal(runs[0]["F"], runs[1]["F"])   # the modes differ where it matters


# ------------------------------------------------------------------ input reconstruction
def _instantaneous(h, n, amp=0.008, f=4.0):
    w = 2 * np.pi * f
    t = np.arange(n) * h
    return 0.02 + amp * np.sin(w * t), amp * w * np.cos(w * t), 0.02 + amp * np.sin(w * (t + h))


@pytest.mark.parametrize("mode", [0, 1, 2])
def test_instantaneous_velocity_drives_the_clamp_at_the_reconstructed_speed(spehsa_fmu, mode):
    """A host sending x(t_k) and the instantaneous x'(t_k): the clamp moves at
    v_c = v_k + (x_k - x_end)/h, x_end = x_(k-1) + v_(k-1) h (README), which the FMU's
    books show: E_mech grows by F_mean v_c h each step (to 1e-9). v_c is the step-mean
    velocity to second order; the plain hold v_k lags it by h/2 (first order)."""
    x, v, x_next = _instantaneous(H, 500)
    inputs = {"v_bus": 5.0} if mode == 2 else {}
    r = drive(spehsa_fmu, x, v, params={"load_mode": mode}, inputs=inputs, name="inst",
              outputs=("F_mean", "E_mech"))
    x_end = np.r_[x[0], x[:-1] + v[:-1] * H]           # the start: x_end = x_0 (no gap)
    v_c = v + (x - x_end) / H
    dE = np.diff(np.r_[0.0, r["E_mech"]])
    host = r["F_mean"] * v_c * H
    assert np.all(np.abs(dE - host) <= 1e-9 * np.abs(host) + 4e-16 * r["E_mech"]), np.abs(dE - host).max()
    # orders: at h and h/2, the error against the step's chord velocity
    errs = []
    for h in (H, H / 2):
        x, v, x_next = _instantaneous(h, int(0.25 / h))
        x_end = np.r_[x[0], x[:-1] + v[:-1] * h]
        v_c = v + (x - x_end) / h
        mean = (x_next - x) / h
        errs.append((np.abs(v_c - mean)[1:].max(), np.abs(v - mean).max()))
    (c1, p1), (c2, p2) = errs
    assert c1 / c2 == pytest.approx(4.0, rel=0.05)     # second order
    assert p1 / p2 == pytest.approx(2.0, rel=0.05)     # first order: the plain hold
    assert c1 < 2.0 * (2 * np.pi * 4.0 * H) * p1        # smaller by h w = 0.025


def test_a_host_connecting_only_x_drives_the_belt_one_step_behind(spehsa_fmu):
    """With v never set (0), v_c = (x_k - x_(k-1))/h: the clamp moves at the previous
    step's chord. So the run equals the chord-driven run of the same stroke one step
    later, step for step (the stroke starts from rest, stays inside the stroke)."""
    n = 600
    x_of_t = lambda t: 0.02 + 0.01 * (1.0 - np.cos(2 * np.pi * 2.0 * np.maximum(t - 0.02, 0.0)))  # noqa: E731
    x, v = chord(x_of_t, n)
    outs = ("F_mean", "E_mech", "E_elec", "omega_gen", "i_gen")
    full = drive(spehsa_fmu, x, v, outputs=outs, name="full")
    only_x = drive(spehsa_fmu, x, [None] * n, outputs=outs, name="onlyx", inputs={"v": 0.0})
    for q in outs:
        a, b = only_x[q][1:], full[q][:-1]
        assert np.allclose(a, b, rtol=1e-9, atol=1e-12 * np.abs(b).max()), (q, np.abs(a - b).max())
    assert full["E_elec"][-1] > 1.0


# ------------------------------------------------------------------ where a switch is located
def test_backlash_take_up_is_located_to_h_max_over_128(spehsa_fmu):
    """From rest inside a 1 mm play the clamp starts at speed V; the belt engages when
    the clamp has moved backlash/2, at t_c, placed just after the middle of a step
    (t_c = t_k + h/2 + 0.1 h/128). The damper's force c_c V starts there, so the
    contact step's impulse is c_c V (t_(k+1) - t_c) + O(dt^2): a switch located to
    h_max/128 misses at most c_c V h/128 of it (0.9 of that here, the switch falling
    0.1 of a 1/128 piece in), a coarser location at least twice that."""
    hb = 0.5e-3
    delta = H / 128
    n_rest, m = 5, 4
    V = hb / (m * H + H / 2 + 0.1 * delta)
    n = n_rest + 12
    speeds = np.r_[np.zeros(n_rest), np.full(n - n_rest, V)]
    x = 0.02 + np.r_[0.0, np.cumsum(speeds[:-1] * H)]
    r = drive(spehsa_fmu, x, speeds, params={"backlash": 2 * hb, "load_mode": 1}, inputs={"R_load": 5.0},
              outputs=("F_mean", "d_belt"), name="takeup")
    k = n_rest + m                       # the step [t_k, t_k+1] in which the belt engages
    assert np.all(r["F_mean"][:k] == 0.0) and r["F_mean"][k] > 0.0
    # the exact impulse from the reference (contact located by an event)
    knots = np.r_[np.full(n_rest, 0.02), 0.02 + V * H * np.arange(n - n_rest + 1)]
    ref = Reference(backlash=2 * hb, load_mode=1).run(knots, H, H, R_load=5.0)
    missed = (ref["F_mean"][k] - r["F_mean"][k]) * H      # impulse the FMU misses [N.s]
    bound = C_C * V * delta
    assert 0.0 <= missed <= bound, (missed, bound)
    # the later steps follow the reference closely again
    assert np.abs(r["F_mean"][k + 2:] - ref["F_mean"][k + 2:]).max() < 1e-3 * np.abs(ref["F_mean"]).max()


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("params, inputs, needle", [
    ({"load_mode": 1}, {"R_load": -5.0}, "R_load = -5.0"),
    ({"load_mode": 2}, {"v_bus": math.nan}, "v_bus = nan"),
])
def test_negative_R_load_and_nan_v_bus_are_refused(spehsa_fmu, params, inputs, needle):
    """Refused with a message naming the input and its value; the instance then takes
    a valid input and gives finite outputs."""
    s = Slave(spehsa_fmu, "refuse", params=params)
    try:
        s.step(H)
        s.set(inputs)
        with pytest.raises(FmiError) as e:
            s.step(H)
        assert needle in str(e.value)
        s.set({"R_load": 5.0, "v_bus": 12.0})
        s.step(H)
        assert all(math.isfinite(s.get(n)) for n in ("F", "E_elec", "i_gen"))
    finally:
        s.free()

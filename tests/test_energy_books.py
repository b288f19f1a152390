"""Energy books kept by the host, from what it sends and what it reads, against the
FMUs' own: SpEhsa's E_mech and E_elec step by step, passivity in every load mode, and
BatteryCircuit's received energy against where it went.

Where the step structure allows it the books agree to 1e-9 of the step's energy: the
host's sum is then the same sum the FMU forms (E_mech: the impulse times the clamp
speed; E_elec, E_in: the trapezoidal rule over a step taken as one piece). Where it does
not (the FMU split the step at a regime switch, or the battery's step holds two
substeps), the host cannot see the FMU's pieces; the books then agree only to the
trapezoidal rule's error, and those steps are counted and bounded. With instantaneous
velocities the clamp and the end stops move at v_c = v_k + (x_k - x_end)/h (README,
"Input reconstruction"), so E_mech grows by F_mean v_c h, end-stop contact included
(here; inside the stroke also in tests/test_spehsa_contract.py).
"""

import math

import numpy as np
import pytest

from harness.fmi_host import Slave
from harness.motion import chord_velocity

from conftest import step_through

H = 1e-3
G = 13.5 / 0.020
OMEGA_EPS = 0.5
C_C = 500.0


def sine_chord(amp, freq, n, offset=0.02, phase=0.0, h=H):
    t = np.arange(n + 1) * h
    x = offset + amp * np.sin(2 * np.pi * freq * t + phase)
    return x[:-1], chord_velocity(x, h)


def run(fmu, x, v, params, inputs, outputs, name="books"):
    s = Slave(fmu, name, params=params, start_values=dict({"x": x[0], "v": v[0]}, **inputs))
    try:
        return step_through(s, {"x": x, "v": v}, outputs, H)
    finally:
        s.free()


# ------------------------------------------------------------------ SpEhsa
#: name -> (parameters, stroke amplitude [m], frequency [Hz], inputs)
CASES = {
    "mode0": ({}, 0.010, 2.0, {}),
    "mode1 5 ohm": ({"load_mode": 1}, 0.010, 3.0, {"R_load": 5.0}),
    "mode2 bridge onto 5 V": ({"load_mode": 2}, 0.012, 3.0, {"v_bus": 5.0}),
    "backlash 1 mm": ({"load_mode": 1, "backlash": 1e-3}, 0.010, 3.0, {"R_load": 5.0}),
    "end stops": ({}, 0.024, 2.0, {}),
    "paper efficiency": ({"efficiency_model": 0}, 0.010, 3.0, {}),
}
OUTS = ("F_mean", "F_end", "F_stop", "omega_gen", "u_gen", "i_gen", "i_dc", "d_belt", "P_mech", "P_elec",
        "E_mech", "E_elec", "E_loss", "E_stored", "E_gear", "E_fric", "E_copper")


@pytest.fixture(scope="module")
def books(spehsa_fmu):
    out = {}
    for case, (params, amp, freq, inputs) in CASES.items():
        x, v = sine_chord(amp, freq, 1000)
        out[case] = (x, v, run(spehsa_fmu, x, v, params, inputs, OUTS, name=case))
    return out


def _increments(e):
    return np.diff(np.r_[0.0, e])


def _agree(a, b, total, rel=1e-9):
    """|a - b| within rel of |b| plus the round-off of a running sum of size total."""
    return np.abs(a - b) <= rel * np.abs(b) + 8e-16 * np.abs(total)


@pytest.mark.parametrize("case", list(CASES))
def test_E_mech_is_the_hosts_sum_of_F_mean_v_h(books, case):
    """Chord velocities: the clamp (and the stops) move at v_k, so every step's E_mech
    increment is F_mean v_k h, to 1e-9 of it, backlash and end stops included."""
    x, v, r = books[case]
    dE = _increments(r["E_mech"])
    host = r["F_mean"] * v * H
    assert np.all(_agree(dE, host, r["E_mech"])), np.abs(dE - host).max()
    assert np.all(_agree(r["P_mech"] * H, dE, r["E_mech"]))       # P_mech: the mean over the step
    assert np.all(_agree(r["P_elec"] * H, _increments(r["E_elec"]), r["E_elec"]))
    assert r["E_mech"][-1] > 5.0


def test_E_mech_with_instantaneous_velocities_into_the_end_stops(spehsa_fmu):
    """x(t_k) and the instantaneous x'(t_k) of a 22 mm sine on the 40 mm stroke (2 mm
    into each stop, 2 Hz, 2 s): every step's E_mech increment is F_mean v_c h to 1e-9,
    v_c = v_k + (x_k - x_end)/h, x_end = x_(k-1) + v_(k-1) h, and the audit
    E_mech = E_elec + E_loss + E_stored closes to 1e-4 (0.1 % is the README's claim).
    The stops on the plain hold x_k + v_k t, while the clamp moved at v_c, broke the
    per-step book by c_stop (v_c - v_k) terms and left 0.56 % over 10 s."""
    n, w, amp = 2000, 2 * np.pi * 2.0, 0.022
    t = np.arange(n) * H
    x, v = 0.02 + amp * np.sin(w * t), amp * w * np.cos(w * t)
    r = run(spehsa_fmu, x, v, {}, {}, ("F_mean", "F_stop", "E_mech", "E_elec", "E_loss", "E_stored", "stop_hits"),
            name="inst_stops")
    x_end = np.r_[x[0], x[:-1] + v[:-1] * H]
    v_c = v + (x - x_end) / H
    dE = _increments(r["E_mech"])
    host = r["F_mean"] * v_c * H
    assert np.all(_agree(dE, host, r["E_mech"])), np.abs(dE - host).max()
    assert (r["F_stop"] > 0.0).sum() > 100 and (r["F_stop"] < 0.0).sum() > 100
    assert r["stop_hits"][-1] == 8
    audit = r["E_mech"] - r["E_elec"] - r["E_loss"] - r["E_stored"]
    assert np.abs(audit).max() < 1e-4 * r["E_mech"][-1], np.abs(audit).max() / r["E_mech"][-1]


def _regime_changes(r, v, params):
    """Steps in which the host sees the FMU's regime change between its start and its
    end (friction band, rotor direction, power-flow direction, bridge conduction, belt
    contact): there the FMU splits the step and books its pieces."""
    w = r["omega_gen"]
    w0 = np.r_[G * v[0], w[:-1]]
    band = lambda om: np.where(om > OMEGA_EPS, 1, np.where(om < -OMEGA_EPS, -1, 0))  # noqa: E731
    changed = (band(w) != band(w0)) | (np.sign(w) != np.sign(w0))
    Fb = r["F_end"] - r["F_stop"]
    # the belt force at the start of a step moves with the clamp speed: F_b + c_c (v_k - v_(k-1))
    Fb0 = np.r_[0.0, Fb[:-1]] + C_C * (v - np.r_[v[0], v[:-1]])
    if int(params.get("efficiency_model", 1)) == 1:
        changed |= np.sign(Fb * w) != np.sign(Fb0 * w0)
    if int(params.get("load_mode", 0)) == 2:
        on = r["i_dc"] > 0.0
        changed |= on != np.r_[False, on[:-1]]
    hb = 0.5 * params.get("backlash", 0.0)
    if hb:
        side = lambda d: np.where(d > hb, 1, np.where(d < -hb, -1, 0))  # noqa: E731
        d = r["d_belt"]
        changed |= side(d) != side(np.r_[0.0, d[:-1]])
    changed[0] = True       # the start
    return changed


@pytest.mark.parametrize("case", list(CASES))
def test_E_elec_is_the_hosts_trapezoid_of_the_terminal_power(books, case):
    """E_elec against the host's trapezoidal sum of u_gen i_gen (modes 0, 1) or v_bus i_dc
    (mode 2, v_bus held over the step): to 1e-9 of the step's energy in every step the
    FMU takes as one piece, which is every step without a regime change seen by the
    host (at least 80 % here: the backlash case spends 18 % of its steps near the play); in the others to the trapezoidal rule's error over the
    piece the FMU split (the total of their differences within 1e-3 of E_elec)."""
    params, _amp, _f, inputs = CASES[case]
    x, v, r = books[case]
    if int(params.get("load_mode", 0)) == 2:
        P = inputs["v_bus"] * r["i_dc"]
        P0 = np.r_[0.0, P[:-1]]      # start: the bridge blocks below 0.1 m/s (here 0)
    else:
        P = r["u_gen"] * r["i_gen"]
        P0 = np.r_[np.nan, P[:-1]]
    host = 0.5 * H * (P0 + P)
    dE = _increments(r["E_elec"])
    split = _regime_changes(r, v, params)
    one = ~split
    assert one.mean() > 0.8, one.mean()
    assert np.all(_agree(dE[one], host[one], r["E_elec"][one])), np.abs(dE[one] - host[one]).max()
    rest = split & np.isfinite(host)
    assert abs(np.sum(dE[rest] - host[rest])) < 1e-3 * r["E_elec"][-1]


@pytest.mark.parametrize("mode, inputs", [(0, {}), (1, {"R_load": 5.0}), (1, {"R_load": 0.5}), (2, {"v_bus": 5.0}),
                                          (2, {"v_bus": 12.0})])
@pytest.mark.parametrize("extra", [{}, {"backlash": 1e-3}], ids=["", "backlash"])
def test_passive_at_every_step_in_every_load_mode(spehsa_fmu, mode, inputs, extra):
    """From rest (efficiency by power flow, the default), the load never gets more than
    the stroke gave: E_elec <= E_mech at every step, and no loss ever decreases (strokes
    into the end stops included)."""
    n = 800
    t = np.arange(n + 1) * H
    x_t = 0.02 + 0.023 * np.sin(2 * np.pi * 2.5 * t) * np.minimum(t / 0.2, 1.0) ** 2
    x, v = x_t[:-1], chord_velocity(x_t, H)
    params = dict({"load_mode": mode}, **extra)
    r = run(spehsa_fmu, x, v, params, inputs, ("E_mech", "E_elec", "E_loss", "E_gear", "E_fric", "E_copper"),
            name="passive")
    slack = 1e-12 * r["E_mech"].max()
    assert np.all(r["E_elec"] <= r["E_mech"] + slack)
    for q in ("E_loss", "E_gear", "E_fric", "E_copper"):
        assert np.all(np.diff(r[q]) >= -slack), (q, np.diff(r[q]).min())
    assert r["E_elec"][-1] > 0.1 * r["E_mech"][-1] > 0.0


# ------------------------------------------------------------------ BatteryCircuit
BATTERY_OUTS = ("v_bus", "v_batt", "u_oc", "v_1", "soc", "i_batt", "i_dump", "i_aux", "v_set", "E_in", "E_batt",
                "E_dump", "E_aux", "E_loss", "E_stored", "P_in", "charge_open", "aux_on")


def battery_run(fmu, currents, params, h=H):
    s = Slave(fmu, "battery_books", params=params, start_values={"i_in": 0.0})
    try:
        first = dict(zip(BATTERY_OUTS, s.port(BATTERY_OUTS).get()))
        r = step_through(s, {"i_in": currents}, BATTERY_OUTS, h)
    finally:
        s.free()
    return first, r


def pulses(n, peak=40.0, freq=1.0, h=H):
    """Rectifier pulses, as the absorber's bridge gives them (a rectified sine, cubed)."""
    t = np.arange(n) * h
    return peak * np.abs(np.sin(2 * np.pi * freq * t)) ** 3


BATTERY_CASES = {
    # charging on the plateau, aux load on
    "charge": ({"soc0": 0.5, "P_aux_nom": 30.0, "h_int": H}, pulses(1500)),
    # through the cut-off: the chopper regulates, then at full duty on a large pulse
    "cut-off": ({"soc0": 0.996, "Q_nom": 0.05, "h_int": H}, pulses(2500, peak=70.0)),
}


@pytest.fixture(scope="module")
def battery_books():
    from harness.build import FMUS
    return {case: battery_run(FMUS / "BatteryCircuit.fmu", cur, p) + (cur, p)
            for case, (p, cur) in BATTERY_CASES.items()}


def _battery_split(first, r):
    """Steps in which the controller, the aux switch or the chopper mode changed (the FMU
    halves those to locate the event)."""
    def prev(name):
        return np.r_[first[name], r[name][:-1]]
    split = (r["charge_open"] != prev("charge_open")) | (r["aux_on"] != prev("aux_on"))
    dump_on = r["i_dump"] > 0.0
    split |= dump_on != np.r_[first["i_dump"] > 0.0, dump_on[:-1]]
    # regulating vs full duty: i_dump on the regulator's line or on v/R_dump
    full = np.abs(r["i_dump"] - r["v_bus"] / 0.25) < 1e-9 * np.abs(r["i_dump"]) + 1e-12
    split |= dump_on & (full != np.r_[False, full[:-1]])
    return split


@pytest.mark.parametrize("case", list(BATTERY_CASES))
def test_battery_books_from_the_host(battery_books, case):
    """One substep per step (h = h_int): the host's own sum of v_bus i_in h (trapezoid, its
    i_in held) equals E_in, and E_batt + E_dump + E_aux + E_loss + the capacitors' energy
    that the host computes from v_bus, v_1, C_bus and C_1; E_batt is u_oc dq (the OCV at
    the step's start times the charge counted by soc and Q_nom); all per step to 1e-9."""
    first, r, cur, p = battery_books[case]
    C_bus, C_1, Q = 0.1, 2000.0, 3600.0 * p.get("Q_nom", 5.0)
    v = r["v_bus"]
    v0 = np.r_[first["v_bus"], v[:-1]]
    host_in = H * cur * 0.5 * (v0 + v)
    split = _battery_split(first, r)
    one = ~split
    assert one.mean() > 0.99
    dE_in = _increments(r["E_in"])
    assert np.all(_agree(dE_in[one], host_in[one], r["E_in"][one]))
    # the capacitors, from the host
    stored = 0.5 * C_bus * (v ** 2 - first["v_bus"] ** 2) + 0.5 * C_1 * (r["v_1"] ** 2 - first["v_1"] ** 2)
    assert np.allclose(r["E_stored"], stored, rtol=1e-12, atol=1e-12 * 0.5 * C_bus * v.max() ** 2)
    # the chemical store: U_oc dq
    dsoc = np.diff(np.r_[first["soc"], r["soc"]])
    host_batt = np.r_[first["u_oc"], r["u_oc"][:-1]] * Q * dsoc
    dE_batt = _increments(r["E_batt"])
    # (soc is a running sum near 0.5: its increments carry 1e-16 of round-off)
    soc_round = np.r_[first["u_oc"], r["u_oc"][:-1]] * Q * 4e-16
    assert np.all(np.abs(dE_batt - host_batt)[one] <= 1e-9 * np.abs(host_batt[one]) + soc_round[one])
    # where it went: the host's received energy against the terms and its own capacitor energy
    host_total = np.cumsum(host_in)
    went = r["E_batt"] + r["E_dump"] + r["E_aux"] + r["E_loss"] + stored
    assert np.all(np.abs(went - r["E_in"]) <= 1e-11 * r["E_in"].max())
    assert abs(host_total[-1] - r["E_in"][-1]) < 1e-4 * r["E_in"][-1]
    if case == "cut-off":
        assert r["charge_open"][-1] == 1 and r["E_dump"][-1] > 0.1 * r["E_in"][-1]
        assert (r["i_dump"] > 0.0).any() and np.any(np.abs(r["i_dump"] - v / 0.25) < 1e-9)
    else:
        assert r["E_aux"][-1] > 0.0 and r["E_batt"][-1] > 0.5 * r["E_in"][-1]

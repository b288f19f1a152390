"""SpEhsa (load_mode 2) + BatteryCircuit co-simulated in the plain Jacobi loop of
harness.pair: the paper's Fig. 19 effects, the cut-off, the coupling condition and the
energy books across the two FMUs."""

import argparse

import numpy as np
import pytest

from fmu_src.battery import ocv
from harness.pair import run_pair
from harness.experiments import battery
from harness.scenarios import fig19

H, H_REF = 1e-3, 1e-4
T_CUT = 4.5

# by hand, motorcycle table (README) and the battery's charge path (docs/battery.md):
# G = 675 rad/m, eta = 0.98 * 0.95 * 0.87 = 0.80997, B = G/eta
B_HAND = 675.0 / 0.80997
F_FRICTION = 0.0327 * B_HAND                                       # T_cu B = 27.25 N
SLOPE_HAND = B_HAND * 0.098 * 0.098 * 675.0 / (0.108 + 0.010 + 0.020)  # B K_i K_gen G/(R_i + R_s + R_0)
M_HAND = (13.5 ** 2 * (2e-5 + 1.5e-6) / 0.80997 + 3e-6 / (0.98 * 0.95) + 14e-6 / 0.98) / 0.02 ** 2   # 12.14 kg


def v_th_hand(v_bus):
    """(v_bus + 2 V_f) r_pp/(K_gen k_ec k_mul) [m/s], V_f = 0.7 V."""
    return (v_bus + 2 * 0.7) * 0.020 / (0.098 * 1.0 * 13.5)


@pytest.fixture(scope="module")
def states():
    return battery.run_states(H, periods=2)


@pytest.fixture(scope="module")
def cutoff_runs():
    return {"1ms": battery.run_cutoff(H, T_CUT), "ref": battery.run_cutoff(H_REF, T_CUT, every=10)}


def test_points_1_to_3_span_low_middle_high_voltage(states):
    rest = [a["v_bus_rest"] for _, a in states.values()]
    assert rest[0] < 12.6 < rest[1] < 13.3 < rest[2]
    for label, soc0 in battery.STATES:
        a = states[label][1]
        # between pulses the bus rests at the battery's open-circuit voltage plus polarisation
        assert ocv.U_oc(soc0) < a["v_bus_rest"] < ocv.U_oc(soc0) + 0.05, label


def test_dead_band_velocity_is_the_bridge_threshold(states):
    """v_th = (v_bus + 2 V_f) r_pp/(K_gen k_ec k_mul) by hand from the bus voltage before
    each pulse (docs/battery.md: the knee of F-v within 0.4 %, the start of conduction
    within 0.3 %). Measured: the stroke-side knee -0.37 %, the rotor-side knee +0.007 %,
    the onsets -0.28 % .. +0.10 %."""
    for label, (_r, a) in states.items():
        v_th = v_th_hand(a["v_bus_rest"])
        assert a["knee_stroke"] == pytest.approx(v_th, rel=0.004), label
        assert a["v_onset"] == pytest.approx(v_th, rel=0.003), label
        assert a["knee_rotor"] == pytest.approx(v_th, rel=5e-4), label
    assert v_th_hand(12.40) == pytest.approx(0.2087, abs=1e-4)    # point 1, docs: 0.208 m/s
    # and the dead band widens with the battery voltage
    knees = [a["knee_stroke"] for _, a in states.values()]
    assert knees[0] < knees[1] < knees[2]


def test_active_zone_slope_is_constant_across_states(states):
    """Paper VI: the slope stays constant as the load does not vary. Against the rotor
    rim speed it is the electrical slope B K_i K_gen G/(R_i + R_s + R_0), by hand
    833.36 * 0.098^2 * 675/0.138 = 39.15 kN.s/m; measured +0.12 .. +0.21 %, spread 0.1 %."""
    assert SLOPE_HAND == pytest.approx(39148.0, abs=1.0)
    slopes = [a["slope_rotor"] for _, a in states.values()]
    assert max(slopes) / min(slopes) < 1.002
    for c in slopes:
        assert c == pytest.approx(SLOPE_HAND, rel=0.003)


def test_mean_force_falls_as_the_battery_voltage_rises(states):
    rows = [(a["v_bus_rest"], a["mean_F"], a["peak_F"]) for _, a in states.values()]
    for (v0, f0, p0), (v1, f1, p1) in zip(rows, rows[1:]):
        assert v1 > v0 and f1 < 0.85 * f0 and p1 < p0
    # in the dead band the force is friction and inertia only: F sign(v) - M a sign(v)
    # averages to T_cu B = 27.25 N (measured 28.2 / 27.1 / 27.4 N); the peak is that plus
    # M |a| = 19 N plus the belt's ring-down after the pulse
    w = 2 * np.pi * battery.FREQUENCY
    for label, (r, a) in states.items():
        tm = r["t"] - 0.5 * H
        v = battery.AMPLITUDE * w * np.cos(w * tm)
        acc = -battery.AMPLITUDE * w * w * np.sin(w * tm)
        dead = (r["i_dc"] == 0.0) & (np.abs(v) > 0.05) & (np.abs(v) < 0.8 * v_th_hand(a["v_bus_rest"])) \
            & (r["t"] > 1.0)
        level = np.mean(((r["F_mean"] - M_HAND * acc) * np.sign(v))[dead])
        assert level == pytest.approx(F_FRICTION, rel=0.05), label
        assert np.abs(r["F_mean"][dead]).max() < 2.5 * F_FRICTION, label


def test_end_stops_are_out_of_the_way():
    p = battery.spehsa_params()
    r = run_pair(battery.motion(), 1.2, H, p, {"soc0": 0.1}, s_outputs=("F_stop", "stop_hits"))
    assert r["x"].min() > 0.0 and r["x"].max() < p["stroke"]
    assert r["stop_hits"].max() == 0 and np.abs(r["F_stop"]).max() == 0.0


def test_cut_off_run_at_1_ms_matches_0_1_ms(cutoff_runs):
    a, ref = cutoff_runs["1ms"], cutoff_runs["ref"]
    t_c = battery.cutoff_time(a)
    assert t_c is not None and 0.5 < t_c < T_CUT - 2.5, "the run goes through the cut-off"
    diffs = battery.step_differences(a, ref)
    assert set(diffs) >= {"mean |F|", "E_elec", "E_batt", "E_dump", "cut-off time"}
    # measured: E_batt 0.36 %, E_dump and E_elec 0.12 %, mean |F| 0.03 %, the cut-off time 0
    for k, d in diffs.items():
        assert d < 0.006, (k, d)
    assert diffs["cut-off time"] < 2e-3
    # pointwise: the bus, before and after the cut-off, follows the reference
    assert len(a["t"]) == len(ref["t"]) and np.allclose(a["t"], ref["t"])
    assert np.abs(a["v_bus"] - ref["v_bus"]).max() < 0.05
    assert np.abs(a["i_dc"] - ref["i_dc"]).max() < 0.02 * a["i_dc"].max()


def test_energy_closes_across_both_fmus(cutoff_runs):
    """SpEhsa's E_elec against BatteryCircuit's terms: under Jacobi the books differ by
    about (h/2) int i dv (each FMU holds the other's value over a step), which shrinks
    with h (measured 8.7e-4 at 1 ms, 5e-5 at 0.1 ms)."""
    for key, tol in (("1ms", 1.5e-3), ("ref", 2e-4)):
        r = cutoff_runs[key]
        e, terms, rel = battery.closure(r)
        assert abs(rel) < tol, (key, rel)
        assert abs(r["E_in"][-1] - e) < 0.005 * e
        assert r["E_batt"][-1] > 0.0 and r["E_dump"][-1] > 0.0 and r["E_loss"][-1] > 0.0


def test_dump_path_holds_the_damping_through_the_cut_off(cutoff_runs):
    r = cutoff_runs["1ms"]
    before, after, ratio = battery.damping_around_cutoff(r)
    assert ratio == pytest.approx(1.0, abs=0.02)            # measured 0.987 (docs)
    t_c = battery.cutoff_time(r)
    late = r["t"] > t_c + 0.5
    assert r["charge_open"][late].min() == 1.0
    assert np.abs(r["i_batt"][late]).max() < 1e-9        # the battery takes nothing
    assert r["i_dump"][late].max() > 0.5 * r["i_dc"][late].max()
    # without the dump path the capacitor charges to the emf peak and the damping collapses
    nd = battery.run_cutoff(H, T_CUT, {"dump_latch": 0, "V_dump": 60.0})
    assert battery.damping_around_cutoff(nd)[2] < 0.5
    assert nd["v_bus"].max() > r["v_bus"].max() + 0.5


def test_capacitor_only_bus_is_stable_at_1_ms_and_the_condition_is_what_matters():
    """After the cut-off without a dump path the bus is only C_bus: the weakest state of
    the explicit exchange. With C_bus = 0.1 F (h/(R_i C) = 0.09) 1 ms matches 0.1 ms;
    with 5 mF (h/(R_i C) = 1.9, the condition violated) it does not."""
    nodump = {"dump_latch": 0, "V_dump": 60.0}
    a = battery.run_cutoff(H, T_CUT, nodump)
    ref = battery.run_cutoff(H_REF, T_CUT, nodump, every=10)
    for k in ("mean |F|", "E_elec", "E_batt", "peak v_bus"):
        assert battery.step_differences(a, ref)[k] < 0.02, k
    small = dict(nodump, C_bus=0.005)
    a = battery.run_cutoff(H, T_CUT, small)
    ref = battery.run_cutoff(H_REF, T_CUT, small, every=10)
    d = battery.step_differences(a, ref)
    assert max(d["peak v_bus"], d["E_elec"], d["mean |F|"]) > 0.05, d
    assert any("R_src*C_bus" in m for _s, m in a["messages"]), "the FMU warns about the step"


def test_gauss_seidel_agrees_and_aux_load_books_close():
    p = battery.spehsa_params()
    bp = {"soc0": 0.5, "P_aux_nom": 20.0}
    outs = battery.S_OUT
    j = run_pair(battery.motion(), 2.0, H, p, bp, s_outputs=outs, b_outputs=battery.B_OUT)
    g = run_pair(battery.motion(), 2.0, H, p, bp, s_outputs=outs, b_outputs=battery.B_OUT, order="gauss-seidel")
    assert np.abs(j["F_mean"]).mean() == pytest.approx(np.abs(g["F_mean"]).mean(), rel=0.01)
    for r in (j, g):
        e, terms, rel = battery.closure(r)
        assert abs(rel) < 0.005
        v = r["v_batt"].mean()
        assert r["E_aux"][-1] == pytest.approx(20.0 * (v / 12.8) ** 2 * 2.0, rel=0.01)


def test_scenario_runs_and_every_stated_tolerance_holds(tmp_path):
    args = argparse.Namespace(quick=True, long_capacity=None)
    sec = fig19.run(args, tmp_path)
    checked = [r for r in sec.rows if r.tol is not None]
    assert len(checked) >= 20
    out = [(r.quantity, r.paper, r.ours) for r in checked if r.verdict != "ok"]
    assert not out, out
    for name in ("fig19.png", "fig19_cutoff.png", "fig19_states.csv", "fig19_long.csv"):
        assert (tmp_path / name).stat().st_size > 1000, name
    long_csv = np.genfromtxt(tmp_path / "fig19_long.csv", delimiter=",", names=True)
    assert long_csv["charge_open"][-1] == 1.0 and long_csv["soc"][0] < 0.1
    assert any("stroke" in s for s in [sec.parameters]), "the report states the moved end stops"

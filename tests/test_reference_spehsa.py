"""SpEhsa through FMPy against the independent reference of tests/reference_spehsa.py
(the README's equations solved by scipy with every regime switch located by an event).

Each case drives both with the same stroke, piecewise linear between knots 5 ms apart
(the FMU gets x_k and the chord velocity at every 1 ms step, so both see exactly the same
first-order hold): a 4 Hz sine over one period, compressing then extending.

Two tiers:

- with h_max = 10 us the FMU's regime location (h_max/128) and its trapezoidal energy
  booking are far below the physics, and the FMU must match the reference to a few
  1e-6 in every output (TOL_FINE). A 1 % change of any parameter that matters moves
  the reference by more than that: test_one_percent_of_any_parameter_breaks_the_tolerance.
- with the default h_max (1 ms) the differences are the FMU's numerics: regime switches
  located to h_max/128 (first order in h_max) and energies booked by the trapezoidal
  rule (second order). TOL_DEFAULT states them per case, and
  test_default_numerics_converge_at_their_order checks the orders.
"""

import functools
import math

import numpy as np
import pytest

from harness.fmi_host import Slave
from reference_spehsa import DEFAULTS, Reference

H = 1e-3          # s, communication step
T_SEG = 5e-3      # s, knot spacing of the piecewise-linear stroke
WINDOW = 0.25     # s, one period of the 4 Hz sine
FREQ = 4.0        # Hz


def sine_knots(amplitude, offset=0.02, window=WINDOW):
    """Knots of x(t) = offset + amplitude sin(2 pi f t) every T_SEG [m]."""
    t = np.arange(int(round(window / T_SEG)) + 1) * T_SEG
    return offset + amplitude * np.sin(2.0 * np.pi * FREQ * t)


#: a parameter point where no factor is 1 and no two parameters are equal, so that a
#: dropped k_ec, a K_i/K_gen swap or a missing f_vi show
GENERIC = {"load_mode": 1, "k_ec": 1.3, "K_i": 0.11, "f_vi": 2e-4, "r_pl": 0.015, "J_pl": 9e-6, "J_ec": 5e-6,
           "omega_eps": 0.8, "c_c": 800.0, "k_c": 1.5e6, "eta_pp": 0.97, "eta_ec": 0.93, "eta_mul": 0.89}

N_STEPS = int(round(WINDOW / H))
STEP_TIMES = np.arange(N_STEPS) * H
#: R_load stepping between 3 and 8 Ohm every 40 ms; v_bus swinging 11..14 V at 7 Hz
R_LOAD_STEPS = np.where((STEP_TIMES // 0.04) % 2 == 0, 3.0, 8.0)
V_BUS_SWING = 12.5 + 1.5 * np.sin(2.0 * np.pi * 7.0 * STEP_TIMES)

#: name -> (parameters, stroke amplitude [m], inputs: constants or one value per step)
CASES = {
    "mode0 R_comp/R_ext": ({}, 0.010, {}),
    "mode1 generic parameters": (GENERIC, 0.010, {"R_load": 3.0}),
    "mode1 paper efficiency": ({"load_mode": 1, "efficiency_model": 0}, 0.010, {"R_load": 5.0}),
    "mode1 R_load switching": ({"load_mode": 1}, 0.010, {"R_load": R_LOAD_STEPS}),
    "mode2 bridge onto 12 V": ({"load_mode": 2}, 0.015, {"v_bus": 12.0}),
    "mode2 bus voltage swinging": ({"load_mode": 2}, 0.015, {"v_bus": V_BUS_SWING}),
    "backlash 1 mm": ({"load_mode": 1, "backlash": 1e-3}, 0.010, {"R_load": 5.0}),
    "end stops": ({}, 0.024, {}),
}

SIGNALS = ("F_mean", "F_end", "F_stop", "omega_gen", "i_gen", "u_gen", "i_dc", "d_belt")
ENERGIES = ("E_mech", "E_elec", "E_fric", "E_copper", "E_gear", "E_loss", "E_stored")
OUTPUTS = SIGNALS + ENERGIES


@functools.lru_cache(maxsize=None)
def reference(case, window=WINDOW, perturb=None):
    """Reference outputs of a case (perturb: (parameter, factor) or None)."""
    params, amp, inputs = CASES[case]
    p = dict(params)
    if perturb is not None:
        name, factor = perturb
        p[name] = p.get(name, DEFAULTS[name]) * factor
    n = int(round(window / H))
    inputs = {k: (v[:n] if np.ndim(v) else v) for k, v in inputs.items()}
    return Reference(**p).run(sine_knots(amp, window=window), T_SEG, H, **inputs)


def run_fmu(fmu, case, window=WINDOW, **over):
    params, amp, inputs = CASES[case]
    knots = sine_knots(amp, window=window)
    m = int(round(T_SEG / H))
    slopes = np.diff(knots) / T_SEG
    n = m * len(slopes)
    seq = {k: np.broadcast_to(np.asarray(v, float)[:n] if np.ndim(v) else v, (n,)) for k, v in inputs.items()}
    names = ["x", "v"] + list(seq)
    s = Slave(fmu, "reference", params=dict(params, **over),
              start_values=dict({"x": knots[0], "v": slopes[0]}, **{k: float(v[0]) for k, v in seq.items()}))
    try:
        inp, out = s.port(names), s.port(OUTPUTS)
        rec = np.empty((n, len(OUTPUTS)))
        for k in range(n):
            j = k // m
            inp.set([knots[j] + slopes[j] * (k - j * m) * H, slopes[j]] + [float(v[k]) for v in seq.values()])
            s.step(H)
            rec[k] = out.get()
    finally:
        s.free()
    return {name: rec[:, j] for j, name in enumerate(OUTPUTS)}


def deviations(a, ref):
    """Largest difference of each output over the run, relative to the scale of its
    quantity in the reference: forces to the peak |F_mean|, i_dc to the peak |i_gen|,
    every other signal and each energy to its own peak."""
    scale = {"F_mean": "F_mean", "F_end": "F_mean", "F_stop": "F_mean", "i_dc": "i_gen"}
    out = {}
    n = len(ref["F_mean"])
    for name in OUTPUTS:
        peak = np.abs(ref[scale.get(name, name)][:n]).max()
        diff = np.abs(np.asarray(a[name][:n]) - ref[name][:n]).max()
        out[name] = diff / peak if peak > 0.0 else diff
    return out


@pytest.fixture(scope="module")
def fine(spehsa_fmu):
    return functools.lru_cache(maxsize=None)(lambda case: run_fmu(spehsa_fmu, case, h_max=1e-5))


# ------------------------------------------------------------------ the fine tier
#: h_max = 10 us: the FMU's own numerics are far below these (measured worst: signals
#: 8e-6, u_gen of the bridge; energies 1.8e-6, E_stored with the backlash)
H_MAX_FINE = 1e-5
TOL_FINE_SIGNAL = 2e-5
TOL_FINE_ENERGY = 5e-6

#: cases whose energies the fine tier checks against TOL_FINE_ENERGY; "mode1 R_load
#: switching" against TOL_FINE_SWITCHING: after each R_load change the current settles
#: within L_i/(R_i + R_load) = 6-16 us, and the FMU books i^2 by the trapezoidal rule
#: over pieces that are, past the first located ones (h_max/128), 5-10 us long, about
#: tau: measured 9.9e-6 (E_elec; 6.1e-5 before the first piece was located)
ENERGY_CASES = [c for c in CASES if c != "mode1 R_load switching"]
TOL_FINE_SWITCHING = 2e-5


def _over(dev, names, tol):
    return {q: f"{dev[q]:.2e}" for q in names if not dev[q] <= tol}


@pytest.mark.parametrize("case", list(CASES))
def test_signals_match_the_reference(fine, case):
    """F_mean, F_end, F_stop, omega_gen, i_gen, u_gen, i_dc and d_belt at every step
    within TOL_FINE_SIGNAL of their scale."""
    dev = deviations(fine(case), reference(case))
    assert not _over(dev, SIGNALS, TOL_FINE_SIGNAL), _over(dev, SIGNALS, TOL_FINE_SIGNAL)


@pytest.mark.parametrize("case", ENERGY_CASES)
def test_energies_match_the_reference(fine, case):
    """E_mech, E_elec, E_fric, E_copper, E_gear, E_loss and E_stored at every step within
    TOL_FINE_ENERGY of their peak (each loss from its own mechanism in the reference)."""
    dev = deviations(fine(case), reference(case))
    assert not _over(dev, ENERGIES, TOL_FINE_ENERGY), _over(dev, ENERGIES, TOL_FINE_ENERGY)


def test_energies_match_the_reference_through_R_load_changes(fine):
    """R_load stepping 3 <-> 8 Ohm every 40 ms: the energies within TOL_FINE_SWITCHING."""
    case = "mode1 R_load switching"
    dev = deviations(fine(case), reference(case))
    assert not _over(dev, ENERGIES, TOL_FINE_SWITCHING), _over(dev, ENERGIES, TOL_FINE_SWITCHING)


def test_the_cases_exercise_what_they_name():
    """Each case reaches the regime it is named after (else it would test nothing)."""
    r = reference("mode0 R_comp/R_ext")
    assert r["omega_gen"].max() > 100.0 and r["omega_gen"].min() < -100.0
    # u_gen = R i: the two resistors by the sign of the current
    comp, ext = r["i_gen"] > 1e-3, r["i_gen"] < -1e-3
    assert np.allclose(r["u_gen"][comp] / r["i_gen"][comp], 6.80) and np.allclose(r["u_gen"][ext] / r["i_gen"][ext], 3.01)
    r = reference("mode2 bridge onto 12 V")
    assert (r["i_dc"] > 0.0).mean() > 0.2 and (r["i_dc"] == 0.0).mean() > 0.2
    r = reference("backlash 1 mm")
    assert np.abs(r["d_belt"]).min() < 5e-4 < np.abs(r["d_belt"]).max()   # in the play and out of it
    r = reference("end stops")
    assert (r["F_stop"] > 0.0).any() and (r["F_stop"] < 0.0).any()
    r = reference("mode2 bus voltage swinging")
    assert (r["i_dc"] > 0.0).any()


# ------------------------------------------------------------------ the tolerance is sharp
#: the prefix of each case the perturbations run over [s]: compression and the start of
#: the extension (R_ext acts from 62.5 ms), the first end-stop contacts, the play
PERTURB_WINDOW = 0.07
#: (case, parameter, least factor by which a 1 % change must exceed the fine tolerance)
PERTURBED = ([("mode1 generic parameters", name, 100.0) for name in
              ("r_pp", "k_ec", "k_mul", "eta_pp", "eta_ec", "eta_mul", "J_gen", "J_mul", "K_gen", "K_i", "R_i",
               "T_cu", "f_vi", "k_c", "c_c")]
             # small inertias and the inductance show in the stored (kinetic) energy only
             + [("mode1 generic parameters", name, 2.0) for name in ("J_ec", "J_pp", "J_pl", "r_pl", "L_i")]
             + [("mode0 R_comp/R_ext", "R_comp", 100.0), ("mode0 R_comp/R_ext", "R_ext", 100.0),
                ("mode2 bridge onto 12 V", "V_f", 100.0), ("backlash 1 mm", "backlash", 100.0),
                ("end stops", "stroke", 100.0), ("end stops", "k_stop", 100.0), ("end stops", "c_stop", 100.0)])


@pytest.mark.parametrize("case, name, factor", PERTURBED, ids=[f"{n}" for _c, n, _f in PERTURBED])
def test_one_percent_of_any_parameter_breaks_the_tolerance(case, name, factor):
    """The reference with one parameter 1 % off differs from itself by more than the
    tolerance the FMU is held to (by ``factor`` at least): an FMU that had it 1 % wrong
    would fail. Not in the list: omega_eps (numerics: 1 % of the 0.74 mm/s regularisation
    moves nothing by more than 0.7 tolerances) and the integer modes (cases of their own)."""
    base = reference(case, PERTURB_WINDOW)
    dev = deviations(reference(case, PERTURB_WINDOW, (name, 1.01)), base)
    worst = max(dev[q] / (TOL_FINE_ENERGY if q.startswith("E_") else TOL_FINE_SIGNAL) for q in OUTPUTS)
    assert worst > factor, (name, worst)


# ------------------------------------------------------------------ the default numerics
#: default h_max (1 ms): regime switches located to h_max/128 (first order in h_max) and
#: energies booked by the trapezoidal rule (second order). Measured worst (signals,
#: energies): mode0 6e-5, 1.3e-4; generic 5e-6, 2.9e-4; paper efficiency 1e-6, 2e-4;
#: backlash 5.4e-4 (F_mean at the take-up), 2.7e-4; end stops 1e-4, 1e-4; bridge
#: 6.3e-4 (u_gen at the onset), 9.7e-4; bus swinging 5.7e-4, 1.5e-3; R_load switching
#: 4.3e-5, 6.3e-4 (E_copper; E_elec 4.9e-4, was 1.6e-2 with each change booked
#: trapezoidally over a whole 1 ms piece: a new R_load is a regime change at t_k).
TOL_DEFAULT = {
    "mode0 R_comp/R_ext": (2e-4, 5e-4),
    "mode1 generic parameters": (2e-4, 1e-3),
    "mode1 paper efficiency": (2e-4, 1e-3),
    "mode1 R_load switching": (2e-4, 1e-3),
    "mode2 bridge onto 12 V": (2e-3, 3e-3),
    "mode2 bus voltage swinging": (2e-3, 4e-3),
    "backlash 1 mm": (2e-3, 1e-3),
    "end stops": (3e-4, 5e-4),
}


@pytest.fixture(scope="module")
def default(spehsa_fmu):
    return functools.lru_cache(maxsize=None)(lambda case, h_max=1e-3: run_fmu(spehsa_fmu, case, h_max=h_max))


@pytest.mark.parametrize("case", list(CASES))
def test_default_numerics_match_the_reference(default, case):
    tol_s, tol_e = TOL_DEFAULT[case]
    dev = deviations(default(case), reference(case))
    assert not _over(dev, SIGNALS, tol_s), _over(dev, SIGNALS, tol_s)
    if tol_e is not None:
        assert not _over(dev, ENERGIES, tol_e), _over(dev, ENERGIES, tol_e)


#: energies booked by the trapezoidal rule (E_mech and E_stored are exact: impulse, state)
TRAPEZOIDAL = ("E_elec", "E_fric", "E_copper", "E_gear", "E_loss")
ORDER_CASES = ["mode0 R_comp/R_ext", "mode1 generic parameters", "mode1 paper efficiency", "backlash 1 mm",
               "end stops", "mode1 R_load switching"]


@pytest.mark.parametrize("case", ORDER_CASES)
def test_default_numerics_converge_at_their_order(default, case):
    """h_max / 4: the signals' difference from the reference falls at least 3x (first
    order: a switch located to h_max/128), the trapezoidal energies' at least 12x (second
    order; a loss booked a piece late would be first order)."""
    ref = reference(case)
    a, b = deviations(default(case), ref), deviations(default(case, 2.5e-4), ref)
    sig = max(a[q] for q in SIGNALS) / max(b[q] for q in SIGNALS)
    assert sig > 3.0, sig
    slow = {q: round(a[q] / b[q], 1) for q in TRAPEZOIDAL if not a[q] > 12.0 * b[q]}
    assert not slow, slow


def test_the_fmu_defaults_are_the_readme_table(spehsa_fmu):
    """The references take the README's parameter table written out by hand; the FMU
    must start from the same values (a changed default would otherwise pass unseen
    wherever a test leaves the parameter alone)."""
    from fmpy import read_model_description
    md = {v.name: v for v in read_model_description(str(spehsa_fmu)).modelVariables}
    assert {n: float(md[n].start) for n in DEFAULTS} == DEFAULTS

"""BatteryCircuit through FMPy against the independent reference of
tests/reference_battery.py (docs/battery.md's circuit solved by scipy, every switch of
the controller, the aux load and the chopper located by an event).

The input is what the absorber's bridge gives: rectified pulses, held by the host over
each 1 ms step (and constant over 5 ms). Each case reaches the regimes it is named after:
charging with the aux load on, the cut-off with the latched and with the fixed chopper
setpoint (regulating and at full duty), the path closing again at V_rec, the path held
open over each pulse while closing would put the battery over V_max, the aux load's
low-voltage disconnect and reconnection.

With h_int = 10 us the FMU must match the reference to TOL_FINE in every output. What
remains is the FMU's stated numerics: the implicit midpoint rule (second order) and
U_oc held over each substep (first order; it shows where the OCV is steep, in the knee
above 98 %). A 1 % change of any parameter moves the reference by more than TOL_FINE.
"""

import functools

import numpy as np
import pytest

from harness.build import FMUS
from harness.fmi_host import Slave

from conftest import step_through
from reference_battery import DEFAULTS, BatteryReference

FMU = FMUS / "BatteryCircuit.fmu"
H = 1e-3
N = 600


def pulses(peak, n=N, seg=5, freq=1.0, delay=0.0, h=H):
    """peak |sin(2 pi f t)|^3 [A], constant over seg steps; zero before ``delay``."""
    t = (np.arange(n) // seg) * seg * h
    return np.where(t >= delay, peak * np.abs(np.sin(2 * np.pi * freq * (t - delay))) ** 3, 0.0)


#: name -> (parameters, i_in per step)
CASES = {
    # a fast polarisation pair (tau_1 = R_1 C_1 = 0.5 s, not 20 s) so that R_1 shows in 0.6 s
    "charging, aux on": ({"soc0": 0.5, "P_aux_nom": 30.0, "C_1": 50.0}, pulses(40.0)),
    "cut-off, latched setpoint": ({"soc0": 0.996, "Q_nom": 0.05}, pulses(70.0)),
    "cut-off, fixed V_dump": ({"soc0": 0.996, "Q_nom": 0.05, "dump_latch": 0, "V_dump": 14.0}, pulses(70.0)),
    # pulses until the cut-off, then the aux load alone draws the battery down to V_rec
    "closing again at V_rec": ({"soc0": 0.997, "Q_nom": 0.005, "P_aux_nom": 100.0, "V_rec": 13.6},
                               np.where(np.arange(N) < 150, pulses(60.0), 0.0)),
    "low-voltage disconnect": ({"soc0": 0.055, "Q_nom": 0.005, "P_aux_nom": 100.0}, pulses(25.0, delay=0.1)),
    # the aux load holds the open battery below V_rec while each pulse holds the bus up:
    # the path recloses only on the falling edge, where closed it stays below V_max
    "closing held off over each pulse": ({"soc0": 0.98, "P_aux_nom": 100.0, "V_rec": 13.6},
                                         pulses(70.0, freq=2.5)),
}
OUTPUTS = ("v_bus", "v_batt", "u_oc", "v_1", "soc", "i_batt", "i_dump", "i_aux", "v_set", "E_in", "E_batt",
           "E_dump", "E_aux", "E_loss", "E_stored", "charge_open", "aux_on")
#: voltages and soc are compared to their swing over the run, currents and energies to their peak
SWING = ("v_bus", "v_batt", "u_oc", "v_1", "soc", "v_set")


@functools.lru_cache(maxsize=None)
def reference(case, perturb=None):
    p, cur = CASES[case]
    p = dict(p)
    if perturb is not None:
        name, factor = perturb
        p[name] = p.get(name, DEFAULTS[name]) * factor
    return BatteryReference(**p).run(cur, H)


def run_fmu(case, **over):
    p, cur = CASES[case]
    s = Slave(FMU, "battery_reference", params=dict(p, **over), start_values={"i_in": 0.0})
    try:
        return step_through(s, {"i_in": cur}, OUTPUTS, H)
    finally:
        s.free()


def deviations(a, ref):
    """Largest difference of each output over the run, relative to its scale (v_set only
    while the charge path is open: before a cut-off it means nothing); the switches
    charge_open and aux_on as the fraction of steps where they differ."""
    out = {}
    for q in OUTPUTS:
        x, r = np.asarray(a[q]), ref[q]
        if q in ("charge_open", "aux_on"):
            out[q] = float(np.mean(x != r))
            continue
        if q == "v_set":
            keep = (ref["charge_open"] == 1.0) & (np.asarray(a["charge_open"]) == 1.0)
            if not keep.any():
                out[q] = 0.0
                continue
            x, r = x[keep], r[keep]
            scale = ref["v_batt"].max() - ref["v_batt"].min()
        elif q in SWING:
            scale = r.max() - r.min()
        else:
            scale = np.abs(r).max()
        diff = np.abs(x - r).max()
        out[q] = diff / scale if scale > 0.0 else diff
    return out


H_INT_FINE = 1e-5
#: what remains at h_int = 10 us is U_oc held over each substep (first order), largest
#: where the OCV is steep and the capacity small: measured 3e-8 on the plateau; 5.5e-5
#: through the cut-off (E_loss: the knee's 60 V per unit soc, soc moving 1e-5 per
#: substep); 1.9e-3 closing at V_rec (i_batt: v_t 6.5e-5 V off moves the closing by 7 us,
#: where the current steps by 10 A) and 1.8e-4 at the low-voltage disconnect (i_batt:
#: the OCV's steepest segment, 36 V per unit soc)
TOL_FINE = {"charging, aux on": 1e-6, "cut-off, latched setpoint": 2e-4, "cut-off, fixed V_dump": 2e-4,
            "closing again at V_rec": 5e-3, "low-voltage disconnect": 5e-4,
            # measured 2e-4 (v_batt at the reclosing, on the knee at soc 0.98)
            "closing held off over each pulse": 5e-4}
#: a switch may sit one step apart from the reference's at most this often
TOL_SWITCH = 2.0 / N


@pytest.fixture(scope="module")
def fine():
    return functools.lru_cache(maxsize=None)(lambda case: run_fmu(case, h_int=H_INT_FINE))


def _over(dev, tol):
    if isinstance(tol, dict):
        raise TypeError("pass the case's tolerance")
    return {q: f"{v:.2e}" for q, v in dev.items()
            if not v <= (TOL_SWITCH if q in ("charge_open", "aux_on") else tol)}


@pytest.mark.parametrize("case", list(CASES))
def test_fmu_matches_the_reference(fine, case):
    dev = deviations(fine(case), reference(case))
    assert not _over(dev, TOL_FINE[case]), _over(dev, TOL_FINE[case])


def test_the_cases_exercise_what_they_name():
    r = reference("charging, aux on")
    assert r["charge_open"].max() == 0.0 and r["aux_on"].min() == 1.0 and r["E_aux"][-1] > 0.0
    for case in ("cut-off, latched setpoint", "cut-off, fixed V_dump"):
        r = reference(case)
        opened = r["charge_open"] == 1.0
        assert opened[-1] and not opened[0]
        v_set = r["v_set"][opened][0]
        sat = v_set * 0.25 / (0.25 - 0.03)
        assert (r["i_dump"] > 0.0).any() and (r["v_bus"][opened] >= sat).any(), "regulating and full duty"
        assert ((r["v_bus"][opened] > v_set) & (r["v_bus"][opened] < sat)).any()
    assert reference("cut-off, fixed V_dump")["v_set"][-1] == 14.0
    r = reference("closing again at V_rec")
    assert (np.diff(r["charge_open"]) > 0).sum() == 1 and (np.diff(r["charge_open"]) < 0).sum() == 1
    r = reference("low-voltage disconnect")
    assert (np.diff(r["aux_on"]) < 0).any() and (np.diff(r["aux_on"]) > 0).any()
    # one cut-off per pulse (3 in 0.6 s), each held open for tens of ms though the open
    # battery is below V_rec all along: the closed-path condition is what recloses it
    r = reference("closing held off over each pulse")
    op = r["charge_open"] == 1.0
    assert (np.diff(r["charge_open"]) > 0).sum() == 3 and (np.diff(r["charge_open"]) < 0).sum() == 3
    assert op.sum() > 100 and (r["v_batt"][op] < 13.6).mean() > 0.9


#: (case, parameter): a 1 % change must exceed TOL_FINE
PERTURBED = ([("charging, aux on", n) for n in ("C_bus", "R_0", "R_1", "C_1", "R_s", "Q_nom", "soc0", "P_aux_nom")]
             + [("cut-off, latched setpoint", n) for n in ("V_max", "R_slope", "R_dump")]
             + [("cut-off, fixed V_dump", "V_dump"), ("closing again at V_rec", "V_rec"),
                ("low-voltage disconnect", "V_lvd"), ("low-voltage disconnect", "V_lvd_on"),
                ("closing held off over each pulse", "V_max")])


@pytest.mark.parametrize("case, name", PERTURBED, ids=[n for _c, n in PERTURBED])
def test_one_percent_of_any_parameter_breaks_the_tolerance(case, name):
    dev = deviations(reference(case, (name, 1.01)), reference(case))
    worst = max(v / (TOL_SWITCH if q in ("charge_open", "aux_on") else TOL_FINE[case]) for q, v in dev.items())
    assert worst > 2.0, (name, worst)


#: default h_int (0.5 ms), measured worst: 6e-5 charging on the plateau; 2.5e-3 through
#: the cut-off (E_loss: U_oc held over 0.5 ms on the knee); 9e-3 at the low-voltage
#: disconnect (i_batt). Not "closing again at V_rec": there U_oc held over 0.5 ms puts
#: v_t 6 mV off and the closing one step later, where the current steps by 10 A.
TOL_DEFAULT = {"charging, aux on": 3e-4, "cut-off, latched setpoint": 6e-3, "cut-off, fixed V_dump": 6e-3,
               "low-voltage disconnect": 2e-2,
               # measured 4.9e-4 (E_batt)
               "closing held off over each pulse": 1e-3}


@pytest.mark.parametrize("case", list(TOL_DEFAULT))
def test_default_numerics_match_the_reference(case):
    dev = deviations(run_fmu(case), reference(case))
    assert not _over(dev, TOL_DEFAULT[case]), _over(dev, TOL_DEFAULT[case])


def test_the_fmu_defaults_are_the_docs_table():
    """The reference takes docs/battery.md's table by hand; the FMU starts from it."""
    from fmpy import read_model_description
    md = {v.name: v for v in read_model_description(str(FMU)).modelVariables}
    assert {n: float(md[n].start) for n in DEFAULTS} == DEFAULTS

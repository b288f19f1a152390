"""Fig. 19's experiment: SpEhsa (motorcycle set, load_mode 2: full bridge onto the DC
bus) and BatteryCircuit co-simulated by ``harness.pair`` under the paper's sine (0.04 m
at 1 Hz, end stops moved out of the way: stroke 0.12 m, centred at 0.06 m), and the
analysis of the runs: dead band, active-zone slope, mean force, the damping through
the charge controller's cut-off, energy closure across the two FMUs, step comparison,
the coupling condition of the exchange.
``harness.scenarios.fig19`` runs these, tabulates and plots.
"""

import numpy as np

from fmu_src.battery import coupling
from fmu_src.sp_ehsa import drivetrain, generator
from fmu_src.sp_ehsa.params import parameter_set
from harness.absorber import driven_gain, friction_force
from harness.motion import Sine
from harness.pair import run_pair

AMPLITUDE = 0.04    # m, paper VI
FREQUENCY = 1.0     # Hz, paper VI
STROKE = 0.12       # m: end stops out of the way (the sine spans 80 mm)
OFFSET = 0.06       # m: mid-stroke
H = 1e-3            # s, communication step
H_REF = 1e-4        # s, reference step

#: the paper's points 1-3: (label, soc0)
STATES = (("1 low", 0.10), ("2 middle", 0.50), ("3 high", 0.98))

#: long run (Fig. 19a): from nearly empty to beyond the cut-off, capacity scaled
LONG = {"full": {"soc0": 0.05, "Q_nom": 0.04, "t_end": 55.0},
        "quick": {"soc0": 0.05, "Q_nom": 0.015, "t_end": 24.0}}
#: short cut-off run: damping through the cut-off, step comparison, energy closure
CUT = {"soc0": 0.9974, "Q_nom": 0.5}
CUT_T = {"full": 6.0, "quick": 4.5}
#: the cut-off run's variants: the dump chopper at its fixed setpoint V_dump, and no dump
#: path at all (a setpoint of 60 V, above any emf of the sine: the chopper never conducts)
FIXED_SETPOINT = {"dump_latch": 0}
NO_DUMP = {"dump_latch": 0, "V_dump": 60.0}
#: N/m: a near-rigid belt (SpEhsa's k_c), to tell the belt's lag from the damper
RIGID_BELT = 1e9

S_OUT = ("F_mean", "omega_gen", "E_elec")
B_OUT = ("v_batt", "soc", "u_oc", "i_batt", "i_dump", "v_set", "E_in", "E_batt", "E_dump", "E_aux",
         "E_loss", "E_stored", "charge_open")


def spehsa_params(**over):
    """SpEhsa for this study: motorcycle set, bridge onto the bus, stroke out of the way."""
    p = parameter_set("motorcycle")
    p.update(load_mode=2, stroke=STROKE)
    p.update(over)
    return p


def motion(amplitude=AMPLITUDE, frequency=FREQUENCY):
    """x(t) = OFFSET + amplitude sin(2 pi f t) [m]."""
    return Sine(amplitude, frequency, OFFSET)


def bus_resistance(bp):
    """What the bridge sees behind the bus while the battery charges [Ohm]: the charge
    path R_s and the battery's series R_0 (BatteryCircuit parameters ``bp``)."""
    return bp["R_s"] + bp["R_0"]


def electrical_slope(p, R_bus):
    """Active-zone slope [N.s/m] of an ideal bridge onto a source behind R_bus [Ohm]:
    B K_i K_gen G / (R_i + R_bus) (power flowing into the train)."""
    B = driven_gain(p)
    G = drivetrain.gear_ratio(p["r_pp"], p["k_ec"], p["k_mul"])
    return B * p["K_i"] * p["K_gen"] * G / (p["R_i"] + R_bus)


# ------------------------------------------------------------------ analysis
def _kinematics(res, h, amplitude, frequency):
    """Stroke velocity and acceleration at each step's midpoint (the sine is known)."""
    m, tm = motion(amplitude, frequency), res["t"] - 0.5 * h
    return m.velocity(tm), m.acceleration(tm)


def _rotor(res, p, h):
    """Rotor rim speed u [m/s] at the step midpoint and its mean rate over the step."""
    G = drivetrain.gear_ratio(p["r_pp"], p["k_ec"], p["k_mul"])
    u = res["omega_gen"] / G
    u_prev = np.r_[u[0], u[:-1]]
    return 0.5 * (u + u_prev), (u - u_prev) / h


def active_zone(F, i_dc, F_fric, frac=0.1):
    """Samples in the active zone: the bridge conducts and |F| is more than ``frac`` of
    the peak above the friction level (the onset, where the inductance matters, left out)."""
    aF = np.abs(F)
    peak = aF.max()
    return (i_dc > 0.0) & (aF > F_fric + frac * (peak - F_fric))


def fit_active_zone(speed, rate, F, sel, F_fric):
    """Least squares |F| = c |speed| + m rate sign + f0 over ``sel``.

    Returns (c [N.s/m], knee [m/s]): the slope, and the speed at which the fitted line
    meets the friction level F_fric (the dead-band velocity, friction accounted for).
    ``rate`` is the acceleration (stroke fit: inertia and the belt's lag) or the rotor's
    rate (rotor fit: inertia).
    """
    s = np.sign(speed[sel])
    A = np.c_[s * speed[sel], s * rate[sel], np.ones(int(sel.sum()))]
    (c, _m, f0), *_ = np.linalg.lstsq(A, s * F[sel], rcond=None)
    return float(c), float((F_fric - f0) / c)


def pulse_starts(i_dc, quiet=50):
    """Indices where a current pulse starts: conduction after at least ``quiet`` steps
    without (belt ringing can make the bridge blink just after a pulse; that is no start)."""
    on = i_dc > 0.0
    starts = []
    last_on = -quiet - 1
    for k in np.where(on)[0]:
        if k - last_on > quiet and k > 0:
            starts.append(k)
        last_on = k
    return np.array(starts, dtype=int)


def onsets(speed, i_dc, v_bus, p, keep=None):
    """At each pulse start (inside ``keep``): (|speed| there, v_th from the bus voltage
    just before, that bus voltage)."""
    start = pulse_starts(i_dc)
    if keep is not None:
        start = start[keep[start]]
    v_on = np.abs(speed[start])
    v_th = np.array([generator.dead_band_velocity(p, v_bus[k - 1]) for k in start])
    return v_on, v_th, v_bus[start - 1]


def half_cycle_means(t, F, frequency, t0=0.0):
    """(mid times, mean |F|) over each half period."""
    half = 0.5 / frequency
    k = np.floor((t - 1e-12 - t0) / half).astype(int)
    n = k.max() + 1
    sums = np.bincount(k, weights=np.abs(F), minlength=n)
    cnt = np.bincount(k, minlength=n)
    ok = cnt > 0
    mids = (np.arange(n) + 0.5) * half + t0
    return mids[ok], sums[ok] / cnt[ok]


def analyse_state(res, p, h, t_from, amplitude=AMPLITUDE, frequency=FREQUENCY):
    """Dead band, slopes and mean force of one state over t > t_from."""
    keep = res["t"] > t_from + 1e-12
    v, a = _kinematics(res, h, amplitude, frequency)
    u, du = _rotor(res, p, h)
    F, i_dc, vb = res["F_mean"], res["i_dc"], res["v_bus"]
    F_fric = friction_force(p)
    sel = keep & active_zone(np.where(keep, F, 0.0), i_dc, F_fric)
    c_stroke, knee_stroke = fit_active_zone(v, a, F, sel, F_fric)
    c_rotor, knee_rotor = fit_active_zone(u, du, F, sel, F_fric)
    v_on, v_th, vb_on = onsets(v, i_dc, vb, p, keep)
    return {
        "v_bus_rest": float(vb_on.mean()), "v_th": float(v_th.mean()), "v_onset": float(v_on.mean()),
        "knee_stroke": knee_stroke, "knee_rotor": knee_rotor,
        "slope_stroke": c_stroke, "slope_rotor": c_rotor,
        "mean_F": float(np.abs(F[keep]).mean()), "peak_F": float(np.abs(F[keep]).max()),
        "v_batt": float(res["v_batt"][keep].mean()), "soc": float(res["soc"][keep].mean()),
    }


def closure(res):
    """(E_elec of SpEhsa, sum of BatteryCircuit's terms, relative difference)."""
    e = float(res["E_elec"][-1])
    terms = sum(float(res[k][-1]) for k in ("E_batt", "E_dump", "E_aux", "E_loss", "E_stored"))
    return e, terms, (e - terms) / e


def cutoff_time(res):
    """Time [s] of the first step with the charge path open, or None."""
    k = np.where(res["charge_open"] > 0.5)[0]
    return float(res["t"][k[0]]) if len(k) else None


def damping_around_cutoff(res, frequency=FREQUENCY, n_after=4):
    """Mean |F| over the last whole half-cycle before the cut-off and over the
    ``n_after`` whole half-cycles after it: (before, after, ratio)."""
    t_c = cutoff_time(res)
    if t_c is None:
        return None
    mids, m = half_cycle_means(res["t"], res["F_mean"], frequency)
    half = 0.5 / frequency
    before = m[mids + 0.5 * half <= t_c]
    after = m[mids - 0.5 * half >= t_c][:n_after]
    if not len(before) or len(after) < n_after:
        return None
    return float(before[-1]), float(after.mean()), float(after.mean() / before[-1])


def run_states(h=H, periods=3, amplitude=AMPLITUDE, frequency=FREQUENCY, spehsa_over=None, states=STATES):
    """One run per battery state; returns {label: (result, analysis)}."""
    p = spehsa_params(**(spehsa_over or {}))
    out = {}
    t_end = periods / frequency
    for label, soc0 in states:
        res = run_pair(motion(amplitude, frequency), t_end, h, p, {"soc0": soc0}, s_outputs=S_OUT,
                       b_outputs=B_OUT, name=f"fig19_{soc0}")
        out[label] = (res, analyse_state(res, p, h, t_end - (periods - 1) / frequency, amplitude, frequency))
    return out


def run_cutoff(h, t_end, battery=None, every=1):
    """The cut-off run (``CUT``: nearly full, capacity scaled 1/10) at step h."""
    bp = dict(CUT)
    bp.update(battery or {})
    return run_pair(motion(), t_end, h, spehsa_params(), bp, s_outputs=S_OUT, b_outputs=B_OUT,
                    every=every, name="fig19_cut")


def run_long(cfg, h=H):
    """The long run (Fig. 19a): ``cfg`` one of ``LONG`` (soc0, scaled Q_nom, t_end)."""
    return run_pair(motion(), cfg["t_end"], h, spehsa_params(), {"soc0": cfg["soc0"], "Q_nom": cfg["Q_nom"]},
                    s_outputs=S_OUT, b_outputs=B_OUT, name="fig19_long")


def state_marks(res, states=STATES):
    """Where a run passes the battery states of points 1-3: [(label, index of the first
    step at or beyond that soc)], the states it reaches only."""
    n = len(res["t"])
    return [(label, min(int(np.searchsorted(res["soc"], soc)), n - 1))
            for label, soc in states if res["soc"][-1] >= soc]


def value_at(res, key, t):
    """``res[key]`` at the first step at or after time t [s]."""
    return float(res[key][np.searchsorted(res["t"], t)])


def spread(values):
    """Largest / smallest of ``values`` [1]: 1 when they are all the same."""
    return max(values) / min(values)


def falls_monotonically(values):
    """Each value below the one before it."""
    return all(x > y for x, y in zip(values, values[1:]))


def substeps(h, bp):
    """How many of BatteryCircuit's internal substeps (at most ``h_int``) one
    communication step h takes, for the coupling matrix."""
    return max(1, int(np.ceil(h / bp["h_int"] - 1e-9)))


def coupling_condition(p, bp, h=H):
    """The Jacobi exchange's stability at step h (``fmu_src.battery.coupling``):
    (h / (R_i C_bus), {"capacitor only" | "battery path": (exact decay per step of
    the circuit's slowest mode, the exchange's spectral radius)}). Stable iff the ratio
    is below 1 with the capacitor alone on the bus."""
    ratio = h / coupling.h_stable(p["R_i"], bp["C_bus"])
    n_sub = substeps(h, bp)
    radii = {}
    for g, lab in ((0.0, "capacitor only"), (1.0 / bus_resistance(bp), "battery path")):
        rho = coupling.spectral_radius(coupling.jacobi_matrix(h, p["R_i"], p["L_i"], bp["C_bus"], g, n_sub))
        radii[lab] = (coupling.exact_radius(h, p["R_i"], p["L_i"], bp["C_bus"], g), rho)
    return ratio, radii


#: the unit of each quantity ``step_pairs`` compares
STEP_UNITS = {"mean |F|": "N", "E_elec": "J", "E_batt": "J", "E_dump": "J", "v_batt end": "V",
              "cut-off time": "s", "peak v_bus": "V"}


def step_pairs(res, ref):
    """{quantity: (value of ``res``, value of ``ref``)} for comparing two step sizes."""
    out = {"mean |F|": (float(np.abs(res["F_mean"]).mean()), float(np.abs(ref["F_mean"]).mean()))}
    for k in ("E_elec", "E_batt", "E_dump"):
        out[k] = (float(res[k][-1]), float(ref[k][-1]))
    out["v_batt end"] = (float(res["v_batt"][-1]), float(ref["v_batt"][-1]))
    out["peak v_bus"] = (float(res["v_bus"].max()), float(ref["v_bus"].max()))
    tc, tc_ref = cutoff_time(res), cutoff_time(ref)
    if tc is not None and tc_ref is not None:
        out["cut-off time"] = (tc, tc_ref)
    return out


def step_differences(res, ref):
    """{quantity: relative difference [1]} of ``res`` against ``ref`` (see step_pairs);
    a cut-off in only one of them counts as infinite."""
    pairs = step_pairs(res, ref)
    out = {k: abs(a - b) / abs(b) for k, (a, b) in pairs.items() if b != 0.0}
    if (cutoff_time(res) is None) != (cutoff_time(ref) is None):
        out["cut-off time"] = float("inf")
    return out

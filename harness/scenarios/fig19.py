"""Fig. 19: the battery's state of charge and the damping of the SP-EHSA (Section VI).

SpEhsa (motorcycle set, load_mode 2: full bridge onto the DC bus) and BatteryCircuit
(capacitor, LiFePO4 4S battery, charge controller, dump chopper) are co-simulated by
the plain Jacobi loop of ``harness.pair`` at 1 ms, under the paper's sine: 0.04 m
amplitude at 1 Hz. The amplitude needs 80 mm of travel, twice SpEhsa's 40 mm stroke,
so the end stops are moved out of the way for this study: stroke = 0.12 m, the sine
centred at 0.06 m (the paper's Section VI study has no end stop either).

- Points 1-3 (low, middle, high battery voltage): one run each with the nominal
  5 A.h battery (its voltage moves by millivolts over the run), F-x and F-v curves;
  the dead-band velocity against v_th = (v_bus + 2 V_f) r_pp/(K_gen k_ec k_mul); the
  slope of the active zone; the mean |F|.
- Fig. 19a: one long run with the capacity scaled down (stated below) so that the
  battery charges from nearly empty to the charge controller's cut-off within a
  minute, passing points 1-3; after the cut-off the dump chopper holds the damping.
  The same run without the dump path shows what it prevents.
- Numerics: the cut-off run at 1 ms against 0.1 ms, energy closure across the two
  FMUs, the coupling condition h < R_i C_bus.
"""


import numpy as np

from fmu_src.battery import coupling, ocv
from fmu_src.battery.params import DEFAULTS as BATTERY_DEFAULTS
from fmu_src.sp_ehsa import drivetrain, generator
from fmu_src.sp_ehsa.params import parameter_set
from harness import options, plots
from harness.pair import run_pair
from harness.report import Section
from harness.tables import write_csv

NAME = "fig19"
TITLE = "Fig. 19: battery state of charge and the damping of the SP-EHSA (bridge, capacitor, battery)"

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
    w = 2.0 * np.pi * frequency
    return lambda t: OFFSET + amplitude * np.sin(w * t)


def friction_force(p):
    """Coulomb friction seen at the stroke [N]: T_cu B (power flowing into the train)."""
    return p["T_cu"] * drivetrain.torque_gain(p, drivetrain.stage_factors(p, True, int(p["efficiency_model"])))


def electrical_slope(p, R_bus):
    """Active-zone slope [N.s/m] of an ideal bridge onto a source behind R_bus [Ohm]:
    B K_i K_gen G / (R_i + R_bus) (power flowing into the train)."""
    B = drivetrain.torque_gain(p, drivetrain.stage_factors(p, True, int(p["efficiency_model"])))
    G = drivetrain.gear_ratio(p["r_pp"], p["k_ec"], p["k_mul"])
    return B * p["K_i"] * p["K_gen"] * G / (p["R_i"] + R_bus)


# ------------------------------------------------------------------ analysis
def _kinematics(res, h, amplitude, frequency):
    """Stroke velocity and acceleration at each step's midpoint (the sine is known)."""
    w = 2.0 * np.pi * frequency
    tm = res["t"] - 0.5 * h
    return amplitude * w * np.cos(w * tm), -amplitude * w * w * np.sin(w * tm)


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


# ------------------------------------------------------------------ scenario
def add_arguments(parser):
    parser.add_argument("--long-capacity", type=options.FINITE, default=None,
                        help="scaled capacity Q_nom [A.h] of the long (Fig. 19a) run")


def _write_csv(path, header, columns):
    write_csv(path, header, ([f"{q:.9g}" if isinstance(q, float) else q for q in row] for row in zip(*columns)))


def run(args, out):
    from harness.errors import UserError

    mode = "quick" if args.quick else "full"
    long_cfg = dict(LONG[mode])
    if args.long_capacity is not None:
        if not (0.0 < args.long_capacity <= 10.0):
            raise UserError(f"--long-capacity {args.long_capacity!r} A.h must be in (0, 10]")
        long_cfg["Q_nom"] = args.long_capacity
    p = spehsa_params()
    bd = BATTERY_DEFAULTS
    R_bus = bd["R_s"] + bd["R_0"]
    sec = Section(NAME, TITLE, "python -m harness fig19" + (" --quick" if args.quick else ""),
                  f"SpEhsa motorcycle set, load_mode 2 (bridge, V_f {p['V_f']:g} V), stroke {STROKE:g} m "
                  f"(end stops out of the way: the paper's 40 mm sine spans 80 mm), sine {AMPLITUDE * 1e3:g} mm "
                  f"at {FREQUENCY:g} Hz about x = {OFFSET * 1e3:g} mm; BatteryCircuit defaults ({ocv.CHEMISTRY}, "
                  f"Q_nom {bd['Q_nom']:g} A.h, C_bus {bd['C_bus']:g} F); Jacobi exchange, step {H * 1e3:g} ms")

    # --- points 1-3 ---
    periods = 2 if args.quick else 3
    states = run_states(H, periods)
    c_theory = electrical_slope(p, R_bus)
    rigid = run_states(H, 2, spehsa_over={"k_c": 1e9})
    for label, (_res, a) in states.items():
        sec.add(f"point {label}: bus voltage before conduction", None, a["v_bus_rest"], "V",
                note=f"battery soc {a['soc']:.3f}")
        sec.add(f"point {label}: dead-band velocity (F-v knee) vs v_th", a["v_th"], a["knee_stroke"], "m/s",
                tol=5.0, note="paper: no damping while the emf is below the battery voltage; v_th = "
                "(v_bus + 2 V_f) r_pp/(K_gen k_ec k_mul); knee = active-zone line meets the friction level")
        sec.add(f"point {label}: conduction onset velocity vs v_th", a["v_th"], a["v_onset"], "m/s", tol=2.0)
        sec.add(f"point {label}: active-zone slope (rotor rim speed)", c_theory, a["slope_rotor"], "N.s/m",
                tol=5.0, note="B K_i K_gen G/(R_i + R_s + R_0); paper: constant")
        sec.add(f"point {label}: active-zone slope (stroke speed)", None, a["slope_stroke"], "N.s/m",
                note="lower than the rotor's: belt compliance (c/k_c = 19 ms lag)")
        sec.add(f"point {label}: mean |F|", None, a["mean_F"], "N")
    sl = [a["slope_rotor"] for _, a in states.values()]
    ss = [a["slope_stroke"] for _, a in states.values()]
    sr = [a["slope_stroke"] for _, a in rigid.values()]
    sec.add("active-zone slope, largest / smallest of points 1-3 (rotor rim speed)", 1.0, max(sl) / min(sl), "1",
            tol=5.0, note="paper VI: the slope of the active zone remains constant")
    sec.add("same, stroke speed, near-rigid belt (k_c 1e9)", 1.0, max(sr) / min(sr), "1", tol=5.0)
    sec.add("same, stroke speed, default belt", 1.0, max(ss) / min(ss), "1",
            note="the belt's lag transient is a larger share of the shorter pulses at high voltage")
    mf = [a["mean_F"] for _, a in states.values()]
    sec.add("mean |F| point 3 / point 1", None, mf[-1] / mf[0], "1",
            note="paper: the average force decreases notably as the charging voltage increases; "
                 + ("falls monotonically" if all(x > y for x, y in zip(mf, mf[1:])) else "NOT monotonic"))

    # --- long run (Fig. 19a) ---
    lp = {"soc0": long_cfg["soc0"], "Q_nom": long_cfg["Q_nom"]}
    long = run_pair(motion(), long_cfg["t_end"], H, p, lp, s_outputs=S_OUT, b_outputs=B_OUT, name="fig19_long")
    t_c = cutoff_time(long)
    e, terms, rel = closure(long)
    sec.add("long run: capacity (scaled)", None, long_cfg["Q_nom"], "A.h",
            note=f"scaled from {bd['Q_nom']:g} A.h so the charge takes seconds; R_0, R_1, C_1 as the full pack")
    sec.add("long run: cut-off time", None, t_c, "s",
            note=f"soc0 {lp['soc0']:g}; the charge path opens at v_batt = {bd['V_max']:g} V")
    if t_c is not None:
        kc = np.searchsorted(long["t"], t_c)
        sec.add("long run: soc at cut-off", None, float(long["soc"][kc]), "1")
    sec.add("long run: energy closure, E_batt + E_dump + E_aux + stored + losses vs SpEhsa E_elec", e, terms,
            "J", tol=0.5, note="the two FMUs' books, exchanged at 1 ms")

    # --- cut-off run: damping held, step comparison, closure ---
    T = CUT_T[mode]
    every = int(round(H / H_REF))
    cut = run_cutoff(H, T)
    fixed = run_cutoff(H, T, {"dump_latch": 0})
    nodump = run_cutoff(H, T, {"dump_latch": 0, "V_dump": 60.0})
    t_c2 = cutoff_time(cut)
    sec.add("cut-off run: cut-off time", None, t_c2, "s",
            note=f"soc0 {CUT['soc0']:g}, Q_nom {CUT['Q_nom']:g} A.h (scaled 1/10 so the voltage moves "
                 "tens of mV per cycle, as the BMS sees it)")
    for r, lab, tol in ((cut, "dump chopper (setpoint sampled at cut-off)", 5.0),
                        (fixed, f"dump chopper, fixed V_dump {bd['V_dump']:g} V", None),
                        (nodump, "no dump path (capacitor only)", None)):
        held = damping_around_cutoff(r)
        if held:
            sec.add(f"mean |F| after / before cut-off: {lab}", 1.0 if tol else None, held[2], "1", tol=tol,
                    note=f"last half-cycle before {held[0]:.1f} N, next four after {held[1]:.1f} N")
    ref = run_cutoff(H_REF, T, every=every)
    units = {"mean |F|": "N", "E_elec": "J", "E_batt": "J", "E_dump": "J", "v_batt end": "V",
             "cut-off time": "s", "peak v_bus": "V"}
    for k, (a, b) in step_pairs(cut, ref).items():
        sec.add(f"cut-off run at 1 ms (paper column: 0.1 ms): {k}", b, a, units[k], tol=2.0)
    ref_nd = run_cutoff(H_REF, T, {"dump_latch": 0, "V_dump": 60.0}, every=every)
    for k, (a, b) in step_pairs(nodump, ref_nd).items():
        if k in ("E_elec", "E_batt", "peak v_bus", "mean |F|"):
            sec.add(f"no-dump run (capacitor only after cut-off) at 1 ms (paper column: 0.1 ms): {k}", b, a,
                    units[k], tol=2.0, note="the capacitor-only bus is the weakest point of the exchange"
                    if k == "peak v_bus" else "")
    for r, lab, tol in ((cut, "cut-off run", 0.5), (nodump, "no-dump run", None)):
        e, terms, rel = closure(r)
        sec.add(f"{lab}: energy closure at 1 ms (paper column: SpEhsa E_elec)", e, terms, "J", tol=tol,
                note="" if tol else "Jacobi books differ by about (h/2) int i dv: largest while the "
                "capacitor alone charges; Gauss-Seidel telescopes it away")

    # --- coupling condition ---
    ratio = H / coupling.h_stable(p["R_i"], bd["C_bus"])
    n_sub = max(1, int(np.ceil(H / bd["h_int"] - 1e-9)))
    sec.add("coupling: h / (R_i C_bus)", None, ratio, "1",
            note="the Jacobi exchange is stable iff < 1 (capacitor only on the bus); margin x"
                 f"{1.0 / ratio:.1f}")
    for g, lab in ((0.0, "capacitor only"), (1.0 / R_bus, "battery path")):
        rho = coupling.spectral_radius(coupling.jacobi_matrix(H, p["R_i"], p["L_i"], bd["C_bus"], g, n_sub))
        ex = coupling.exact_radius(H, p["R_i"], p["L_i"], bd["C_bus"], g)
        sec.add(f"coupling: Jacobi decay per step vs exact, {lab}", ex, rho, "1",
                note="slowest mode of the exchange against the circuit's own")

    # --- figures ---
    fig, ax = plots.figure(3, 1, size=(5.2, 4.0))
    a0 = ax[0][0]
    a0.plot(long["t"], long["v_batt"], lw=0.6, label="battery terminal v_batt")
    a0.plot(long["t"], long["u_oc"], lw=1.2, label="open-circuit U_oc")
    for label, soc_pt in STATES:
        if long["soc"][-1] >= soc_pt:
            k = min(int(np.searchsorted(long["soc"], soc_pt)), len(long["t"]) - 1)
            a0.plot(long["t"][k], long["u_oc"][k], "o", color="k")
            a0.annotate(label.split()[0], (long["t"][k], long["u_oc"][k]), textcoords="offset points",
                        xytext=(-10, 6))
    if t_c is not None:
        a0.axvline(t_c, color="r", ls=":", label="charge path opens")
    a0.set_xlabel("time [s]")
    a0.set_ylabel("voltage [V]")
    a0.set_title(f"a) battery voltage (Q_nom scaled to {long_cfg['Q_nom']:g} A.h)")
    a0.legend(fontsize=7)
    for label, (r, a) in states.items():
        keep = r["t"] > r["t"][-1] - 1.0 / FREQUENCY
        ax[0][1].plot((r["x"][keep] - OFFSET) * 1e3, r["F_mean"][keep], label=f"{label}, {a['v_bus_rest']:.2f} V")
        ax[0][2].plot(r["v"][keep], r["F_mean"][keep], label=label)
    ax[0][1].set_xlabel("displacement [mm]")
    ax[0][1].set_ylabel("force [N]")
    ax[0][1].set_title("b) force-displacement")
    ax[0][1].legend(fontsize=7)
    ax[0][2].set_xlabel("velocity [m/s]")
    ax[0][2].set_ylabel("force [N]")
    ax[0][2].set_title("c) force-velocity")
    sec.figures.append(plots.save(fig, out / "fig19.png"))

    fig, ax = plots.figure(2, 1, size=(6.0, 4.0))
    for r, lab in ((cut, "dump, setpoint sampled"), (fixed, f"dump, fixed {bd['V_dump']:g} V"),
                   (nodump, "no dump path")):
        mids, m = half_cycle_means(r["t"], r["F_mean"], FREQUENCY)
        ax[0][0].plot(mids, m, ".-", label=lab)
        ax[0][1].plot(r["t"], r["v_bus"], lw=0.7, label=f"v_bus, {lab}")
    for a in ax[0]:
        if t_c2 is not None:
            a.axvline(t_c2, color="r", ls=":", label="charge path opens")
        a.set_xlabel("time [s]")
        a.legend(fontsize=7)
    ax[0][0].set_ylabel("mean |F| per half-cycle [N]")
    ax[0][0].set_title("damping through the cut-off")
    ax[0][1].set_ylabel("bus voltage [V]")
    ax[0][1].set_title("bus through the cut-off")
    sec.figures.append(plots.save(fig, out / "fig19_cutoff.png"))

    # --- CSV ---
    cols = {"state": [], "t_s": [], "x_m": [], "v_mps": [], "F_N": [], "i_dc_A": [], "v_bus_V": []}
    for label, (r, _a) in states.items():
        n = len(r["t"])
        cols["state"] += [label] * n
        for key, src in (("t_s", "t"), ("x_m", "x"), ("v_mps", "v"), ("F_N", "F_mean"), ("i_dc_A", "i_dc"),
                         ("v_bus_V", "v_bus")):
            cols[key] += [float(q) for q in r[src]]
    _write_csv(out / "fig19_states.csv", list(cols), list(cols.values()))
    step = 5
    names = ("t", "x", "v", "F_mean", "i_dc", "v_bus", "v_batt", "u_oc", "soc", "i_batt", "i_dump", "charge_open")
    _write_csv(out / "fig19_long.csv", list(names), [[float(q) for q in long[k][::step]] for k in names])

    sec.note("Points 1-3 are separate runs at the nominal capacity, so each is a snapshot at one battery "
             "state, like the paper's; the long run (capacity scaled down so the charge takes seconds, not "
             "hours) is Fig. 19a and passes the same states (marked). The dead-band velocity is the knee of "
             "the F-v curve: a least-squares line over the active zone, |F| = c|v| + m a sgn(v) + f0 (the "
             "acceleration term takes the inertia and the belt's lag), met with the friction level "
             f"T_cu B = {friction_force(p):.1f} N; v_th uses the bus voltage just before conduction.")
    sec.note("The active-zone slope is fitted against the rotor rim speed u = omega_gen/G (the slope of the "
             "electrical damper, which the paper says stays constant) and against the stroke speed. With "
             "SpEhsa's belt (k_c 2e6 N/m) the rotor lags the stroke by about c/k_c = 19 ms in the active "
             "zone, so the stroke-speed slope is lower and drifts with the pulse length; with a near-rigid "
             "belt both coincide.")
    sec.note("After the cut-off the dump chopper regulates the bus to the battery's terminal voltage "
             "sampled as the charge path opened, behind R_slope = R_s + R_0: the full battery's own "
             "characteristic, so the damping continues where the battery left it. A fixed setpoint "
             f"(V_dump {bd['V_dump']:g} V) steps the damping by the difference; without a dump path the "
             "capacitor charges up to the emf peak and only friction is left. The cut-off run uses a "
             "capacity scaled to 1/10 so that the BMS sees the voltage rise tens of mV per cycle; the "
             "long run's much stronger scaling crosses the end-of-charge knee within one cycle.")
    return sec

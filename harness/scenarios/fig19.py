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
from harness import options, plots
from harness.experiments.battery import (AMPLITUDE, B_OUT, CUT, CUT_T, FREQUENCY, H, H_REF, LONG,  # noqa: F401
                                         OFFSET, STATES, STROKE, S_OUT, closure, cutoff_time,
                                         damping_around_cutoff, electrical_slope, friction_force,
                                         half_cycle_means, motion, run_cutoff, run_states, spehsa_params,
                                         step_differences, step_pairs)
from harness.pair import run_pair
from harness.report import Section
from harness.tables import write_csv

NAME = "fig19"
TITLE = "Fig. 19: battery state of charge and the damping of the SP-EHSA (bridge, capacitor, battery)"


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
                  f"(end stops out of the way: the paper's {AMPLITUDE * 1e3:g} mm sine spans "
                  f"{2 * AMPLITUDE * 1e3:g} mm), sine {AMPLITUDE * 1e3:g} mm "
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

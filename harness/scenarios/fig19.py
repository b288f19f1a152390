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


from fmu_src.battery import ocv
from fmu_src.battery.params import DEFAULTS as BATTERY_DEFAULTS
from harness import options, plots
from harness.absorber import friction_force
from harness.errors import UserError
from harness.experiments.battery import (AMPLITUDE, CUT, CUT_T, FIXED_SETPOINT, FREQUENCY, H, H_REF, LONG, NO_DUMP,
                                         OFFSET, RIGID_BELT, STEP_UNITS, STROKE, bus_resistance, closure,
                                         coupling_condition, cutoff_time, damping_around_cutoff, electrical_slope,
                                         falls_monotonically, half_cycle_means, run_cutoff,
                                         run_long, run_states, spehsa_params, spread, state_marks, step_pairs,
                                         value_at)
from harness.report import Section
from harness.tables import write_csv

NAME = "fig19"
TITLE = "Fig. 19: battery state of charge and the damping of the SP-EHSA (bridge, capacitor, battery)"


def add_arguments(parser):
    parser.add_argument("--long-capacity", type=options.FINITE, default=None,
                        help="scaled capacity Q_nom [A.h] of the long (Fig. 19a) run")


def _long_config(args, mode):
    """The long run's ``LONG`` entry, with ``--long-capacity`` if given."""
    cfg = dict(LONG[mode])
    if args.long_capacity is not None:
        if not (0.0 < args.long_capacity <= 10.0):
            raise UserError(f"--long-capacity {args.long_capacity!r} A.h must be in (0, 10]")
        cfg["Q_nom"] = args.long_capacity
    return cfg


def run(args, out):
    """Run points 1-3, the long run and the cut-off runs (``harness.experiments.battery``),
    then tabulate, plot and write the CSVs; returns the report section."""
    mode = "quick" if args.quick else "full"
    long_cfg = _long_config(args, mode)
    p, bd = spehsa_params(), BATTERY_DEFAULTS
    sec = Section(NAME, TITLE, "python -m harness fig19" + (" --quick" if args.quick else ""),
                  f"SpEhsa motorcycle set, load_mode 2 (bridge, V_f {p['V_f']:g} V), stroke {STROKE:g} m "
                  f"(end stops out of the way: the paper's {AMPLITUDE * 1e3:g} mm sine spans "
                  f"{2 * AMPLITUDE * 1e3:g} mm), sine {AMPLITUDE * 1e3:g} mm "
                  f"at {FREQUENCY:g} Hz about x = {OFFSET * 1e3:g} mm; BatteryCircuit defaults ({ocv.CHEMISTRY}, "
                  f"Q_nom {bd['Q_nom']:g} A.h, C_bus {bd['C_bus']:g} F); Jacobi exchange, step {H * 1e3:g} ms")

    states = run_states(H, 2 if args.quick else 3)
    rigid = run_states(H, 2, spehsa_over={"k_c": RIGID_BELT})
    long = run_long(long_cfg)
    T, every = CUT_T[mode], int(round(H / H_REF))
    cuts = {"cut": run_cutoff(H, T), "fixed": run_cutoff(H, T, FIXED_SETPOINT), "nodump": run_cutoff(H, T, NO_DUMP)}
    refs = {"cut": run_cutoff(H_REF, T, every=every), "nodump": run_cutoff(H_REF, T, NO_DUMP, every=every)}

    _point_rows(sec, p, states, rigid)
    _long_rows(sec, long, long_cfg)
    _cutoff_rows(sec, cuts, refs)
    _coupling_rows(sec, p)
    sec.figures.append(_plot_long_and_states(out / "fig19.png", long, long_cfg, states))
    sec.figures.append(_plot_cutoff(out / "fig19_cutoff.png", cuts))
    _write_csvs(out, states, long)
    _notes(sec, p)
    return sec


# ------------------------------------------------------------------ rows
def _each(runs, key):
    """``key`` of each run's analysis, in the order of the runs."""
    return [a[key] for _, a in runs.values()]


def _point_rows(sec, p, states, rigid):
    """Points 1-3: dead band, slopes, mean force; the slopes' spread."""
    c_theory = electrical_slope(p, bus_resistance(BATTERY_DEFAULTS))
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
                note=f"lower than the rotor's: belt compliance (c/k_c = {1e3 * c_theory / p['k_c']:.1f} ms lag)")
        sec.add(f"point {label}: mean |F|", None, a["mean_F"], "N")
    sec.add("active-zone slope, largest / smallest of points 1-3 (rotor rim speed)", 1.0,
            spread(_each(states, "slope_rotor")), "1", tol=5.0,
            note="paper VI: the slope of the active zone remains constant")
    sec.add(f"same, stroke speed, near-rigid belt (k_c {_sci(RIGID_BELT)})", 1.0, spread(_each(rigid, "slope_stroke")),
            "1", tol=5.0)
    sec.add("same, stroke speed, default belt", 1.0, spread(_each(states, "slope_stroke")), "1",
            note="the belt's lag transient is a larger share of the shorter pulses at high voltage")
    mf = _each(states, "mean_F")
    sec.add("mean |F| point 3 / point 1", None, mf[-1] / mf[0], "1",
            note="paper: the average force decreases notably as the charging voltage increases; "
                 + ("falls monotonically" if falls_monotonically(mf) else "NOT monotonic"))


def _long_rows(sec, long, cfg):
    """Fig. 19a's long run: the scaled capacity, the cut-off, the energy closure."""
    bd = BATTERY_DEFAULTS
    t_c = cutoff_time(long)
    e, terms, _rel = closure(long)
    sec.add("long run: capacity (scaled)", None, cfg["Q_nom"], "A.h",
            note=f"scaled from {bd['Q_nom']:g} A.h so the charge takes seconds; R_0, R_1, C_1 as the full pack")
    sec.add("long run: cut-off time", None, t_c, "s",
            note=f"soc0 {cfg['soc0']:g}; the charge path opens at v_batt = {bd['V_max']:g} V")
    if t_c is not None:
        sec.add("long run: soc at cut-off", None, value_at(long, "soc", t_c), "1")
    sec.add("long run: energy closure, E_batt + E_dump + E_aux + stored + losses vs SpEhsa E_elec", e, terms,
            "J", tol=0.5, note="the two FMUs' books, exchanged at 1 ms")


def _cutoff_rows(sec, cuts, refs):
    """The cut-off run: the damping held through it, 1 ms against 0.1 ms, the closure."""
    bd = BATTERY_DEFAULTS
    sec.add("cut-off run: cut-off time", None, cutoff_time(cuts["cut"]), "s",
            note=f"soc0 {CUT['soc0']:g}, Q_nom {CUT['Q_nom']:g} A.h (scaled 1/10 so the voltage moves "
                 "tens of mV per cycle, as the BMS sees it)")
    for key, lab, tol in (("cut", "dump chopper (setpoint sampled at cut-off)", 5.0),
                          ("fixed", f"dump chopper, fixed V_dump {bd['V_dump']:g} V", None),
                          ("nodump", "no dump path (capacitor only)", None)):
        held = damping_around_cutoff(cuts[key])
        if held:
            sec.add(f"mean |F| after / before cut-off: {lab}", 1.0 if tol else None, held[2], "1", tol=tol,
                    note=f"last half-cycle before {held[0]:.1f} N, next four after {held[1]:.1f} N")
    for k, (a, b) in step_pairs(cuts["cut"], refs["cut"]).items():
        sec.add(f"cut-off run at 1 ms (paper column: 0.1 ms): {k}", b, a, STEP_UNITS[k], tol=2.0)
    for k, (a, b) in step_pairs(cuts["nodump"], refs["nodump"]).items():
        if k in ("E_elec", "E_batt", "peak v_bus", "mean |F|"):
            sec.add(f"no-dump run (capacitor only after cut-off) at 1 ms (paper column: 0.1 ms): {k}", b, a,
                    STEP_UNITS[k], tol=2.0, note="the capacitor-only bus is the weakest point of the exchange"
                    if k == "peak v_bus" else "")
    for key, lab, tol in (("cut", "cut-off run", 0.5), ("nodump", "no-dump run", None)):
        e, terms, _rel = closure(cuts[key])
        sec.add(f"{lab}: energy closure at 1 ms (paper column: SpEhsa E_elec)", e, terms, "J", tol=tol,
                note="" if tol else "Jacobi books differ by about (h/2) int i dv: largest while the "
                "capacitor alone charges; Gauss-Seidel telescopes it away")


def _coupling_rows(sec, p):
    """The coupling condition h < R_i C_bus and the exchange's decay against the circuit's."""
    ratio, radii = coupling_condition(p, BATTERY_DEFAULTS, H)
    sec.add("coupling: h / (R_i C_bus)", None, ratio, "1",
            note="the Jacobi exchange is stable iff < 1 (capacitor only on the bus); margin x"
                 f"{1.0 / ratio:.1f}")
    for lab, (ex, rho) in radii.items():
        sec.add(f"coupling: Jacobi decay per step vs exact, {lab}", ex, rho, "1",
                note="slowest mode of the exchange against the circuit's own")


# ------------------------------------------------------------------ figures, CSV, prose
def _plot_long_and_states(path, long, cfg, states):
    """a) the long run's battery voltage with points 1-3 marked; b), c) F-x and F-v of
    the last period of each point."""
    fig, ax = plots.figure(3, 1, size=(5.2, 4.0))
    a0 = ax[0][0]
    a0.plot(long["t"], long["v_batt"], lw=0.6, label="battery terminal v_batt")
    a0.plot(long["t"], long["u_oc"], lw=1.2, label="open-circuit U_oc")
    for label, k in state_marks(long):
        a0.plot(long["t"][k], long["u_oc"][k], "o", color="k")
        a0.annotate(label.split()[0], (long["t"][k], long["u_oc"][k]), textcoords="offset points",
                    xytext=(-10, 6))
    t_c = cutoff_time(long)
    if t_c is not None:
        a0.axvline(t_c, color="r", ls=":", label="charge path opens")
    a0.set_xlabel("time [s]")
    a0.set_ylabel("voltage [V]")
    a0.set_title(f"a) battery voltage (Q_nom scaled to {cfg['Q_nom']:g} A.h)")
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
    return plots.save(fig, path)


def _plot_cutoff(path, cuts):
    """Mean |F| per half-cycle and the bus voltage through the cut-off, per dump variant."""
    V_dump = BATTERY_DEFAULTS["V_dump"]
    t_c = cutoff_time(cuts["cut"])
    fig, ax = plots.figure(2, 1, size=(6.0, 4.0))
    for key, lab in (("cut", "dump, setpoint sampled"), ("fixed", f"dump, fixed {V_dump:g} V"),
                     ("nodump", "no dump path")):
        r = cuts[key]
        mids, m = half_cycle_means(r["t"], r["F_mean"], FREQUENCY)
        ax[0][0].plot(mids, m, ".-", label=lab)
        ax[0][1].plot(r["t"], r["v_bus"], lw=0.7, label=f"v_bus, {lab}")
    for a in ax[0]:
        if t_c is not None:
            a.axvline(t_c, color="r", ls=":", label="charge path opens")
        a.set_xlabel("time [s]")
        a.legend(fontsize=7)
    ax[0][0].set_ylabel("mean |F| per half-cycle [N]")
    ax[0][0].set_title("damping through the cut-off")
    ax[0][1].set_ylabel("bus voltage [V]")
    ax[0][1].set_title("bus through the cut-off")
    return plots.save(fig, path)


def _write_columns(path, header, columns):
    write_csv(path, header, ([f"{q:.9g}" if isinstance(q, float) else q for q in row] for row in zip(*columns)))


#: fig19_states.csv: column -> run output
STATE_COLUMNS = {"t_s": "t", "x_m": "x", "v_mps": "v", "F_N": "F_mean", "i_dc_A": "i_dc", "v_bus_V": "v_bus"}
#: fig19_long.csv: the long run's outputs, every LONG_EVERY-th step
LONG_COLUMNS = ("t", "x", "v", "F_mean", "i_dc", "v_bus", "v_batt", "u_oc", "soc", "i_batt", "i_dump", "charge_open")
LONG_EVERY = 5


def _write_csvs(out, states, long):
    """fig19_states.csv (points 1-3, every step) and fig19_long.csv (the long run)."""
    cols = {"state": [], **{key: [] for key in STATE_COLUMNS}}
    for label, (r, _a) in states.items():
        cols["state"] += [label] * len(r["t"])
        for key, src in STATE_COLUMNS.items():
            cols[key] += [float(q) for q in r[src]]
    _write_columns(out / "fig19_states.csv", list(cols), list(cols.values()))
    _write_columns(out / "fig19_long.csv", list(LONG_COLUMNS),
                   [[float(q) for q in long[k][::LONG_EVERY]] for k in LONG_COLUMNS])


def _sci(x):
    """A round number the way the prose writes it: 2e6, 1e9 (``:g`` would give 2e+06)."""
    mantissa, _, exponent = f"{x:g}".partition("e")
    return f"{mantissa}e{int(exponent)}" if exponent else mantissa


def _notes(sec, p):
    """How the points, the slopes and the cut-off runs are read."""
    bd = BATTERY_DEFAULTS
    lag = 1e3 * electrical_slope(p, bus_resistance(bd)) / p["k_c"]
    sec.note("Points 1-3 are separate runs at the nominal capacity, so each is a snapshot at one battery "
             "state, like the paper's; the long run (capacity scaled down so the charge takes seconds, not "
             "hours) is Fig. 19a and passes the same states (marked). The dead-band velocity is the knee of "
             "the F-v curve: a least-squares line over the active zone, |F| = c|v| + m a sgn(v) + f0 (the "
             "acceleration term takes the inertia and the belt's lag), met with the friction level "
             f"T_cu B = {friction_force(p):.1f} N; v_th uses the bus voltage just before conduction.")
    sec.note("The active-zone slope is fitted against the rotor rim speed u = omega_gen/G (the slope of the "
             "electrical damper, which the paper says stays constant) and against the stroke speed. With "
             f"SpEhsa's belt (k_c {_sci(p['k_c'])} N/m) the rotor lags the stroke by about c/k_c = {lag:.1f} ms in the active "
             "zone, so the stroke-speed slope is lower and drifts with the pulse length; with a near-rigid "
             "belt both coincide.")
    sec.note("After the cut-off the dump chopper regulates the bus to the battery's terminal voltage "
             "sampled as the charge path opened, behind R_slope = R_s + R_0: the full battery's own "
             "characteristic, so the damping continues where the battery left it. A fixed setpoint "
             f"(V_dump {bd['V_dump']:g} V) steps the damping by the difference; without a dump path the "
             "capacitor charges up to the emf peak and only friction is left. The cut-off run uses a "
             "capacity scaled to 1/10 so that the BMS sees the voltage rise tens of mV per cycle; the "
             "long run's much stronger scaling crosses the end-of-charge knee within one cycle.")

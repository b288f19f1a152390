"""Fig. 9: the bench matrix of the prototype, and its force loops at 10 mm, 0.5 Hz.

Paper III: sines of 2.5, 5, 7.5 and 10 mm at 0.5, 1, 2, 3 and 4 Hz on loads of 2, 6,
10, 15, 47 and 94 ohm; Fig. 9 shows force-velocity and force-displacement at 10 mm,
0.5 Hz for every load ("short circuit ... maximum force", "open ... minimum force",
"oscillations at the ends", "irregularities ... caused by internal clearance and
friction"). The paper publishes no number of this matrix.

Here every test runs on the FMU with the bench model of the prototype (calibrated
generator, the paper's T_cu, the synthetic prototype's backlash ``bench.BACKLASH``
unless --backlash), in parallel processes.
For each run: peak force, equivalent damping (energy: absorbed energy / int v^2, and
regression: c in F = c v + F_c sign(v) + m a + F0 away from the reversals), mean
electrical power. The regression damping is compared with eq. (5) for every load.
"""

import time

import numpy as np

from fmu_src.sp_ehsa import generator
from harness import bench, options, plots, sweep
from harness.absorber import friction_force
from harness.errors import UserError
from harness.report import FAILED, Section
from harness.tables import write_csv

NAME = "fig9"
TITLE = "Fig. 9: bench matrix (2.5-10 mm x 0.5-4 Hz x 2-94 ohm) and force loops at 10 mm, 0.5 Hz"

AMPLITUDES = (0.0025, 0.005, 0.0075, 0.010)
FREQUENCIES = (0.5, 1.0, 2.0, 3.0, 4.0)
LOADS = (2.0, 6.0, 10.0, 15.0, 47.0, 94.0)
QUICK_AMPLITUDES = (0.005, 0.010)
QUICK_FREQUENCIES = (0.5, 2.0)
LOOP = (0.010, 0.5)
LIMITS = (("short circuit", bench.SHORT_CIRCUIT), ("open circuit", bench.OPEN_CIRCUIT))
TOL_PCT = 3.0        # c fitted vs eq. (5) at 10 mm 0.5 Hz


def add_arguments(parser):
    parser.add_argument("--backlash", type=options.FINITE, default=bench.BACKLASH,
                        help=f"backlash of the simulated prototype [m] (default {bench.BACKLASH:g})")
    parser.add_argument("--cycles", type=options.COUNT, default=None, help="analysed periods per run (default 3, quick 1)")


def run_case(task):
    """One test of the matrix (in a worker process): metrics, eq. (5), and the curves
    when asked. ``task`` = (label, A, f, R, params, cycles, curves)."""
    label, A, f, R, params, cycles, curves = task
    r = bench.run_test("sine", A, f, R, params, cycles=cycles)
    out = dict(r.metrics(), label=label, A=A, f=f, R=R,
               c_eq5=generator.c_eq(params, R, 2.0 * np.pi * f))
    if curves:
        out["curves"] = (r.w("t_mid"), r.res["x_start"][r.win] + 0.5 * r.w("v") * r.h, r.w("v"), r.w("F_mean"))
    return out


def task_name(task):
    """A run's name in messages: its case, amplitude, frequency and load."""
    label, A, f, R = task[:4]
    return f"{label} {A * 1e3:g} mm {f:g} Hz {R:g} ohm"


def run_all(tasks, jobs, label="fig9"):
    """Run the tasks (``harness.sweep``: ``jobs`` spawned processes, 1: in this process;
    a failed run comes back as a ``sweep.Failure``), in task order, with a progress bar."""
    return sweep.run(run_case, tasks, jobs=jobs, label=f"{label} runs", name=task_name)


def matrix(quick):
    if quick:
        return QUICK_AMPLITUDES, QUICK_FREQUENCIES, LOADS
    return AMPLITUDES, FREQUENCIES, LOADS


def run(args, out):
    if not (0.0 <= args.backlash <= 0.01):
        raise UserError(f"--backlash {args.backlash!r} m must be in [0, 0.01]")
    cycles = args.cycles if args.cycles is not None else (1 if args.quick else 3)
    jobs = args.jobs or sweep.default_jobs()
    params = bench.bench_params(backlash=args.backlash)   # calibrates once, here
    amps, freqs, loads = matrix(args.quick)
    tasks = [("matrix", A, f, R, params, cycles, (A, f) == LOOP) for A in amps for f in freqs for R in loads]
    tasks += [(name, LOOP[0], LOOP[1], R, params, cycles, True) for name, R in LIMITS]
    tasks.sort(key=lambda t: -1.0 / t[2])      # longest (lowest frequency) first: better balance
    t0 = time.perf_counter()
    results = run_all(tasks, jobs)
    elapsed = time.perf_counter() - t0
    key = {t[:4]: r for t, r in zip(tasks, results)}
    lost = [r for r in results if sweep.failed(r)]
    results = [r for r in results if not sweep.failed(r)]
    mat = [key[("matrix", A, f, R)] for A in amps for f in freqs for R in loads]
    mat = [r for r in mat if not sweep.failed(r)]

    sec = Section(NAME, TITLE, "python -m harness fig9" + (" --quick" if args.quick else ""),
                  f"bench model: prototype set, K_gen = K_i = {params['K_gen']:.4g} V.s/rad (calibrated, Fig. 13), "
                  f"T_cu {params['T_cu']:g} N.m, backlash {args.backlash * 1e3:g} mm; sine about mid-stroke, "
                  f"{cycles} period(s) analysed after 1; {len(tasks)} runs in {jobs} process(es), {elapsed:.1f} s")
    A, f = LOOP
    loop = {R: key[("matrix", A, f, R)] for R in loads}
    for R in loads:
        r = loop[R]
        if sweep.failed(r):
            sec.add(f"c at {A * 1e3:g} mm {f:g} Hz, {R:g} ohm: fitted vs eq. (5)", None, FAILED, "N.s/m",
                    note=f"run FAILED: {r.reason}")
            continue
        sec.add(f"c at {A * 1e3:g} mm {f:g} Hz, {R:g} ohm: fitted vs eq. (5)", r["c_eq5"], r["c_fit"], "N.s/m",
                tol=TOL_PCT, note=f"paper column: eq. (5) with our parameters; energy-equivalent "
                                  f"{r['c_energy']:.0f} N.s/m (friction included); F_peak {r['F_peak']:.1f} N")
    F_fric = friction_force(params)
    sc = key[("short circuit",) + LOOP + (bench.SHORT_CIRCUIT,)]
    oc = key[("open circuit",) + LOOP + (bench.OPEN_CIRCUIT,)]
    if sweep.failed(sc):
        sec.add("short circuit: c fitted vs eq. (5), R_c -> 0", None, FAILED, "N.s/m", note=f"run FAILED: {sc.reason}")
    else:
        sec.add("short circuit: c fitted vs eq. (5), R_c -> 0", sc["c_eq5"], sc["c_fit"], "N.s/m", tol=TOL_PCT,
                note=f"maximum force {sc['F_peak']:.1f} N (paper: short circuit gives the maximum)")
    if sweep.failed(oc):
        sec.add("open circuit: friction force fitted vs T_cu B", F_fric, FAILED, "N", note=f"run FAILED: {oc.reason}")
    else:
        sec.add("open circuit: friction force fitted vs T_cu B", F_fric, oc["F_fric_fit"], "N", tol=TOL_PCT,
                note=f"c fitted {oc['c_fit']:.2f} N.s/m (eq. (5): 0); peak force {oc['F_peak']:.1f} N = friction "
                     "+ inertia + re-engagement (paper: the minimum force)")
    big = [r for r in mat if r["A"] >= 0.005]
    if big:
        dev = [abs(r["c_fit"] / r["c_eq5"] - 1.0) * 100.0 for r in big]
        worst = big[int(np.argmax(dev))]
        sec.add("worst |c fitted / eq. (5) - 1| over the matrix, A >= 5 mm", None, max(dev), "%",
                note=f"at {worst['A'] * 1e3:g} mm {worst['f']:g} Hz {worst['R']:g} ohm; median "
                     f"{float(np.median(dev)):.2f} %" + (f"; over the {len(big)} runs that finished" if lost else ""))
    small = [r for r in mat if r["A"] < 0.005]
    if small:
        dev2 = [abs(r["c_fit"] / r["c_eq5"] - 1.0) * 100.0 for r in small]
        sec.add("worst |c fitted / eq. (5) - 1|, 2.5 mm", None, max(dev2), "%",
                note="the backlash is a fifth of the stroke there: the lost motion reaches into the "
                     "regression window" if args.backlash > 0 else "")
    sec.add("largest energy audit error (relative)", None,
            max((abs(r["energy_error_rel"]) for r in results), default=FAILED), "1",
            note="E_mech - E_elec - E_loss - dE_stored over the window / E_mech, every run"
            + (f" that finished ({len(lost)} FAILED)" if lost else ""))
    r = key[("matrix", 0.010, freqs[-1], 2.0)]
    sec.add("mean electrical power, 10 mm 4 Hz 2 ohm" if not args.quick else "mean electrical power, 10 mm 2 Hz 2 ohm",
            None, FAILED if sweep.failed(r) else r["P_elec_mean"], "W", note=f"run FAILED: {r.reason}" if sweep.failed(r) else "")

    # --- CSV of the matrix
    write_csv(out / "fig9_matrix.csv",
              ["case", "amplitude_m", "frequency_Hz", "R_load_ohm", "F_peak_N", "c_energy_Nspm", "c_fit_Nspm",
               "c_eq5_Nspm", "F_fric_fit_N", "P_elec_mean_W", "P_elec_peak_W", "P_mech_mean_W", "energy_error_rel"],
              ([r["label"], r["A"], r["f"], f"{r['R']:g}"]
               + [f"{r[k]:.6g}" for k in ("F_peak", "c_energy", "c_fit", "c_eq5", "F_fric_fit", "P_elec_mean",
                                          "P_elec_peak", "P_mech_mean", "energy_error_rel")]
               for r in mat + [r for r in (sc, oc) if not sweep.failed(r)]))
    write_csv(out / "fig9_loops.csv", ["R_load_ohm", "t_s", "x_m", "v_mps", "F_N"],
              ([f"{r['R']:g}"] + [f"{q:.7g}" for q in row]
               for r in [loop[R] for R in loads] + [sc, oc] if not sweep.failed(r) for row in zip(*r["curves"])))

    # --- Fig. 9 a-b
    fig, ax = plots.figure(2, 1, size=(6.0, 4.4))
    series = [("short circuit", sc)] + [(f"{R:g} ohm", loop[R]) for R in loads] + [("open circuit", oc)]
    for name, r in series:
        if sweep.failed(r):
            continue
        t, x, v, F = r["curves"]
        ax[0][0].plot(v, F, lw=0.9, label=name)
        ax[0][1].plot((x - bench.OFFSET) * 1e3, F, lw=0.9, label=name)
    ax[0][0].set_xlabel("velocity [m/s]")
    ax[0][0].set_ylabel("force [N]")
    ax[0][0].set_title(f"a) force-velocity, {A * 1e3:g} mm {f:g} Hz")
    ax[0][1].set_xlabel("displacement [mm]")
    ax[0][1].set_ylabel("force [N]")
    ax[0][1].set_title("b) force-displacement")
    if any(not sweep.failed(r) for _, r in series):
        ax[0][1].legend(fontsize=7, loc="upper left")
    sec.figures.append(plots.save(fig, out / "fig9.png"))

    fig, ax = plots.figure(2, 1, size=(5.5, 4.0))
    Rs = np.geomspace(1.0, 100.0, 100)
    ax[0][0].loglog(Rs, [generator.c_eq(params, R) for R in Rs], "k-", lw=1, label="eq. (5)")
    for Aa in amps:
        rr = [r for r in mat if r["A"] == Aa]
        rr = [r for r in rr if r["c_fit"] > 0]        # (a negative fit cannot show on a log axis)
        ax[0][0].loglog([r["R"] for r in rr], [r["c_fit"] for r in rr], "o", ms=3, alpha=0.6,
                        label=f"fitted, {Aa * 1e3:g} mm")
    hidden = [r for r in mat if not r["c_fit"] > 0]
    if hidden:
        ax[0][0].text(0.02, 0.02, f"{len(hidden)} runs with a fit <= 0 not shown (backlash, see notes)",
                      transform=ax[0][0].transAxes, fontsize=7)
    ax[0][0].set_xlabel("load [ohm]")
    ax[0][0].set_ylabel("damping [N.s/m]")
    ax[0][0].set_title("a) regression damping vs eq. (5), every run")
    ax[0][0].legend(fontsize=7)
    for Aa in amps:
        rr = [r for r in mat if r["A"] == Aa and r["R"] == 10.0]
        ax[0][1].plot([r["f"] for r in rr], [r["F_peak"] for r in rr], "o-", label=f"{Aa * 1e3:g} mm")
    ax[0][1].set_xlabel("frequency [Hz]")
    ax[0][1].set_ylabel("peak force [N]")
    ax[0][1].set_title("b) peak force, 10 ohm")
    ax[0][1].legend(fontsize=7)
    sec.figures.append(plots.save(fig, out / "fig9_damping.png"))

    if args.backlash > 0:
        sec.note(f"With the {args.backlash * 1e3:g} mm backlash, the regression damping is meaningful only "
                 "where the lost motion and the re-engagement impact stay out of the |v| > 0.6 v_peak window: "
                 "at 10 mm 0.5 Hz (the Fig. 9 condition, rows above) it matches eq. (5); at 3-4 Hz, at 2.5 mm, "
                 "or at 47-94 ohm (little electrical damping) the re-engagement impacts ring through the belt "
                 "mode (about 140 Hz, damping ratio 0.1) into the window and the fit is no longer a damping. "
                 "Run with --backlash 0 for the paper's model, where the fit follows eq. (5) across the matrix "
                 "(docs/bench.md).")
    sec.note("The prototype's measurements are not published: every curve is the FMU's. Equivalent "
             "damping: `c_fit` separates the Coulomb friction (27 N at the stroke) from the viscous "
             "part by a least-squares fit away from the reversals; `c_energy` (in the CSV) is the damping "
             "of a linear damper absorbing the same energy, which friction dominates at the high loads. "
             "Matrix in fig9_matrix.csv, loops in fig9_loops.csv.")
    return sec

"""Fig. 13: electrical power of the prototype, sine 5 mm at 1 Hz and 10 mm at 2 Hz.

Paper IV: "the power obtained is 0.4 W for a signal of displacement of amplitude 5 mm
and 1 Hz, whereas ... up to 2.5 W for ... 10 mm and 2 Hz". These two numbers are the
calibration targets of the prototype generator (``harness.calibration``: K_gen = K_i
fitted, R_i fixed, 10 ohm assumed, both read as peaks of the power traces). This
scenario shows the two power traces of the calibrated model (no backlash, the paper's
model) and of the synthetic prototype (with backlash), their mean and peak beside the
paper's numbers, the calibration's result, and the check of every hypothesis that
might reconcile the paper's ratio 2.5 / 0.4 = 6.25 with the model's 16.
"""

import argparse

from harness import bench, calibration, options, plots
from harness.report import Section
from harness.tables import write_csv

NAME = "fig13"
TITLE = "Fig. 13: prototype power, sine 5 mm 1 Hz and 10 mm 2 Hz, and the generator calibration"


def _reading(text):
    """A key of ``calibration.READINGS``; spaces do not matter ("mean-a,peak-b")."""
    keys = {k.replace(" ", ""): k for k in calibration.READINGS}
    key = keys.get(text.replace(" ", ""))
    if key is None:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not one of: {', '.join(repr(k.replace(' ', '')) for k in sorted(calibration.READINGS))}")
    return key


def add_arguments(parser):
    parser.add_argument("--reading", type=_reading, default=calibration.READING,
                        help="how the paper's 0.4 W / 2.5 W are read: peak (default: both peaks), mean, "
                             "mean-a,peak-b or peak-a,mean-b (test a = 5 mm 1 Hz, b = 10 mm 2 Hz)")
    parser.add_argument("--load", type=options.POSITIVE, default=calibration.R_LOAD,
                        help="load resistance assumed for Fig. 13 [ohm] (default 10)")


def run(args, out):
    cal = calibration.calibrate(args.reading, args.load)
    gen = cal.generator
    sec = Section(NAME, TITLE, f"python -m harness fig13 --reading {args.reading!r} --load {args.load:g}",
                  f"bench model: prototype set with K_gen = K_i = {cal.K:.4g} V.s/rad (fitted), R_i "
                  f"{gen['R_i']:g} ohm (fixed), T_cu {bench.T_CU_PAPER:g} N.m; {args.load:g} ohm (assumed); sine about "
                  "mid-stroke, 3 periods after 1")
    sec.add("K_gen = K_i fitted to Fig. 13", None, cal.K, "V.s/rad",
            note=f"start (datasheet class, params.PROTOTYPE) {cal.K_start:.4g}; {cal.iterations} iterations, "
                 "2 FMU runs each; log least squares on the two powers")
    runs = {}
    keys = calibration.READINGS[args.reading]
    for (lab, A, f, P), key, mod in zip(calibration.TARGETS, keys, cal.model):
        r0 = bench.run_test("sine", A, f, args.load, bench.bench_params(backlash=0.0, generator=gen))
        r1 = bench.run_test("sine", A, f, args.load, bench.bench_params(backlash=bench.BACKLASH, generator=gen))
        m0, m1 = r0.metrics(), r1.metrics()
        runs[lab] = (A, f, r0, r1)
        stat = "peak" if key == "P_elec_peak" else "mean"
        sec.add(f"Fig. 13{lab} {A * 1e3:g} mm {f:g} Hz: {stat} power (calibrated)", P, m0[key], "W",
                note="calibration target; the two targets cannot both be met (ratio 16 vs 6.25)")
        other = "P_elec_mean" if stat == "peak" else "P_elec_peak"
        sec.add(f"  {'mean' if stat == 'peak' else 'peak'} power, model", None, m0[other], "W")
        sec.add(f"  peak power with {bench.BACKLASH * 1e3:g} mm backlash", None, m1["P_elec_peak"], "W",
                note=f"mean {m1['P_elec_mean']:.3g} W (synthetic prototype)")
        sec.add(f"  mechanical power (mean), model", None, m0["P_mech_mean"], "W",
                note=f"efficiency P_elec/P_mech {m0['P_elec_mean'] / m0['P_mech_mean']:.2f}")
    sec.add("power ratio (b)/(a)", cal.paper_ratio, cal.model_ratio, "1",
            note="(A f)^2 = 16 for any linear generator on a fixed resistor under an imposed stroke")
    J, s = calibration.identifiability(gen, args.load, args.reading)
    sec.add("identifiability: 2nd / 1st singular value, d(ln P)/d(ln K, ln R_i)", None, s[1] / s[0], "1",
            note="~0: R_i cannot be fitted from the two powers (only K^2 R/(R+R_i)^2 enters)")
    hyps = calibration.hypotheses(cal)
    for name, rp, rm, comment in hyps:
        sec.add(f"hypothesis: {name}", cal.paper_ratio, rp if args.reading != "mean" else rm, "1",
                note=f"ratio of means {rm:.3g}; {comment}")

    fig, ax = plots.figure(2, 1, size=(6.0, 3.8))
    for j, lab in enumerate(("a", "b")):
        A, f, r0, r1 = runs[lab]
        t = r0.w("t")
        ax[0][j].plot(t, r1.w("P_elec"), label=f"with {bench.BACKLASH * 1e3:g} mm backlash (\"experiment\")")
        ax[0][j].plot(t, r0.w("P_elec"), "--", label="calibrated model")
        P = calibration.TARGETS[j][3]
        ax[0][j].axhline(P, color="r", lw=0.8, label=f"paper {P:g} W")
        ax[0][j].set_xlabel("time [s]")
        ax[0][j].set_ylabel("electrical power [W]")
        ax[0][j].set_title(f"{lab}) {A * 1e3:g} mm, {f:g} Hz, {args.load:g} ohm")
        ax[0][j].legend(fontsize=7)
    sec.figures.append(plots.save(fig, out / "fig13.png"))
    write_csv(out / "fig13_curves.csv", ["test", "t_s", "x_m", "P_model_W", "P_backlash_W", "u_model_V"],
              ([lab] + [f"{q:.7g}" for q in row] for lab, (A, f, r0, r1) in runs.items()
               for row in zip(r0.w("t"), r0.w("x"), r0.w("P_elec"), r1.w("P_elec"), r0.w("u_gen"))))
    sec.note(cal.summary().replace("\n", "; "))
    hy = {name: (rp, rm) for name, rp, rm, _ in hyps}
    pm = [m["P_mech_mean"] for m in cal.metrics]
    lo, hi = (100.0 * (r - 1.0) for r in cal.ratios)
    sec.note("Why the two numbers cannot both hold in the model: under an imposed stroke the generator "
             "turns at G v(t) whatever its constants, so on a fixed resistor P = R (K G v)^2/(R + R_i)^2 "
             f"and the ratio of test (b) to test (a) is 4^2 = 16 for every K, R_i, friction and gear "
             f"efficiency (FMU: {cal.model_ratio:.2f}). Friction changes the force, not P_elec; even "
             f"L_i = 1 H only brings the ratio to {hy[[k for k in hy if k.startswith('inductance')][0]][0]:.1f}; "
             f"a {bench.BACKLASH * 1e3:g} mm backlash raises the mean ratio (a 2 mm one lowers the peak ratio to "
             f"{hy['backlash 2 mm'][0]:.1f} through the rotor's re-engagement overshoot, while cutting the mean "
             "power); reading one number as a peak and the other as a mean gives 8 or 32; only the "
             f"mechanical power F.v, whose friction part grows like A f, has a ratio near 6.25 "
             f"({pm[1] / pm[0]:.2f}), but its level in (a), {pm[0]:.2f} W, is above 0.4 W. The calibration "
             f"therefore fits the single identifiable gain in the least-squares sense: (a) {lo:+.0f} %, "
             f"(b) {hi:+.0f} %. Different loads in the two tests, or an actuator that did not reach 10 mm at "
             "2 Hz, would reconcile them; the paper says neither.")
    return sec

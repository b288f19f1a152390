"""Fig. 10: Coulomb friction identified by SQP on a quasi-static triangular record.

Paper IV: triangular stroke of 10 mm amplitude at 0.03 Hz on 10 ohm; "a SQP local
optimization algorithm is applied to reduce the error of the simulated force with
respect to the experimental one", T_cu = 0.0327 N.m; then the viscous coefficient is
estimated on dynamic triangles (0.5, 2, 4 Hz), found without influence and dropped.

Here: the procedure of ``harness.experiments.identification`` (SQP on T_cu over the
samples away from the reversals, then on f_vi over the dynamic records) on any record
in the format of ``harness.bench_record``; this module runs it, tabulates and plots.
The shipped records are SYNTHETIC (data/bench/, made by the model with known T_cu,
backlash and noise): recovering their T_cu tests the procedure, not the model.
"""

from pathlib import Path

import numpy as np

from harness import options, plots
from harness.experiments.identification import (DATA, DYNAMIC, PRIMARY, QUASI_STATIC, identify_coulomb,  # noqa: F401
                                                identify_viscous, records, truth)
from harness.report import Section
from harness.rig import T_CU_PAPER
from harness.signals import nrmsd
from harness.tables import write_csv

NAME = "fig10"
TITLE = "Fig. 10: Coulomb friction by SQP on a quasi-static triangular record (10 mm, 0.03 Hz, 10 ohm)"

TOL_PCT = 3.0         # recovery tolerance on the synthetic records (docs/bench.md)


def add_arguments(parser):
    parser.add_argument("--record", type=Path, action="append", default=None,
                        help="quasi-static bench record (CSV, docs/bench.md); repeatable "
                             "(default: the synthetic records in data/bench)")
    parser.add_argument("--dynamic-record", type=Path, action="append", default=None,
                        help="dynamic record for the viscous term; repeatable (default: the "
                             "synthetic Fig. 11 records)")
    parser.add_argument("--no-viscous", action="store_true", help="skip the f_vi stage")
    parser.add_argument("--cutoff", type=options.POSITIVE, default=None,
                        help="low-pass of the displacement driving the model [Hz] (default 20 x test frequency)")
    parser.add_argument("--no-mask", action="store_true",
                        help="fit on every sample, reversals included")


def _shade(axis, t, excluded):
    """Grey bands over the samples left out of the objective."""
    idx = np.flatnonzero(np.diff(np.r_[0, excluded.astype(int), 0]))
    for a, b in zip(idx[::2], idx[1::2]):
        axis.axvspan(t[a], t[b - 1], color="0.85", lw=0, zorder=0)


def _plot(rec, prob, fit, path):
    s0 = prob.sims(0.0)[0]["F_end"]
    s1 = prob.sims(fit.value)[0]["F_end"]
    m = prob.masks[0]
    fig, ax = plots.figure(3, 1, size=(5.0, 3.8))
    a, b, c = ax[0]
    a.plot(rec.t, (rec.x - rec.x.mean()) * 1e3, lw=0.8)
    a.set_xlabel("time [s]")
    a.set_ylabel("displacement [mm]")
    a.set_title("a) stroke (record)")
    for axis, sim, lab in ((b, s0, "b) without friction"),
                           (c, s1, f"c) with T_cu = {fit.value:.4g} N.m (grey: not in the objective)")):
        axis.plot(rec.t, rec.F, ".", ms=1.5, color="0.5", label="record" + (" (synthetic)" if rec.synthetic else ""))
        axis.plot(rec.t, sim, lw=1.0, label="model")
        _shade(axis, rec.t, ~m)
        axis.set_xlabel("time [s]")
        axis.set_ylabel("force [N]")
        axis.set_title(lab)
        axis.legend(loc="lower right", fontsize=8)
    return plots.save(fig, path)


def run(args, out):
    recs = records(args.record, QUASI_STATIC)
    mask = not args.no_mask
    sec = Section(NAME, TITLE, "python -m harness fig10" + ("" if args.record is None else " --record ..."),
                  "fit model: prototype set, generator calibrated to Fig. 13 (harness.calibration), "
                  "no backlash, f_vi 0; SLSQP on T_cu >= 0, masked objective"
                  + ("" if mask else " off") + "; records stepped at their own samples")
    primary = None
    fits = []
    for rec in recs:
        fit, prob = identify_coulomb(rec, args.cutoff, mask)
        fit_nm, _ = identify_coulomb(rec, args.cutoff, not mask)
        t_true = truth(rec)
        n0 = nrmsd(prob.sims(0.0)[0]["F_end"], rec.F)
        n1 = nrmsd(prob.sims(fit.value)[0]["F_end"], rec.F)
        fits.append((rec, fit, fit_nm, prob, t_true, n0, n1))
        if primary is None or rec.name == PRIMARY:
            primary = fits[-1]
    for rec, fit, fit_nm, prob, t_true, n0, n1 in fits:
        is_paper = rec.name == PRIMARY or (t_true is None and rec is primary[0])
        err = None if t_true is None else 100.0 * (fit.value - t_true) / t_true
        note = (f"{rec.name}; {fit.evals} FMU runs, {fit.seconds:.1f} s; initial guess (affine) "
                f"{fit.init:.4g}; ")
        note += ("SYNTHETIC record, truth " + f"{t_true:g} N.m, error {err:+.2f} %" if t_true is not None
                 else "measured record")
        if is_paper:
            sec.add("T_cu identified", T_CU_PAPER, fit.value, "N.m", tol=TOL_PCT if t_true == T_CU_PAPER else None,
                    note=note + ("; tolerance = recovery of the synthetic truth, which is the paper's value"
                                 if t_true == T_CU_PAPER else ""))
        else:
            sec.add(f"T_cu identified (truth {t_true:g})" if t_true is not None else f"T_cu identified, {rec.name}",
                    None, fit.value, "N.m", note=note)
        if err is not None:
            sec.add(f"  recovery error, truth {t_true:g} N.m", None, err, "%",
                    note=f"stated tolerance {TOL_PCT:g} % (|error| <= {TOL_PCT:g}: "
                         f"{'ok' if abs(err) <= TOL_PCT else 'OUT'})")
        sec.add(f"  T_cu, {'unmasked' if mask else 'masked'} objective", None, fit_nm.value, "N.m",
                note="all samples: the backlash gaps (zero force) pull it down" if mask else "")
        sec.add("  force NRMSD without / with friction", None, n1, "%",
                note=f"without friction {n0:.1f} %; RMS error / (max - min) of the record's force, all samples")

    rec, fit, _, prob, _, _, _ = primary
    sec.figures.append(_plot(rec, prob, fit, out / "fig10.png"))
    s0 = prob.sims(0.0)[0]["F_end"]
    s1 = prob.sims(fit.value)[0]["F_end"]
    write_csv(out / "fig10_curves.csv",
              ["t_s", "x_m", "F_record_N", "F_model_no_friction_N", "F_model_fitted_N", "in_objective"],
              ([f"{q:.7g}" for q in row] for row in zip(rec.t, rec.x, rec.F, s0, s1, prob.masks[0].astype(int))))

    if not args.no_viscous:
        drecs = records(args.dynamic_record, DYNAMIC)
        vfit, vprob = identify_viscous(drecs, fit.value, args.cutoff, mask)
        n_with = [nrmsd(s["F_end"], r.F) for s, r in zip(vprob.sims(vfit.value), drecs)]
        n_without = [nrmsd(s["F_end"], r.F) for s, r in zip(vprob.sims(0.0), drecs)]
        sec.add("f_vi identified (dynamic records)", None, vfit.value, "N.m.s/rad",
                note=f"paper: no representative influence, dropped; {vfit.evals} FMU runs, "
                     f"{vfit.seconds:.1f} s; truth {truth(drecs[0], 'f_vi')}" if drecs[0].synthetic else
                     f"paper: dropped; {vfit.evals} FMU runs")
        sec.add("  force NRMSD change with f_vi", None, float(np.mean(n_with) - np.mean(n_without)), "%-points",
                note="mean over the dynamic records: " + ", ".join(
                    f"{r.number('frequency_Hz', 0):g} Hz {a:.2f}->{b:.2f} %"
                    for r, a, b in zip(drecs, n_without, n_with)))
    sec.note("Procedure: the fit model (prototype set, calibrated generator, no backlash) is driven by "
             "the record's displacement low-passed at 20 x the test frequency and stepped at the "
             "record's samples; the force is affine in T_cu at quasi-static speed, so two FMU runs give "
             "the initial guess and SLSQP converges in a few more. The objective (mean squared force "
             "error) skips 5 % of the half period before and 15 % after each reversal, and the start: "
             "there the force is the backlash's lost motion and re-engagement, which the paper's model "
             "has not. The unmasked fit is shown beside it.")
    syn = [r for r in recs if r.synthetic]
    if syn:
        backlash = float(syn[0].meta.get("truth_backlash", "nan"))
        truths = sorted({r.number("truth_T_cu") for r in syn})
        sec.note("The shipped records are SYNTHETIC (data/bench/SYNTHETIC_*.csv): the SpEhsa FMU with "
                 f"known friction ({', '.join(f'{t:g}' for t in truths)} N.m), {backlash * 1e3:g} mm backlash and seeded "
                 "sensor noise. "
                 "Recovering their T_cu verifies the identification procedure; it says nothing about "
                 "the real prototype. A user's own record goes in with --record (format: docs/bench.md).")
    return sec

"""Fig. 11: model against bench records, triangular stroke 10 mm at 0.5, 2 and 4 Hz.

Paper IV: after the friction fit, force and voltage of the model against the prototype
for triangles of 10 mm amplitude ("20 mm travel") at 0.5, 2, 4 Hz: NRMSD of the force
4.52, 8.27, 14.5 % and of the voltage 5.12, 6.12, 6.24 %; the backlash shows in the
voltage.

Here the records are SYNTHETIC (data/bench/SYNTHETIC_fig11_*.csv): the bench model
with the paper's T_cu, the synthetic prototype's backlash and seeded sensor noise stand in for the
prototype. The prediction is the paper's kind of model: the same FMU without backlash,
with the T_cu identified by the Fig. 10 procedure on the quasi-static record and f_vi
dropped, driven by each record's low-passed displacement. NRMSD = RMS(model - record)
/ (max - min of the record) x 100, over every sample of the record. Since the records
come from the model itself, the deviations measure only what the unmodelled backlash
and the sensor noise do to the comparison -- not the model's validity; the row
"noise floor" is the model *with* the record's backlash, whose deviation is the noise.
"""

from pathlib import Path


from harness import options, plots
from harness.bench import bench_params
from harness.bench_record import read_record
from harness.experiments import identification
from harness.experiments.replay import simulate_record, test_frequency
from harness.report import Section
from harness.signals import nrmsd
from harness.tables import write_csv

NAME = "fig11"
TITLE = "Fig. 11: model vs record, triangular 10 mm at 0.5 / 2 / 4 Hz: NRMSD of force and voltage"

PAPER = {0.5: (4.52, 5.12), 2.0: (8.27, 6.12), 4.0: (14.5, 6.24)}


def add_arguments(parser):
    parser.add_argument("--record", type=Path, action="append", default=None,
                        help="dynamic bench record (CSV, docs/bench.md); repeatable "
                             "(default: the synthetic 0.5, 2, 4 Hz records in data/bench)")
    parser.add_argument("--T-cu", dest="T_cu", type=options.NON_NEGATIVE, default=None,
                        help="Coulomb friction of the model [N.m] (default: identified on the "
                             "Fig. 10 quasi-static record)")
    parser.add_argument("--cutoff", type=options.POSITIVE, default=None,
                        help="low-pass of the displacement driving the model [Hz] (default 20 x test frequency)")


def identified_T_cu():
    """T_cu by the Fig. 10 procedure on the shipped quasi-static record (the paper's value is the truth)."""
    return identification.primary_T_cu()


def compare(rec, T_cu, cutoff=None, backlash=0.0):
    """Model (bench model, given T_cu and backlash) driven by the record: returns
    (sim dict, force NRMSD %, voltage NRMSD %)."""
    p = bench_params(T_cu=T_cu, backlash=backlash, f_vi=0.0)
    s = simulate_record(rec, p, cutoff)
    return s, nrmsd(s["F_end"], rec.F), nrmsd(s["u_gen"], rec.u)


def run(args, out):
    paths = args.record or [identification.DATA / n for n in identification.DYNAMIC]
    recs = [read_record(p) for p in paths]
    T_cu = identified_T_cu() if args.T_cu is None else args.T_cu
    sec = Section(NAME, TITLE, "python -m harness fig11" + ("" if args.record is None else " --record ..."),
                  f"prediction: prototype set, generator calibrated to Fig. 13, T_cu {T_cu:.4g} N.m "
                  f"({'identified, Fig. 10 procedure' if args.T_cu is None else 'given'}), f_vi 0, no backlash; "
                  "driven by each record's displacement low-passed at 20 x its frequency")
    fig, ax = plots.figure(len(recs), 2, size=(4.6, 3.2))
    rows = []
    for j, rec in enumerate(recs):
        f = test_frequency(rec)
        s, nF, nU = compare(rec, T_cu, args.cutoff)
        pF, pU = PAPER.get(round(f, 3), (None, None))
        tag = f"{f:g} Hz"
        syn = rec.synthetic
        sec.add(f"force NRMSD, {tag}", pF, nF, "%",
                note=("synthetic record: backlash + noise vs model without backlash" if syn else rec.name))
        sec.add(f"voltage NRMSD, {tag}", pU, nU, "%", note="RMS error / (max - min) of the record")
        bl = rec.number("truth_backlash") if syn else None
        if bl:
            tc = rec.number("truth_T_cu", T_cu)
            s_bl, nFb, nUb = compare(rec, tc, args.cutoff, backlash=bl)
            sec.add(f"  noise floor (model with the record's {bl * 1e3:g} mm backlash), {tag}", None, nFb, "%",
                    note=f"force; voltage {nUb:.2f} %: the residual is the sensor noise and the "
                         "low-passed displacement")
        rows.append((rec, s))
        # one period from the middle of the record
        T = 1.0 / f
        t_mid = 0.5 * (rec.t[0] + rec.t[-1])
        win = (rec.t >= t_mid - 0.5 * T) & (rec.t <= t_mid + 0.5 * T)
        lab = "record (synthetic)" if syn else "record"
        aF, aU = ax[0][j], ax[1][j]
        aF.plot(rec.t[win], rec.F[win], ".", ms=1.5, color="0.5", label=lab)
        aF.plot(rec.t[win], s["F_end"][win], lw=1.0, label="model")
        aF.set_title(f"{'abc'[j] if j < 3 else j}) {f:g} Hz: force (NRMSD {nF:.2f} %)")
        aF.set_xlabel("time [s]")
        aF.set_ylabel("force [N]")
        aF.legend(fontsize=7, loc="lower right")
        aU.plot(rec.t[win], rec.u[win], ".", ms=1.5, color="0.5", label=lab)
        aU.plot(rec.t[win], s["u_gen"][win], lw=1.0, label="model")
        aU.set_title(f"{f:g} Hz: voltage (NRMSD {nU:.2f} %)")
        aU.set_xlabel("time [s]")
        aU.set_ylabel("voltage [V]")
    sec.figures.append(plots.save(fig, out / "fig11.png"))
    write_csv(out / "fig11_curves.csv", ["record", "t_s", "x_m", "F_record_N", "F_model_N", "u_record_V", "u_model_V"],
              ([rec.name] + [f"{q:.7g}" for q in (rec.t[k], rec.x[k], rec.F[k], s["F_end"][k], rec.u[k], s["u_gen"][k])]
               for rec, s in rows for k in range(len(rec))))
    syn = [r for r in recs if r.synthetic]
    if syn:
        m = syn[0].meta
        sec.note(f"The records are SYNTHETIC: the same FMU with {float(m.get('truth_backlash', 'nan')) * 1e3:g} mm "
                 f"backlash, T_cu {m.get('truth_T_cu', '?')} N.m and seeded noise (force {m.get('noise_F_N', '?')} N, "
                 f"voltage {m.get('noise_u_V', '?')} V, displacement {m.get('noise_x_m', '?')} m, 1 sigma). "
                 "The model without backlash "
                 "is the paper's kind of prediction, so the NRMSDs here are what the backlash and the noise "
                 "alone cost; the paper's larger force errors at 2 and 4 Hz presumably come from effects of the real "
                 "prototype that neither the synthetic record nor the model has (compliances, actuator "
                 "dynamics, friction beyond Coulomb). They are not a validation of the model.")
    return sec

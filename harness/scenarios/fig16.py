"""Fig. 16: mechanical power into the SP-EHSA against the electrical power out, and the
average efficiency (paper: 61.08 %).

Definition: the efficiency of a run is eta = E_elec / E_mech over its measurement
window, where E_mech = integral of F v dt is the mechanical energy the absorber takes
from the vehicle (its belt, gears, friction, generator copper, belt damping and end
stops included) and E_elec the energy delivered to the load resistors; it equals the
ratio of mean powers. The paper obtains its average "from the simulations performed
previously" without saying how it averages; here the average is the arithmetic mean
of eta over the paper's simulations: the 15 Table I cells it reports (one seed each)
and the three Table II bump crossings (point contact, 1 s window). The energy-weighted
ratio (sum E_elec / sum E_mech) is given too.

The figure is the paper's example "for a sinusoidal type of motion": SpEhsa alone
(Section V parameters, R_c 6.80/3.01 ohm) driven by a 10 mm, 2 Hz sine about mid-stroke
(assumed: the paper gives neither; the amplitude and frequency of Fig. 13b), plus a
stretch of the class B, 60 km/h road.
"""


import math

import numpy as np

from fmu_src.sp_ehsa.params import DEFAULTS as SPEHSA_DEFAULTS
from harness import options, plots, sweep, system
from harness.absorber import friction_force
from harness.drive import drive
from harness.experiments import bump, road
from harness.motion import OFFSET, Sine
from harness.report import FAILED, Section
from harness.tables import write_csv

NAME = "fig16"
TITLE = "Fig. 16: mechanical power in vs electrical power out; average efficiency (paper 61.08 %)"

PAPER_EFFICIENCY = 61.08
SINE = (0.010, 2.0, OFFSET)   # amplitude [m], frequency [Hz] (assumed), offset: mid-stroke
DURATION = 20.0              # s per Table I cell
QUICK_DURATION = 5.0


def add_arguments(parser):
    parser.add_argument("--duration", type=options.real(0.0, 3600.0, lo_open=True), default=None,
                        help=f"measurement time per Table I cell [s] (default {DURATION:g}; quick {QUICK_DURATION:g})")


def _task(task):
    if task["kind"] == "road":
        return road.run_cell(task)
    return bump.bump_run(task)


def run(args, out):
    duration = args.duration if args.duration is not None else (QUICK_DURATION if args.quick else DURATION)
    tasks = [{"kind": "road", "road_class": road.CLASSES.index(c) + 1, "speed": v, "seed": 1,
              "duration": duration, "label": f"{c} {v:g} km/h"} for c, v, p in road.cells() if p is not None]
    tasks += [{"kind": "bump", "speed": v, "label": f"bump {v:g} km/h"} for v in bump.SPEEDS]
    tasks.append({"kind": "road", "road_class": 2, "speed": 60.0, "seed": 1, "duration": 3.0, "record": True,
                  "label": "B 60 km/h (plotted)"})
    res = sweep.run(_task, tasks, jobs=getattr(args, "jobs", None), label="efficiency runs")
    etas, e_el, e_me = [], 0.0, 0.0
    per = []
    lost = []
    for t, r in zip(tasks[:-1], res[:-1]):
        if sweep.failed(r):
            lost.append((t["label"], r.reason))
            continue
        if t["kind"] == "road":
            el, me = r["P_mean"] * r["duration"], r["P_mech"] * r["duration"]
        else:
            el, me = r["E_window"], r["E_mech_window"]
        etas.append(el / me)
        e_el += el
        e_me += me
        per.append((t["label"], el, me, el / me))
    amp, freq, off = SINE
    t_end = 5.0 / freq
    d = drive(Sine(amp, freq, off), t_end, system.STEP, outputs=("P_mech", "P_elec", "E_mech", "E_elec"),
              name="fig16")
    keep = d["t"] > 1.0 / freq   # whole periods after the first
    k0 = int(np.argmax(keep)) - 1
    eta_sine = (d["E_elec"][-1] - d["E_elec"][k0]) / (d["E_mech"][-1] - d["E_mech"][k0])

    sec = Section(NAME, TITLE, "python -m harness fig16" + (" --quick" if args.quick else ""),
                  f"15 Table I cells of the paper (seed 1, {duration:g} s each) + 3 Table II crossings; "
                  f"sine {amp * 1e3:g} mm at {freq:g} Hz on SpEhsa alone; step {system.STEP * 1e3:g} ms")
    sec.add("average efficiency (mean of E_elec/E_mech over the paper's runs)", PAPER_EFFICIENCY,
            100.0 * float(np.mean(etas)) if etas else FAILED, "%", note=f"{len(etas)} runs: 15 Table I cells + 3 bumps"
            + (f"; {len(lost)} FAILED, left out: " + ", ".join(lab for lab, _ in lost) if lost else ""))
    sec.add("energy-weighted efficiency (sum E_elec / sum E_mech)", PAPER_EFFICIENCY,
            100.0 * e_el / e_me if etas else FAILED, "%")
    sec.add("efficiency range over the runs", None,
            f"{100 * min(etas):.1f}..{100 * max(etas):.1f}" if etas else FAILED, "%")
    sec.add(f"efficiency, sine {amp * 1e3:g} mm {freq:g} Hz", None, 100.0 * eta_sine, "%",
            note="SpEhsa alone, whole periods")
    for label, el, me, eta in per:
        sec.add(f"efficiency {label}", None, 100.0 * eta, "%")
    for label, reason in lost:
        sec.add(f"efficiency {label}", None, FAILED, "%", note=f"run FAILED: {reason}")
    sp = SPEHSA_DEFAULTS
    etas = (sp["eta_pp"], sp["eta_ec"], sp["eta_mul"])
    kept = ", ".join(f"{100 * R / (R + sp['R_i']):.1f} % at {R:.2f} ohm" for R in (sp["R_comp"], sp["R_ext"]))
    sec.note(f"Where the losses go: the gear train passes {' x '.join(f'{e:g}' for e in etas)} = "
             f"{100 * math.prod(etas):.0f} % of the power that drives "
             f"the generator; the generator keeps R/(R + R_i) of the rest ({kept}); the Coulomb friction "
             f"(T_cu {sp['T_cu']:g} N.m on the generator shaft, {friction_force(sp):.0f} N at "
             "the stroke) takes a "
             "share that shrinks as the stroke speed grows, so the efficiency rises with roughness and speed; "
             "the end stops (in E_mech, not in E_elec) lower it on rough roads and over the bump.")
    # figure: sine and road stretch
    fig, ax = plots.figure(2, 1, size=(6.0, 3.6))
    ax[0][0].plot(d["t"], d["P_mech"], label="mechanical in (F v)")
    ax[0][0].plot(d["t"], d["P_elec"], label="electrical out")
    ax[0][0].set_xlabel("time [s]")
    ax[0][0].set_ylabel("power [W]")
    ax[0][0].set_title(f"sine {amp * 1e3:g} mm, {freq:g} Hz: efficiency {100 * eta_sine:.1f} %")
    ax[0][0].legend(fontsize=8)
    if not sweep.failed(res[-1]):
        s = res[-1]["series"]
        ax[0][1].plot(s["t"], s["absorber.P_mech"], label="mechanical in (F v)")
        ax[0][1].plot(s["t"], s["absorber.P_elec"], label="electrical out")
    ax[0][1].set_xlabel("time [s]")
    ax[0][1].set_title("class B road, 60 km/h" + (" (run FAILED)" if sweep.failed(res[-1]) else ""))
    if not sweep.failed(res[-1]):
        ax[0][1].legend(fontsize=8)
    sec.figures.append(plots.save(fig, out / "fig16.png"))
    write_csv(out / "fig16_runs.csv", ["run", "E_elec_J", "E_mech_J", "efficiency"], per)
    return sec

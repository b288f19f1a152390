"""Fig. 14: class B road at 70 km/h: (a) road displacement under the front and rear
wheel, (b) rear suspension (shock) displacement, (c) instantaneous electrical power.

One run of the coupled system (systems/MotorcycleEhsa.ssp, road class B, seed 1);
the plotted window starts once both wheels are past the road's 15 m fade-in. The
paper's figure has no numbers; the rows give ours (mean and RMS power, stroke range)
for reference.
"""


import numpy as np

from harness import options, plots, sweep, system
from harness.errors import UserError
from harness.report import FAILED, Section
from harness.tables import write_csv
from harness.experiments.road import run_cell
from harness.motion import STROKE

NAME = "fig14"
TITLE = "Fig. 14: class B road at 70 km/h: road, suspension displacement, instantaneous power"

SPEED = 70.0
DURATION = 10.0
QUICK_DURATION = 4.0


def add_arguments(parser):
    parser.add_argument("--seed", type=options.SEED, default=1, help="road seed (default 1)")
    parser.add_argument("--duration", type=options.FINITE, default=None,
                        help=f"time shown [s] (default {DURATION:g}; quick {QUICK_DURATION:g})")


def run(args, out):
    duration = args.duration if args.duration is not None else (QUICK_DURATION if args.quick else DURATION)
    if not (0.0 < duration <= 600.0):
        raise UserError(f"--duration {duration!r} must be in (0, 600] s")
    # one run, through the sweep: in a worker process (a crash there is reported, not
    # suffered) and cached for --resume
    r, = sweep.run(run_cell, [{"road_class": 2, "speed": SPEED, "seed": args.seed, "duration": duration,
                               "step": system.STEP, "record": True}], jobs=getattr(args, "jobs", None),
                   label="fig14 run")
    sec = Section(NAME, TITLE, f"python -m harness fig14 --seed {args.seed}",
                  f"systems/MotorcycleEhsa.ssp, class B, {SPEED:g} km/h, seed {args.seed}, {duration:g} s shown "
                  f"after the fade-in, step {system.STEP * 1e3:g} ms, scheme {system.SCHEME}")
    if sweep.failed(r):
        sec.add("mean electrical power", None, FAILED, "W", note=f"run FAILED: {r.reason}")
        return sec
    s = r["series"]
    t = s["t"]
    sec.add("mean electrical power", None, r["P_mean"], "W", note="E_elec / t over the window")
    sec.add("RMS electrical power", None, r["P_rms"], "W", note="sqrt(mean P_elec^2)")
    sec.add("peak electrical power", None, float(s["absorber.P_elec"].max()), "W")
    sec.add("mechanical power into the absorber", None, r["P_mech"], "W")
    sec.add("rms road height, front", None, float(np.std(s["road.z_front"])) * 1e3, "mm")
    sec.add("shock stroke min..max", None, f"{r['x_min'] * 1e3:.1f}..{r['x_max'] * 1e3:.1f}", "mm",
            note=f"{STROKE * 1e3:g} mm stroke, static {system.parameters()['absorber']['x'] * 1e3:.2f} mm; "
                 f"{r['stop_hits']} stop hits")
    fig, ax = plots.figure(1, 3, size=(8.0, 2.6))
    ax[0][0].plot(t, s["road.z_front"] * 1e3, label="front")
    ax[0][0].plot(t, s["road.z_rear"] * 1e3, label="rear")
    ax[0][0].set_ylabel("road [mm]")
    ax[0][0].legend(loc="upper right")
    ax[0][0].set_title("a) road displacement")
    ax[1][0].plot(t, s["bike.x_shock"] * 1e3)
    ax[1][0].axhline(40.0, color="k", lw=0.6, ls=":")
    ax[1][0].axhline(0.0, color="k", lw=0.6, ls=":")
    ax[1][0].set_ylabel("stroke [mm]")
    ax[1][0].set_title("b) rear suspension displacement (compression +)")
    ax[2][0].plot(t, s["absorber.P_elec"])
    ax[2][0].set_ylabel("P_elec [W]")
    ax[2][0].set_xlabel("time [s]")
    ax[2][0].set_title("c) instantaneous electrical power")
    sec.figures.append(plots.save(fig, out / "fig14.png"))
    write_csv(out / "fig14_curves.csv", ["t_s", "z_front_m", "z_rear_m", "x_shock_m", "P_elec_W"],
              ([f"{q:.9g}" for q in row]
               for row in zip(t, s["road.z_front"], s["road.z_rear"], s["bike.x_shock"], s["absorber.P_elec"])))
    return sec

"""Fig. 15: crossing the 75 mm x 300 mm speed bump at 10, 15 and 20 km/h: (a) rear shock
displacement, (b) generator voltage, (c) electrical power.

The same runs as Table II (``harness.experiments.bump.bump_run``, point-contact tyres),
plotted against the time since the front wheel reached the bump. The paper's figure has
no numbers; the rows give peaks for reference. The shock bottoms at every speed (the
motorcycle's rear wheel travel is 56 mm against a 75 mm bump, docs/motorcycle.md): the
stroke beyond 40 mm is the end-stop rubber's compression.
"""


from harness import plots, sweep, system
from harness.report import FAILED, Section
from harness.tables import write_csv
from harness.experiments.bump import SPEEDS, WINDOW, bump_run
from harness.motion import STROKE

NAME = "fig15"
TITLE = "Fig. 15: speed bump at 10/15/20 km/h: displacement, voltage, power"


def add_arguments(parser):
    pass


def run(args, out):
    tasks = [{"speed": v, "record": True} for v in SPEEDS]
    res = sweep.run(bump_run, tasks, jobs=getattr(args, "jobs", None), label="bump runs")
    sec = Section(NAME, TITLE, "python -m harness fig15",
                  f"systems/MotorcycleEhsa.ssp, road mode 1, point-contact tyres, step {system.STEP * 1e3:g} ms, "
                  f"scheme {system.SCHEME}")
    fig, ax = plots.figure(1, 3, size=(8.0, 2.6))
    rows = []
    for t, r in zip(tasks, res):
        if sweep.failed(r):
            sec.add(f"{t['speed']:g} km/h: peak stroke", None, FAILED, "mm", note=f"run FAILED: {r.reason}")
            continue
        s = r["series"]
        tt = s["t"] - r["t_front"]
        lab = f"{r['speed']:g} km/h"
        ax[0][0].plot(tt, s["bike.x_shock"] * 1e3, label=lab)
        ax[1][0].plot(tt, s["absorber.u_gen"], label=lab)
        ax[2][0].plot(tt, s["absorber.P_elec"], label=lab)
        sec.add(f"{lab}: peak stroke", None, r["x_max"] * 1e3, "mm",
                note=f"{STROKE * 1e3:g} mm stroke; {r['stop_hits']} stop hits; min {r['x_min'] * 1e3:.1f} mm")
        sec.add(f"{lab}: peak |voltage|", None, r["u_peak"], "V")
        sec.add(f"{lab}: peak power", None, r["P_peak"], "W", note="step mean, within the 1 s window")
        sec.add(f"{lab}: energy in the 1 s window", None, r["E_window"], "J",
                note=f"rear wheel reaches the bump {r['t_rear'] - r['t_front']:.3f} s after the front")
        for k in range(len(tt)):
            rows.append((r["speed"], tt[k], s["bike.x_shock"][k], s["absorber.u_gen"][k], s["absorber.P_elec"][k]))
    for a in (ax[0][0], ax[1][0], ax[2][0]):
        a.axvspan(0.0, WINDOW, color="0.9", zorder=0)
        if rows:
            a.legend(loc="upper right", fontsize=8)
    ax[0][0].axhline(40.0, color="k", lw=0.6, ls=":")
    ax[0][0].set_ylabel("stroke [mm]")
    ax[0][0].set_title(f"a) rear shock displacement (compression +; > {STROKE * 1e3:g} mm: on the end stop)")
    ax[1][0].set_ylabel("u_gen [V]")
    ax[1][0].set_title("b) generator voltage")
    ax[2][0].set_ylabel("P_elec [W]")
    ax[2][0].set_xlabel("time since the front wheel reaches the bump [s] (shaded: the 1 s window)")
    ax[2][0].set_title("c) electrical power")
    sec.figures.append(plots.save(fig, out / "fig15.png"))
    write_csv(out / "fig15_curves.csv", ["speed_kmh", "t_since_front_s", "x_shock_m", "u_gen_V", "P_elec_W"],
              ([f"{q:.9g}" for q in row] for row in rows))
    return sec

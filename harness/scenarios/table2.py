"""Table II: average electrical power over the FOM/3053/2008 speed bump (75 mm high,
300 mm chord) at 10, 15 and 20 km/h.

The paper integrates the instantaneous power and divides by "the time (1 s in this
case)". Here the 1 s window starts when the front wheel reaches the bump's leading
edge (RoadProfile mode 1, ``x_obstacle`` 2 m ahead of the front wheel at t = 0, both
wheels on flat road at the start), so it holds the front wheel's crossing and the rear
wheel's (0.47 s later at 10 km/h, 0.23 s at 20 km/h):

    P_avg = (E_elec(t_front + 1 s) - E_elec(t_front)) / 1 s.

Rows: the coupled system as it is (the motorcycle's point-contact tyres on the bump
surface, the primary result), and a named variant, "rigid-wheel path": a rigid wheel
of radius R_w rolling over a circular bump of radius R_b has its centre on a circle of
radius R_b + R_w, i.e. the road it transmits is again a circular bump of the same
height with the chord 2 sqrt((R_b + R_w)^2 - (R_b + R_w - h)^2) (0.52 m for
R_w = 0.30 m, a 17 in. motorcycle wheel with its tyre: assumed). That variant changes
only RoadProfile's ``bump_length``; it is the least enveloping any real tyre does (a
flexible tyre also flattens the bump) and is reported beside the primary result, not
instead of it. Nothing is fitted to Table II.
"""

from harness import options, plots, sweep, system
from harness.errors import UserError
from harness.experiments.bump import (BUMP_HEIGHT, BUMP_LENGTH, PAPER, SPEEDS, WHEEL_RADIUS, WINDOW,  # noqa: F401
                                      X_OBSTACLE, bump_run,
                                      enveloped_chord, system_wheelbase)
from harness.motion import STROKE
from harness.report import FAILED, Section
from harness.tables import write_csv

NAME = "table2"
TITLE = "Table II: average power over the 75 mm x 300 mm speed bump, 10/15/20 km/h"

def add_arguments(parser):
    parser.add_argument("--step", type=options.FINITE, default=system.STEP, help="communication step [s] (default 1e-3)")
    parser.add_argument("--wheel-radius", type=options.FINITE, default=WHEEL_RADIUS,
                        help="wheel radius of the rigid-wheel variant [m] (default 0.30)")


def crossings(step=system.STEP, wheel_radius=WHEEL_RADIUS, jobs=None, record=False, progress=True):
    """The point-contact and rigid-wheel runs at every speed: {(variant, speed): result}."""
    chord = enveloped_chord(wheel_radius=wheel_radius)
    tasks = []
    for v in SPEEDS:
        tasks.append({"speed": v, "step": step, "record": record, "variant": "point contact"})
        tasks.append({"speed": v, "step": step, "record": record, "variant": "rigid-wheel path",
                      "road": {"bump_length": chord}})
    res = sweep.run(bump_run, tasks, jobs=jobs, progress=progress, label="bump runs")
    return {(t["variant"], t["speed"]): r for t, r in zip(tasks, res)}


def _point_contact_note(r):
    """What a point-contact crossing did: travel, stops, the rear tyre's flight, efficiency."""
    return (f"point-contact tyres; stroke {r['x_min'] * 1e3:.1f}..{r['x_max'] * 1e3:.1f} mm "
            f"({STROKE * 1e3:g} mm stroke), {r['stop_hits']} stop hits, rear tyre off {r['airborne_rear'] * 1e3:.0f} ms, "
            f"efficiency {100 * r['E_window'] / r['E_mech_window']:.1f} %")


def _rigid_wheel_note(r):
    """What a rigid-wheel crossing did: the enveloped bump length, travel, stops, flight."""
    return (f"bump_length {r['bump_length'] * 1e3:.0f} mm; stroke {r['x_min'] * 1e3:.1f}.."
            f"{r['x_max'] * 1e3:.1f} mm, {r['stop_hits']} stop hits, "
            f"rear tyre off {r['airborne_rear'] * 1e3:.0f} ms")


def run(args, out):
    if not (0.0 < args.step <= 2e-3):
        raise UserError(f"--step {args.step!r} must be in (0, 0.002] s")
    if not (0.0 < args.wheel_radius <= 1.0):
        raise UserError(f"--wheel-radius {args.wheel_radius!r} must be in (0, 1] m")
    chord = enveloped_chord(wheel_radius=args.wheel_radius)
    res = crossings(args.step, args.wheel_radius, jobs=getattr(args, "jobs", None))
    sec = Section(NAME, TITLE, "python -m harness table2",
                  f"systems/MotorcycleEhsa.ssp, road mode 1 (bump {BUMP_LENGTH * 1e3:g} x {BUMP_HEIGHT * 1e3:g} mm "
                  f"at {X_OBSTACLE:g} m), step {args.step * 1e3:g} ms, scheme {system.SCHEME}; 1 s window from the "
                  f"front wheel's arrival; variant: rigid wheel R_w = {args.wheel_radius:g} m (chord "
                  f"{chord * 1e3:.0f} mm)")
    for variant, what, note in (("point contact", "average power over 1 s", _point_contact_note),
                                ("rigid-wheel path", "rigid-wheel variant", _rigid_wheel_note)):
        for paper, v in zip(PAPER, SPEEDS):
            r = res[(variant, v)]
            if sweep.failed(r):
                sec.add(f"{v:g} km/h: {what}", paper, FAILED, "W", note=f"run FAILED: {r.reason}")
            else:
                sec.add(f"{v:g} km/h: {what}", paper, r["P_avg"], "W", note=note(r))
    pc = [sweep.value(res[("point contact", v)], "P_avg") for v in SPEEDS]
    rw = [sweep.value(res[("rigid-wheel path", v)], "P_avg") for v in SPEEDS]
    sec.note("Growth with speed (15/10, 20/10 km/h): paper "
             f"{PAPER[1] / PAPER[0]:.2f}, {PAPER[2] / PAPER[0]:.2f}; point contact {pc[1] / pc[0]:.2f}, "
             f"{pc[2] / pc[0]:.2f}; rigid-wheel path {rw[1] / rw[0]:.2f}, {rw[2] / rw[0]:.2f}. "
             "Energy over the whole passage (J): " + ", ".join(
                 f"{v:g} km/h {sweep.value(res[('point contact', v)], 'E_total'):.1f} / "
                 f"{sweep.value(res[('rigid-wheel path', v)], 'E_total'):.1f}"
                 for v in SPEEDS) + " (point contact / rigid-wheel path).")
    keys = ["speed", "bump_length", "P_avg", "E_window", "E_mech_window", "E_total", "x_max", "x_min",
            "u_peak", "P_peak", "stop_hits", "airborne_front", "airborne_rear", "step", "scheme"]
    write_csv(out / "table2_runs.csv", ["variant"] + keys,
              ([variant] + [r[k] for k in keys] for (variant, _), r in res.items() if not sweep.failed(r)))
    fig, ax = plots.figure(1, 1, size=(6.0, 4.0))
    a = ax[0][0]
    a.plot(SPEEDS, PAPER, "kx-", ms=9, label="paper Table II")
    a.plot(SPEEDS, pc, "o-", label="point-contact tyres")
    a.plot(SPEEDS, rw, "s--", label=f"rigid-wheel path (R_w {args.wheel_radius:g} m)")
    a.set_xlabel("speed [km/h]")
    a.set_ylabel("average electrical power over 1 s [W]")
    a.legend()
    a.grid(True, alpha=0.3)
    sec.figures.append(plots.save(fig, out / "table2.png"))
    return sec

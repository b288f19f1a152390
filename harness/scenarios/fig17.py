"""Fig. 17: sprung-mass acceleration over a point obstacle, SP-EHSA against an oil damper.

The paper compares a measured oil-damper acceleration with a simulated EHSA one and
notes "the similarity of both signals"; it gives no obstacle, speed or numbers. Here
both are simulated with the same system (systems/MotorcycleEhsa.ssp, RoadProfile mode
2: the raised-cosine cleat, 20 mm x 100 mm, 2 m ahead) at an assumed 30 km/h:

- EHSA: the SP-EHSA FMU as the rear damper (bike ``rear_damper`` 0);
- oil: the motorcycle's internal linear oil damper (``rear_damper`` 1) with the
  SP-EHSA's own eq. (5) coefficients, 782 N.s/m compressing and 1733 N.s/m extending
  (docs/motorcycle.md), i.e. the same damping without the absorber's inerter
  (m_eq 12.1 kg at the shock), friction and belt.

Both are evaluated on the same window (0.2 s before the front wheel reaches the cleat
to 3 s after): peak |a|, RMS, the ISO 2631-1 Wk-weighted RMS (eq. (1)), the crest
factor of the weighted signal and the vibration dose value (eq. (8); the standard's
measure when the crest factor exceeds 9, as for a single shock). a is the vertical
acceleration of the sprung mass at its centre of gravity (bike ``a_body``).
"""


import numpy as np

from fmu_src.road.params import DEFAULTS as ROAD_DEFAULTS
from fmu_src.sp_ehsa import drivetrain
from fmu_src.sp_ehsa.params import DEFAULTS as SPEHSA_DEFAULTS
from fmu_src.vehicle.params import DEFAULTS as VEHICLE
from harness import iso2631, options, plots, sweep, system
from harness.absorber import friction_force
from harness.errors import UserError
from harness.report import FAILED, Section
from harness.tables import write_csv
from harness.units import kmh_to_ms

NAME = "fig17"
TITLE = "Fig. 17: sprung-mass acceleration over a point obstacle, EHSA vs oil damper"

SPEED = 30.0       # km/h, assumed
X_OBSTACLE = ROAD_DEFAULTS["x_obstacle"]   # m, RoadProfile default
PRE, POST = 0.2, 3.0
#: s; the rear wheel's impact makes a spike in a_body (the SP-EHSA's inerter couples the
#: wheel's acceleration into the body) that the Jacobi coupling's force extrapolation
#: overstates at coarse steps: peak +26 % at 1 ms, +1.7 % at 0.25 ms against 0.1 ms
#: (weighted RMS +2.5 %, +0.3 %); the oil damper's peak moves by 1.4 %, 0.2 %
STEP = 1e-4


def add_arguments(parser):
    parser.add_argument("--speed", type=options.FINITE, default=SPEED, help="speed over the obstacle [km/h] (default 30)")
    parser.add_argument("--step", type=options.FINITE, default=STEP, help="communication step [s] (default 1e-4)")


def obstacle_run(task):
    """One crossing of the cleat; ``task``: speed, rear_damper (0 EHSA, 1 oil), step."""
    speed = float(task["speed"])
    h = float(task.get("step", STEP))
    t_front = X_OBSTACLE / kmh_to_ms(speed)
    t_end = t_front + POST
    over = {"road": {"mode": 2, "speed": speed, "x_obstacle": X_OBSTACLE},
            "bike": {"rear_damper": int(task["rear_damper"])}}
    with system.load(over) as sysm:
        res = sysm.run(t_end, h, record=["bike.a_body", "bike.x_shock", "road.z_front", "road.z_rear"])
    keep = res["t"] > t_front - PRE
    return {"speed": speed, "rear_damper": int(task["rear_damper"]), "t_front": t_front, "step": h,
            "t": res["t"][keep], "a": res["bike.a_body"][keep], "x": res["bike.x_shock"][keep],
            "z_front": res["road.z_front"][keep], "z_rear": res["road.z_rear"][keep]}


def measures(a, fs):
    """Peak |a|, RMS, Wk-weighted RMS, weighted crest factor, VDV."""
    aw = iso2631.weight(a, fs)
    rms_w = float(np.sqrt(np.mean(aw * aw)))
    return {"peak": float(np.max(np.abs(a))), "rms": float(np.sqrt(np.mean(a * a))), "rms_wk": rms_w,
            "crest": float(np.max(np.abs(aw)) / rms_w), "vdv": iso2631.vdv(a, fs)}


def run(args, out):
    if not (1.0 <= args.speed <= 150.0):
        raise UserError(f"--speed {args.speed!r} km/h must be in [1, 150]")
    if not (0.0 < args.step <= 2e-3):
        raise UserError(f"--step {args.step!r} must be in (0, 0.002] s")
    tasks = [{"speed": args.speed, "rear_damper": r, "step": args.step} for r in (0, 1)]
    ehsa, oil = sweep.run(obstacle_run, tasks, jobs=getattr(args, "jobs", None), label="obstacle runs")
    fs = 1.0 / args.step
    sec = Section(NAME, TITLE, f"python -m harness fig17 --speed {args.speed:g}",
                  f"systems/MotorcycleEhsa.ssp, road mode 2 (cleat 20 x 100 mm), {args.speed:g} km/h, "
                  f"window -{PRE:g}..+{POST:g} s about the front wheel's arrival, step {args.step * 1e3:g} ms; "
                  f"oil damper {VEHICLE['c_oil_comp']:g}/{VEHICLE['c_oil_ext']:g} N.s/m at the shock")
    units = {"peak": "m/s2", "rms": "m/s2", "rms_wk": "m/s2", "crest": "1", "vdv": "m/s1.75"}
    names = {"peak": "peak |a|", "rms": "RMS a", "rms_wk": "Wk-weighted RMS a (ISO 2631-1)",
             "crest": "crest factor (weighted)", "vdv": "VDV (Wk, ISO 2631-1 eq. 8)"}
    if sweep.failed(ehsa) or sweep.failed(oil):      # no comparison: each run that finished, alone
        for r, lab in ((ehsa, "EHSA"), (oil, "oil damper")):
            m = None if sweep.failed(r) else measures(r["a"], fs)
            for k in ("peak", "rms", "rms_wk", "crest", "vdv"):
                sec.add(f"{names[k]}, {lab}", None, FAILED if m is None else m[k], units[k],
                        note=f"run FAILED: {r.reason}" if m is None else "")
        return sec
    me, mo = measures(ehsa["a"], fs), measures(oil["a"], fs)
    for k in ("peak", "rms", "rms_wk", "crest", "vdv"):
        sec.add(f"{names[k]}, EHSA", None, me[k], units[k])
        sec.add(f"{names[k]}, oil damper", None, mo[k], units[k],
                note=f"EHSA / oil = {me[k] / mo[k]:.3f}")
    m_eq = drivetrain.m_eq(SPEHSA_DEFAULTS)   # kg at the shock; at the wheel / leverage^2
    sec.note("The paper shows the two signals without numbers ('the similarity of both signals'). Same "
             "damping coefficients in both runs, so the difference is what the SP-EHSA adds: its inerter "
             f"(eq. (4), {m_eq:.1f} kg at the shock, {m_eq / VEHICLE['leverage_ratio'] ** 2:.1f} kg at the wheel), "
             f"its Coulomb friction ({friction_force(SPEHSA_DEFAULTS):.0f} N at the stroke) and its belt compliance.")
    fig, ax = plots.figure(1, 2, size=(7.0, 3.0))
    for r, lab in ((ehsa, "EHSA"), (oil, "oil damper")):
        tt = r["t"] - r["t_front"]
        ax[0][0].plot(tt, r["a"], label=lab)
        ax[1][0].plot(tt, iso2631.weight(r["a"], fs), label=lab)
    ax[0][0].set_ylabel("a_body [m/s2]")
    ax[0][0].set_title("sprung-mass vertical acceleration")
    ax[0][0].legend()
    ax[1][0].set_ylabel("Wk-weighted [m/s2]")
    ax[1][0].set_xlabel("time since the front wheel reaches the obstacle [s]")
    ax[1][0].legend()
    sec.figures.append(plots.save(fig, out / "fig17.png"))
    write_csv(out / "fig17_curves.csv", ["t_since_front_s", "a_ehsa_mps2", "a_oil_mps2", "x_ehsa_m", "x_oil_m"],
              ([f"{q:.9g}" for q in row]
               for row in zip(ehsa["t"] - ehsa["t_front"], ehsa["a"], oil["a"], ehsa["x"], oil["x"])))
    return sec

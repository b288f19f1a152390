"""One Table I run: the coupled system of ``systems/MotorcycleEhsa.ssp`` (road,
motorcycle, SP-EHSA) on a random ISO 8608 road, measured over a window that starts once
both wheels are on the full road and the fade-in has settled. Also the paper's grid of
Table I (classes, speeds, and where it has a number)."""

import numpy as np

from harness import system
from harness.fmi_host import LeftEnvelope
from harness.units import kmh_to_ms

CLASSES = "ABCDE"
SPEEDS = (20.0, 40.0, 60.0, 80.0, 100.0)
#: the paper's Table I [W]; None where it has a dash
PAPER = {
    "A": (1.23, 2.49, 3.79, 5.17, 6.42),
    "B": (4.52, 9.84, 19.68, 35.36, 78.58),
    "C": (16.78, 39.46, 78.72, None, None),
    "D": (79.22, 156.52, None, None, None),
    "E": (306.45, None, None, None, None),
}
SETTLE = 1.0        # s after the rear wheel reaches the end of the fade-in


def window_start(speed, wheelbase):
    """Start of the measurement window [s]: the rear wheel past the fade-in, plus SETTLE."""
    return (system.RAMP + wheelbase) / kmh_to_ms(speed) + SETTLE


def _wheelbase():
    return system.parameters()["road"]["wheelbase"]


def run_cell(task):
    """One random-road run. ``task``: road_class (1..8), speed [km/h], seed,
    duration [s], step [s]; optional scheme, bike (overrides), absorber (overrides),
    record (True: return the time series too), outside_ok (True: a run whose state
    leaves an FMU's physical envelope returns ``outside`` instead of raising). Returns a
    dict of measures; with outside_ok, a run that left the envelope returns only its
    inputs and ``outside`` (the FMU and its message), ``t_outside`` [s] and
    ``outside_variable``.

    Leaving the envelope is the model's answer "this is beyond what I can ride" (e.g.
    the motorcycle pitching past 1 rad on class E at 100 km/h, where the linear
    pitch-plane geometry no longer holds), not a fault: a scenario that tabulates a
    grid reports it as such."""
    cls, speed, seed = int(task["road_class"]), float(task["speed"]), int(task["seed"])
    h, duration = float(task.get("step", system.STEP)), float(task["duration"])
    scheme = task.get("scheme", system.SCHEME)
    wb = _wheelbase()
    t0 = window_start(speed, wb)
    V = kmh_to_ms(speed)
    length = max(100.0, V * (t0 + duration) + 20.0)
    over = {"road": {"mode": 0, "road_class": cls, "speed": speed, "seed": seed, "length": length}}
    for k in ("bike", "absorber"):
        if task.get(k):
            over[k] = dict(task[k])
    names = ["absorber.E_elec", "absorber.E_mech", "absorber.P_elec", "bike.x_shock", "bike.F_tyre_rear"]
    if task.get("record"):
        names += ["road.z_front", "road.z_rear", "absorber.u_gen", "absorber.P_mech", "bike.a_body"]
    try:
        with system.load(over, scheme=scheme) as sysm:
            ab = sysm.slaves["absorber"]
            sysm.run(t0, h, scheme=scheme)
            e0, m0, hits0 = ab.get("E_elec"), ab.get("E_mech"), ab.get("stop_hits")
            res = sysm.run(duration, h, record=names, scheme=scheme)
            hits1 = ab.get("stop_hits")
    except LeftEnvelope as e:
        if not task.get("outside_ok"):
            raise
        return {"road_class": cls, "speed": speed, "seed": seed, "duration": duration, "step": h,
                "scheme": scheme, "outside": f"{e.fmu}: {e.reason}", "t_outside": e.t,
                "outside_variable": e.variable}
    T = res["t"][-1] - res["t"][0] + h
    p = res["absorber.P_elec"]
    x = res["bike.x_shock"]
    out = {
        "road_class": cls, "speed": speed, "seed": seed, "duration": T, "step": h, "scheme": scheme,
        "P_mean": (res["absorber.E_elec"][-1] - e0) / T,
        "P_rms": float(np.sqrt(np.mean(p * p))),
        "P_mech": (res["absorber.E_mech"][-1] - m0) / T,
        "x_max": float(x.max()), "x_min": float(x.min()),
        "stop_hits": int(hits1 - hits0),
        "airborne": float(np.mean(res["bike.F_tyre_rear"] <= 0.0)),
    }
    if task.get("record"):
        out["series"] = {k: v for k, v in res.items()}
    return out


def outside(result):
    """Whether a ``run_cell`` result is a run that left the model's envelope."""
    return isinstance(result, dict) and "outside" in result


def cells():
    """(class letter, speed, paper value or None) for every cell of the 5 x 5 grid."""
    return [(c, v, PAPER[c][j]) for c in CLASSES for j, v in enumerate(SPEEDS)]

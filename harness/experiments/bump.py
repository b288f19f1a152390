"""One Table II run: the coupled system crossing the circular speed bump (RoadProfile
mode 1) at a given speed; the average electrical power over the WINDOW after the front
wheel reaches the bump, and the whole passage. Also the paper's speeds and values."""

import math

import numpy as np

from fmu_src.road.params import DEFAULTS as ROAD_DEFAULTS
from harness import system
from harness.units import kmh_to_ms

SPEEDS = (10.0, 15.0, 20.0)
PAPER = (14.67, 31.39, 47.38)   # W, averaged over 1 s
WINDOW = 1.0                    # s
TAIL = 1.5                      # s simulated after the window (for the whole-passage energy)
WHEEL_RADIUS = 0.30             # m, assumed (17 in. rim + tyre) for the rigid-wheel variant
BUMP_LENGTH = ROAD_DEFAULTS["bump_length"]   # m, RoadProfile default (paper: 300 mm)
BUMP_HEIGHT = ROAD_DEFAULTS["bump_height"]   # m, RoadProfile default (paper: 75 mm)
X_OBSTACLE = ROAD_DEFAULTS["x_obstacle"]     # m, RoadProfile default


def enveloped_chord(chord=BUMP_LENGTH, height=BUMP_HEIGHT, wheel_radius=WHEEL_RADIUS):
    """Chord of the circular bump traced by the centre of a rigid wheel (minus its
    radius) over a circular bump of ``chord`` and ``height``."""
    r_b = (chord * chord / 4.0 + height * height) / (2.0 * height)
    r = r_b + wheel_radius
    return 2.0 * math.sqrt(r * r - (r - height) ** 2)


def bump_run(task):
    """One crossing. ``task``: speed [km/h]; optional step, scheme, road (overrides),
    bike (overrides), record (True: return the time series). Returns a dict."""
    speed = float(task["speed"])
    h = float(task.get("step", system.STEP))
    scheme = task.get("scheme", system.SCHEME)
    road = {"mode": 1, "speed": speed, "x_obstacle": X_OBSTACLE}
    road.update(task.get("road") or {})
    V = kmh_to_ms(speed)
    t_front = road["x_obstacle"] / V
    t_end = t_front + WINDOW + TAIL
    over = {"road": road}
    if task.get("bike"):
        over["bike"] = dict(task["bike"])
    names = ["absorber.E_elec", "absorber.E_mech", "absorber.P_elec", "absorber.u_gen", "bike.x_shock",
             "bike.F_tyre_front", "bike.F_tyre_rear", "road.z_front", "road.z_rear"]
    with system.load(over, scheme=scheme) as sysm:
        res = sysm.run(t_end, h, record=names, scheme=scheme)
        hits = sysm.slaves["absorber"].get("stop_hits")
    t = np.r_[0.0, res["t"]]
    E = np.r_[0.0, res["absorber.E_elec"]]
    Em = np.r_[0.0, res["absorber.E_mech"]]
    t1 = t_front + WINDOW
    e_win = float(np.interp(t1, t, E) - np.interp(t_front, t, E))
    m_win = float(np.interp(t1, t, Em) - np.interp(t_front, t, Em))
    inwin = (res["t"] > t_front) & (res["t"] <= t1 + 1e-12)
    out = {
        "speed": speed, "step": h, "scheme": scheme, "t_front": t_front,
        "t_rear": t_front + system_wheelbase() / V,
        "P_avg": e_win / WINDOW, "E_window": e_win, "E_mech_window": m_win,
        "E_total": float(E[-1]), "x_max": float(res["bike.x_shock"].max()),
        "x_min": float(res["bike.x_shock"].min()), "u_peak": float(np.abs(res["absorber.u_gen"]).max()),
        "P_peak": float(res["absorber.P_elec"][inwin].max()), "stop_hits": int(hits),
        "airborne_front": float(np.sum(res["bike.F_tyre_front"] <= 0.0) * h),
        "airborne_rear": float(np.sum(res["bike.F_tyre_rear"] <= 0.0) * h),
        "bump_length": road.get("bump_length", BUMP_LENGTH),
    }
    if task.get("record"):
        out["series"] = res
    return out


def system_wheelbase():
    """The wheelbase of the coupled system [m] (the road's, equal to the motorcycle's)."""
    return system.parameters()["road"]["wheelbase"]

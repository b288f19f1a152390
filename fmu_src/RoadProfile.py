"""RoadProfile: the road under the two wheels of a motorcycle, FMI 2.0 co-simulation.

Thin layer: declares the variables and calls ``road.profile``. No inputs; outputs
are the road heights under the front and rear wheel contact points, their exact
time derivatives and the distance travelled, at the end of each step. Heights are
upward, in metres, zero for flat road; the rear wheel sees the front's road delayed
by wheelbase/speed.
"""

import math

from pythonfmu.default_experiment import DefaultExperiment

from fmu_src.fmi.envelope import Bound
from fmu_src.fmi.slave import PhysicsSlave, Var
from fmu_src.road import iso8608
from fmu_src.road.params import TABLE
from fmu_src.road.profile import MAX_GRID, Road, grid_size


def _ph(attr):
    return lambda s: getattr(s.physics, attr) if s.physics is not None else 0.0


def _delay(s):
    p = s.parameters()
    return p["wheelbase"] * 3.6 / p["speed"] if p["speed"] > 0.0 else 0.0


def _sigma(s):
    p = s.parameters()
    try:
        if int(p["mode"]) != 0:
            return 0.0
        period = p["length"] + p["wheelbase"]
        if not (0.0 < p["n_min"] < p["n_max"] and period * p["n_max"] <= 1.0e7):
            return 0.0
        return math.sqrt(iso8608.synthesis_variance(p["road_class"], period, p["n_min"], p["n_max"],
                                                    p["waviness"]))
    except (ValueError, ZeroDivisionError, OverflowError):
        return 0.0


def _dx_grid(s):
    p = s.parameters()
    try:
        return grid_size(p["length"], p["wheelbase"], p["dx"])[2]
    except (ValueError, ZeroDivisionError, OverflowError):
        return 0.0


VARIABLES = (
    Var("z_front", "output", "m", "road height under the front wheel (upward)", getter=_ph("z_front")),
    Var("z_rear", "output", "m", "road height under the rear wheel (upward)", getter=_ph("z_rear")),
    Var("dz_front", "output", "m/s", "exact time derivative of z_front", getter=_ph("dz_front")),
    Var("dz_rear", "output", "m/s", "exact time derivative of z_rear", getter=_ph("dz_rear")),
    Var("s", "output", "m", "distance travelled by the front wheel since the start time", getter=_ph("s")),
    Var("delay", "calculatedParameter", "s", "rear-wheel delay wheelbase/speed", getter=_delay),
    Var("sigma_z", "calculatedParameter", "m",
        "rms height of the synthesised random road over one period (mode 0; 0 otherwise)", getter=_sigma),
    Var("dx_grid", "calculatedParameter", "m", "spacing of the interpolation grid actually used (mode 0)",
        getter=_dx_grid),
)


ENVELOPE = (
    Bound("z_front", "m", -100.0, 100.0, "no road of the modes moves a wheel 100 m"),
    Bound("z_rear", "m", -100.0, 100.0, "no road of the modes moves a wheel 100 m"),
)


class RoadProfile(PhysicsSlave):
    """Road profile under both wheels: ISO 8608 random road, speed bump, cleat or flat."""

    author = "sp-ehsa project"
    description = ("Road profile under the front and rear wheels at constant speed: random ISO 8608 "
                   "road (classes A-H), circular speed bump (FOM/3053/2008), raised-cosine cleat, flat")
    license = "MIT"
    version = "0.1.0"
    TABLE = TABLE
    VARIABLES = VARIABLES
    STATE = Road.STATE
    ENVELOPE = ENVELOPE
    # model-description metadata (harness/model_description.py writes it; each claim is
    # checked by experiment in tests/test_model_description.py).
    #: 1 ms steps: what the coupled system runs at (harness/system.py); 1 s: 16.7 m of road
    #: at the default 60 km/h, and FMPy's simulate_fmu steps at the step size only up to
    #: 1000 steps (then it doubles it)
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1e-3)
    #: no inputs
    FEEDTHROUGH = {}
    INITIAL_DEPENDENCIES = {
        "s": (),
        "delay": ("wheelbase", "speed"),
        "sigma_z": ("mode", "road_class", "length", "wheelbase", "n_min", "n_max", "waviness"),
        "dx_grid": ("length", "wheelbase", "dx"),
    }

    def make_physics(self, params):
        return Road(params, self.start_time)

    def check_parameters(self, params):
        if any(p.check(params[p.name]) for p in TABLE):
            return []           # the range checks have reported; the checks below need sane values
        problems = []
        mode = int(params["mode"])
        if mode == 0:
            n_min, n_max = params["n_min"], params["n_max"]
            if not n_min < n_max:
                problems.append(f"n_min = {n_min!r} 1/m must be below n_max = {n_max!r} 1/m")
            if params["dx"] > 0.25 / n_max:
                problems.append(f"dx = {params['dx']!r} m is too coarse for n_max = {n_max!r} 1/m:"
                                f" must be <= 1/(4 n_max) = {0.25 / n_max:g} m")
            period = params["length"] + params["wheelbase"]
            if period * n_min < 1.0:
                problems.append(f"length = {params['length']!r} m is too short for n_min = {n_min!r} 1/m:"
                                f" length + wheelbase must be >= 1/n_min = {1.0 / n_min:g} m")
            elif not problems:
                n = grid_size(params["length"], params["wheelbase"], params["dx"])[1]
                if n > MAX_GRID:
                    problems.append(f"length = {params['length']!r} m with dx = {params['dx']!r} m needs a"
                                    f" grid of {n} points, more than {MAX_GRID}: shorten length or raise dx")
        elif mode == 1:
            if not params["bump_height"] < 0.5 * params["bump_length"]:
                problems.append(f"bump_height = {params['bump_height']!r} m must be below bump_length/2 ="
                                f" {0.5 * params['bump_length']!r} m (a circular arc up to a semicircle)")
        return problems

    def physics_step(self, t, h):
        self.physics.step(t, h)
        if self.physics.repeats():
            self.warn_once("repeats", f"front wheel at s = {self.physics.s:g} m passed length ="
                                      f" {self.physics.length:g} m: the random road repeats from here")
        return ()

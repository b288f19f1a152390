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
from fmu_src.fmi.getters import of_parameters, physics_attr
from fmu_src.fmi.slave import PhysicsSlave, Var
from fmu_src.road import iso8608
from fmu_src.road.params import TABLE
from fmu_src.road.profile import Road, cross_check, grid_size, rear_delay

#: the fmu_src packages this FMU ships besides the shared ones (params_table, fmi), its
#: own physics package first: harness/build.py reads it, so the build has no list of its own
PACKAGES = ("road",)


def _sigma(p):
    """The rms height [m] of the random road (mode 0) over one period; 0 otherwise, or
    when the band cannot be synthesised (the parameter checks then refuse it)."""
    if int(p["mode"]) != 0:
        return 0.0
    period = p["length"] + p["wheelbase"]
    if not (0.0 < p["n_min"] < p["n_max"] and period * p["n_max"] <= 1.0e7):
        return 0.0
    return math.sqrt(iso8608.synthesis_variance(p["road_class"], period, p["n_min"], p["n_max"], p["waviness"]))


VARIABLES = (
    Var("z_front", "output", "m", "road height under the front wheel (upward)", getter=physics_attr("z_front")),
    Var("z_rear", "output", "m", "road height under the rear wheel (upward)", getter=physics_attr("z_rear")),
    Var("dz_front", "output", "m/s", "exact time derivative of z_front", getter=physics_attr("dz_front")),
    Var("dz_rear", "output", "m/s", "exact time derivative of z_rear", getter=physics_attr("dz_rear")),
    Var("s", "output", "m", "distance travelled by the front wheel since the start time",
        getter=physics_attr("s")),
    Var("delay", "calculatedParameter", "s", "rear-wheel delay wheelbase/speed", getter=of_parameters(rear_delay)),
    Var("sigma_z", "calculatedParameter", "m",
        "rms height of the synthesised random road over one period (mode 0; 0 otherwise)",
        getter=of_parameters(_sigma, invalid=0.0)),
    Var("dx_grid", "calculatedParameter", "m", "spacing of the interpolation grid actually used (mode 0)",
        getter=of_parameters(lambda p: grid_size(p["length"], p["wheelbase"], p["dx"])[2], invalid=0.0)),
)


#: coupling: none; the road has no input, so a road 100 m high is its parameters
#: (class, waviness, length, speed), not the host's step
ENVELOPE = (
    Bound("z_front", "m", -100.0, 100.0, "no road of the modes moves a wheel 100 m", coupling=False),
    Bound("z_rear", "m", -100.0, 100.0, "no road of the modes moves a wheel 100 m", coupling=False),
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
    CROSS_CHECK = staticmethod(cross_check)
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

    def physics_step(self, t, h):
        self.physics.step(t, h)
        if self.physics.repeats():
            self.warn_once("repeats", f"front wheel at s = {self.physics.s:g} m passed length ="
                                      f" {self.physics.length:g} m: the random road repeats from here")
        return ()

"""Motorcycle4Dof: flat pitch-plane motorcycle (4 DOF) as an FMI 2.0 co-simulation slave.

Thin layer: declares the variables and calls ``vehicle.model``. Sign conventions: z up,
pitch positive nose down, strokes and tyre forces positive in compression. The rear
shock's stroke x and its rate v are in SpEhsa's convention (x = compression from full
extension, v = dx/dt); F_shock > 0 pushes the shock mounts apart.
"""

import math

from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from fmu_src.fmi import state as fmu_state
from fmu_src.fmi.envelope import Bound
from fmu_src.fmi.getters import of_parameters, of_physics, physics_attr, physics_entry
from fmu_src.fmi.slave import MAX_SUBSTEPS, TIME_RTOL, PhysicsSlave, Var
from fmu_src.vehicle.model import Motorcycle
from fmu_src.vehicle.params import TABLE
from fmu_src.vehicle.statics import Statics, cross_check, damping_ratio_front, damping_ratio_rear

#: the fmu_src packages this FMU ships besides the shared ones (params_table, fmi), its
#: own physics package first: harness/build.py reads it, so the build has no list of its own
PACKAGES = ("vehicle", "numerics")

_INF = math.inf
#: input envelope: road heights [m], road rates [m/s], absorber force [N]
Z_ROAD_MAX, DZ_ROAD_MAX, F_SHOCK_MAX = 10.0, 100.0, 1.0e6
_NO_ROAD = "a road 10 m above or below the start is no suspension input"
_NO_SPEED = "no suspension moves at 100 m/s"
_NO_FORCE = "a motorcycle absorber carries kilonewtons; meganewtons are a diverging coupling"


VARIABLES = (
    Var("z_road_front", "input", "m", "road height under the front tyre (flat road 0)", 0.0,
        lo=-Z_ROAD_MAX, hi=Z_ROAD_MAX, reason=_NO_ROAD),
    Var("z_road_rear", "input", "m", "road height under the rear tyre (flat road 0)", 0.0,
        lo=-Z_ROAD_MAX, hi=Z_ROAD_MAX, reason=_NO_ROAD),
    Var("dz_road_front", "input", "m/s",
        "rate of z_road_front over the step (first-order hold; send the chord slope)", 0.0,
        lo=-DZ_ROAD_MAX, hi=DZ_ROAD_MAX, reason=_NO_SPEED),
    Var("dz_road_rear", "input", "m/s",
        "rate of z_road_rear over the step (first-order hold; send the chord slope)", 0.0,
        lo=-DZ_ROAD_MAX, hi=DZ_ROAD_MAX, reason=_NO_SPEED),
    Var("F_shock", "input", "N",
        "rear absorber force, > 0 pushing its mounts apart, held over the step (rear_damper 0)", 0.0,
        lo=-F_SHOCK_MAX, hi=F_SHOCK_MAX, reason=_NO_FORCE),
    Var("x_shock", "output", "m", "rear shock stroke: compression from full extension, end of step",
        getter=physics_entry("_kin", 6, lambda p: p["sag_rear"]), display_unit="mm"),
    Var("v_shock", "output", "m/s", "rear shock stroke rate dx_shock/dt (compression positive), end of step",
        getter=physics_entry("_kin", 7)),
    Var("a_body", "output", "m/s2", "vertical acceleration of the sprung mass at its centre of gravity",
        getter=physics_attr("a_body")),
    Var("z_body", "output", "m", "sprung-mass centre of gravity height from static equilibrium (up)",
        getter=physics_entry("s", 0)),
    Var("pitch", "output", "rad", "sprung-mass pitch from static equilibrium (nose down positive)",
        getter=physics_entry("s", 1)),
    Var("dz_body", "output", "m/s", "vertical velocity of the sprung-mass centre of gravity",
        getter=physics_entry("s", 4)),
    Var("pitch_rate", "output", "rad/s", "pitch rate (nose down positive)", getter=physics_entry("s", 5)),
    Var("z_wheel_front", "output", "m", "front wheel centre height from static equilibrium",
        getter=physics_entry("s", 2)),
    Var("z_wheel_rear", "output", "m", "rear wheel centre height from static equilibrium",
        getter=physics_entry("s", 3)),
    Var("x_fork", "output", "m", "fork stroke along its axis: compression from full extension",
        getter=physics_entry("_kin", 4, lambda p: p["sag_front"]), display_unit="mm"),
    Var("v_fork", "output", "m/s", "fork stroke rate (compression positive)", getter=physics_entry("_kin", 5)),
    Var("F_tyre_front", "output", "N", "front tyre vertical force, compression positive, static load included",
        getter=physics_attr("F_tyre_front", lambda p: Statics(p).F_tyre_front0)),
    Var("F_tyre_rear", "output", "N", "rear tyre vertical force, compression positive, static load included",
        getter=physics_attr("F_tyre_rear", lambda p: Statics(p).F_tyre_rear0)),
    Var("contact_front", "output", "1", "1 while the front tyre pushes on the road, 0 off the ground",
        getter=physics_entry("key", 0, before=1), kind="integer"),
    Var("contact_rear", "output", "1", "1 while the rear tyre pushes on the road, 0 off the ground",
        getter=physics_entry("key", 1, before=1), kind="integer"),
    Var("F_spring_rear", "output", "N", "rear spring force at the shock (preload included)",
        getter=of_physics(lambda m: m.p["k_rear"] * (m._kin[6] + m.st.preload_rear),
                          lambda p: Statics(p).F_spring0)),
    Var("F_oil", "output", "N", "internal oil damper force at the shock (rear_damper 1, else 0)",
        getter=of_physics(lambda m: m.oil_force())),
    Var("P_front", "output", "W", "fork damper dissipation, mean over the last step",
        getter=physics_entry("P", "front")),
    Var("E_front", "output", "J", "fork damper dissipation since start", getter=physics_entry("E", "front")),
    Var("P_tyre", "output", "W", "tyre damping and relaxation loss (both tyres), mean over the last step",
        getter=physics_entry("P", "tyre")),
    Var("E_tyre", "output", "J", "tyre damping and relaxation loss (both tyres) since start",
        getter=physics_entry("E", "tyre")),
    Var("P_rear", "output", "W", "internal oil damper dissipation, mean over the last step (rear_damper 1)",
        getter=physics_entry("P", "rear")),
    Var("E_rear", "output", "J", "internal oil damper dissipation since start (rear_damper 1)",
        getter=physics_entry("E", "rear")),
    Var("E_stop", "output", "J", "fork and internal rear stop losses since start",
        getter=physics_entry("E", "stop")),
    Var("W_road", "output", "J", "work done by the road on the tyres since start",
        getter=physics_entry("E", "road")),
    Var("W_shock", "output", "J", "work done by F_shock on the vehicle since start (-integral F_shock v_shock)",
        getter=physics_entry("E", "shock")),
    Var("E_mech", "output", "J", "kinetic + gravitational + spring energy now less at start",
        getter=of_physics(lambda m: m.mechanical_energy())),
    Var("E_residual", "output", "J",
        "energy audit: W_road + W_shock - E_mech - E_front - E_tyre - E_rear - E_stop (about 0)",
        getter=of_physics(lambda m: m.energy_residual())),
    Var("preload_front", "calculatedParameter", "m", "fork spring compression at full extension (from sag_front)",
        getter=of_parameters(lambda p: Statics(p).preload_front, invalid=0.0), display_unit="mm"),
    Var("preload_rear", "calculatedParameter", "m", "rear spring compression at full extension (from sag_rear)",
        getter=of_parameters(lambda p: Statics(p).preload_rear, invalid=0.0), display_unit="mm"),
    Var("F_tyre_front_static", "calculatedParameter", "N", "static front tyre load",
        getter=of_parameters(lambda p: Statics(p).F_tyre_front0, invalid=0.0)),
    Var("F_tyre_rear_static", "calculatedParameter", "N", "static rear tyre load",
        getter=of_parameters(lambda p: Statics(p).F_tyre_rear0, invalid=0.0)),
    Var("wheel_rate_front", "calculatedParameter", "N/m", "front suspension rate at the wheel, k_fork/cos^2",
        getter=of_parameters(lambda p: Statics(p).k_wheel_front, invalid=0.0)),
    Var("wheel_rate_rear", "calculatedParameter", "N/m", "rear suspension rate at the wheel, k_rear/ratio^2",
        getter=of_parameters(lambda p: Statics(p).k_wheel_rear, invalid=0.0)),
    Var("wheel_travel_rear", "calculatedParameter", "m", "rear wheel travel, stroke_rear * leverage_ratio",
        getter=of_parameters(lambda p: p["stroke_rear"] * p["leverage_ratio"], invalid=0.0), display_unit="mm"),
    Var("zeta_rear_comp", "calculatedParameter", "1",
        "rear damping ratio with c_oil_comp at the shock (rear sprung share, tyre rigid)",
        getter=of_parameters(lambda p: damping_ratio_rear(p, p["c_oil_comp"]), invalid=0.0)),
    Var("zeta_rear_ext", "calculatedParameter", "1",
        "rear damping ratio with c_oil_ext at the shock (rear sprung share, tyre rigid)",
        getter=of_parameters(lambda p: damping_ratio_rear(p, p["c_oil_ext"]), invalid=0.0)),
    Var("zeta_front_comp", "calculatedParameter", "1", "front damping ratio with c_fork_comp",
        getter=of_parameters(lambda p: damping_ratio_front(p, p["c_fork_comp"]), invalid=0.0)),
    Var("zeta_front_ext", "calculatedParameter", "1", "front damping ratio with c_fork_ext",
        getter=of_parameters(lambda p: damping_ratio_front(p, p["c_fork_ext"]), invalid=0.0)),
)

#: the inputs in declaration order: the arguments of Motorcycle.start and .step
INPUTS = tuple(v.name for v in VARIABLES if v.causality == "input")

_SPEED = "no suspension moves at 100 m/s: a diverging coupling"
#: coupling: strokes a metre past the stops, 100 m/s, 1000 g and meganewtons are what an
#: overshooting host loop (F_shock against x_shock, v_shock) makes of the bounded inputs;
#: a pitch of a radian is not: it builds up over the ride (a vehicle flipping, a road
#: too rough for the model), and a shorter step would only reach it again
ENVELOPE = (
    Bound("x_shock", "m", -1.0, lambda p: p["stroke_rear"] + 1.0,
          "more than 1 m past an end stop: a diverging coupling", text="[-1, stroke_rear + 1] m", coupling=True),
    Bound("x_fork", "m", -1.0, lambda p: p["fork_travel"] + 1.0,
          "more than 1 m past a fork stop: a diverging coupling", text="[-1, fork_travel + 1] m", coupling=True),
    Bound("v_shock", "m/s", -100.0, 100.0, _SPEED, coupling=True),
    Bound("v_fork", "m/s", -100.0, 100.0, _SPEED, coupling=True),
    Bound("dz_body", "m/s", -100.0, 100.0, _SPEED, coupling=True),
    Bound("pitch", "rad", -1.0, 1.0, "the pitch-plane geometry is linear in pitch; 57 degrees is a loop, not a ride",
          coupling=False),
    Bound("a_body", "m/s2", -1.0e4, 1.0e4, "1000 g: a diverging coupling", coupling=True),
    Bound("F_tyre_front", "N", -1.0e6, 1.0e6, _NO_FORCE, coupling=True),
    Bound("F_tyre_rear", "N", -1.0e6, 1.0e6, _NO_FORCE, coupling=True),
)


class Motorcycle4Dof(PhysicsSlave):
    """Flat 4-DOF motorcycle (paper Section V), FMI 2.0 co-simulation."""

    author = "sp-ehsa project"
    description = ("Flat pitch-plane motorcycle: bounce, pitch, two unsprung masses; fork, rear spring"
                   " with leverage, tyres that can leave the road; rear absorber force as input"
                   " (SP-EHSA) or an internal oil damper")
    license = "MIT"
    version = "0.1.0"
    TABLE = TABLE
    VARIABLES = VARIABLES
    STATE = Motorcycle.STATE
    ENVELOPE = ENVELOPE
    SUBSTEP = "h_max"
    CROSS_CHECK = staticmethod(cross_check)
    # model-description metadata (harness/model_description.py writes it; each claim is
    # checked by experiment in tests/test_model_description.py).
    #: 1 ms steps: what the coupled system runs at (harness/system.py); 1 s: two periods of
    #: the 2 Hz body bounce, and FMPy's simulate_fmu steps at the step size only up to 1000
    #: steps (then it doubles it)
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1e-3)
    #: every output is computed by doStep: none changes with an input set after it
    FEEDTHROUGH = {}
    #: the parameters vehicle.statics.Statics reads (the static equilibrium)
    _STATICS = ("g", "m_body", "m_wheel_front", "m_wheel_rear", "wheelbase", "cg_from_rear", "fork_angle",
                "k_fork", "k_rear", "k_tyre_front", "k_tyre_rear", "leverage_ratio", "sag_front", "sag_rear")
    INITIAL_DEPENDENCIES = {
        **dict.fromkeys(("E_front", "E_tyre", "E_rear", "E_stop", "W_road", "W_shock", "E_mech",
                         "E_residual"), ()),
        **dict.fromkeys(("preload_front", "preload_rear", "F_tyre_front_static", "F_tyre_rear_static",
                         "wheel_rate_front", "wheel_rate_rear"), _STATICS),
        "wheel_travel_rear": ("stroke_rear", "leverage_ratio"),
        "zeta_rear_comp": _STATICS + ("c_oil_comp",),
        "zeta_rear_ext": _STATICS + ("c_oil_ext",),
        "zeta_front_comp": _STATICS + ("c_fork_comp",),
        "zeta_front_ext": _STATICS + ("c_fork_ext",),
    }

    def make_physics(self, params):
        m = Motorcycle(params)
        m.start(*(getattr(self, n) for n in INPUTS))
        return m

    def _arm(self, physics):
        super()._arm(physics)
        self._h_fast = MAX_SUBSTEPS * physics.h_sub

    def substep(self):
        """The vehicle's shortest internal piece [s]: h_max, or shorter where its fastest
        mode needs it, with a stop in contact too (``vehicle.model.RESOLVE``)."""
        return self.physics.h_sub

    def check_state(self, m):
        E = m.E
        scale = sum(abs(x) for x in E.values()) + abs(m.mechanical_energy())
        return fmu_state.check_books(E, ("front", "rear", "tyre", "stop"), m.energy_residual(), scale, 1e-2)

    def do_step(self, current_time, step_size):
        # the common case in one test (initialised, in time, a step of bounded cost,
        # the inputs accepted by the same test as check_inputs', PhysicsSlave's
        # _read_inputs; the comparisons also refuse NaN); anything else takes
        # PhysicsSlave's checked path, which names what it refuses
        ph = self.physics
        if ph is not None and 0.0 < step_size <= self._h_fast and not self._terminated:
            t = self._t
            tol = TIME_RTOL * (t if t > step_size else step_size)
            inputs = self._read_inputs(self)
            if inputs is not None and -tol <= current_time - t <= tol:
                saved = self.snapshot()
                try:
                    msgs = ph.step(*inputs, step_size)
                except Exception:       # noqa: BLE001 -- refused on the checked path, named
                    self.restore(saved)
                    return super().do_step(current_time, step_size)
                for b, lo, hi in self._bounds:
                    if not lo <= b.getter(self) <= hi:
                        return self.refuse_step(current_time, step_size, saved)
                # every output is a function of these: all finite, all outputs finite
                total = (sum(ph.s) + sum(ph._kin) + ph.a_body + ph.F_tyre_front + ph.F_tyre_rear
                         + sum(ph.E.values()))
                if not -_INF < total < _INF:
                    return self.refuse_step(current_time, step_size, saved)
                self._t = current_time + step_size
                for msg in msgs:
                    self.log(msg, Fmi2Status.warning)
                return True
        return super().do_step(current_time, step_size)

    def physics_step(self, t, h):
        return self.physics.step(self.z_road_front, self.z_road_rear, self.dz_road_front,
                                 self.dz_road_rear, self.F_shock, h)

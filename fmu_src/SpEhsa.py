"""SpEhsa: the SP-EHSA shock absorber as an FMI 2.0 co-simulation slave.

Thin layer: declares the variables and calls ``sp_ehsa.absorber``. Sign convention:
x is compression from full extension, v = dx/dt (compression positive), F > 0 pushes
the mounts apart, so P_mech = F*v is the power the absorber takes from the vehicle.
"""

from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from fmu_src.fmi import state as fmu_state
from fmu_src.fmi.envelope import Bound
from fmu_src.fmi.getters import of_parameters, of_physics, physics_attr
from fmu_src.fmi.slave import MAX_SUBSTEPS, TIME_RTOL, PhysicsSlave, Var
from fmu_src.params_table import out_of_range, range_text
from fmu_src.sp_ehsa import drivetrain, generator
from fmu_src.sp_ehsa.absorber import Absorber
from fmu_src.sp_ehsa.params import TABLE, cross_check

#: the fmu_src packages this FMU ships besides the shared ones (params_table, fmi), its
#: own physics package first: harness/build.py reads it, so the build has no list of its own
PACKAGES = ("sp_ehsa", "numerics")

_INF = float("inf")
#: largest R_load [Ohm]: open terminals (as the R_comp/R_ext range); far above it the
#: electrical pole -R/L_i is so fast that the per-step update loses the energy audit
R_LOAD_MAX = 1.0e9
#: largest |v| [m/s] accepted, and largest pulley-rim speed |u| of the state: no
#: suspension moves at 100 m/s (a 300 km/h impact is 83 m/s); km/s is a diverging loop
V_MAX = 100.0
#: largest |F| [N] of the state: a motorcycle absorber carries kilonewtons (200 kg at
#: 50 g is 1e5 N); meganewtons are a diverging loop
F_MAX = 1.0e6
#: largest v_bus [V] accepted: the bridge feeds a 12..48 V bus; 1 kV is beyond its class
V_BUS_MAX = 1.0e3
#: x [m] accepted: full extension 0 to full compression ``stroke`` (at most 1 m), and at
#: most 1 m past either end stop (a real stop gives way millimetres; without stops,
#: k_stop = 0, a metre past the stroke is a diverging coupling)
X_PAST = 1.0
X_MIN, X_MAX = -X_PAST, 1.0 + X_PAST
#: a communication step longer than H_REFUSE h_warn is refused (fmi2Discard). The inputs
#: are held over a step (x along its first-order hold, v, R_load, v_bus constant): a
#: host stepping 10x past the validated coupling step is sampling the stroke too coarsely
#: (FMPy's simulate_fmu steps at its output_interval: 0.25 s gave E_mech = 221 J for 12 J),
#: and a warning would reach it only with logging on. A run whose inputs really are
#: constant over long steps raises h_warn (up to 10 s). A step is compared with the limit
#: to TIME_RTOL, as the communication point is: FMPy's 0.02 s steps are t_(k+1) - t_k
H_REFUSE = 10.0


VARIABLES = (
    Var("x", "input", "m", "stroke: compression from full extension (0 extended, stroke compressed)", 0.02,
        display_unit="mm", lo=X_MIN, hi=X_MAX,
        reason="at most 1 m past the end stops, and stroke <= 1 m"),
    Var("v", "input", "m/s", "stroke velocity dx/dt, compression positive", 0.0, lo=-V_MAX, hi=V_MAX,
        reason="no suspension moves at 100 m/s"),
    Var("R_load", "input", "Ohm", "external load resistance (load_mode 1), > 0; 1e9 is an open circuit",
        5.0, lo=0.0, hi=R_LOAD_MAX),
    Var("v_bus", "input", "V", "DC-bus voltage behind the bridge rectifier (load_mode 2)", 12.0, lo=0.0,
        hi=V_BUS_MAX),
    Var("F", "output", "N", "force on the mounts, > 0 pushing them apart (see output_mode)",
        getter=physics_attr("F_out")),
    Var("F_end", "output", "N", "force on the mounts at the end of the step", getter=physics_attr("F_end")),
    Var("F_mean", "output", "N", "force on the mounts averaged over the last step",
        getter=physics_attr("F_mean")),
    Var("F_stop", "output", "N", "end-stop part of F at the end of the step", getter=physics_attr("F_stop")),
    Var("omega_gen", "output", "rad/s", "generator shaft speed (> 0 while compressing)",
        getter=of_physics(lambda a: a.G * a.u)),
    Var("u_gen", "output", "V", "generator terminal voltage",
        getter=of_physics(lambda a: a.terminal_voltage())),
    Var("i_gen", "output", "A", "generator current (> 0 while compressing)", getter=physics_attr("i")),
    Var("i_dc", "output", "A", "rectified current into the DC bus (load_mode 2, >= 0)",
        getter=of_physics(lambda a: abs(a.i) if a.mode == 2 else 0.0)),
    Var("P_elec", "output", "W", "electrical power to the load or bus, mean over the last step",
        getter=physics_attr("P_elec")),
    Var("P_mech", "output", "W", "mechanical power absorbed (F*v), mean over the last step",
        getter=physics_attr("P_mech")),
    Var("E_mech", "output", "J", "mechanical energy absorbed since start", getter=physics_attr("E_mech")),
    Var("E_elec", "output", "J", "electrical energy delivered since start", getter=physics_attr("E_elec")),
    Var("E_loss", "output", "J", "energy dissipated since start (gears, friction, copper, diodes, belt, stops)",
        getter=of_physics(lambda a: a.loss_energy())),
    Var("E_stored", "output", "J", "energy stored now (kinetic, belt, inductance, stops) less at start",
        getter=of_physics(lambda a: a.stored_energy() - a.E_stored0)),
    Var("E_gear", "output", "J", "gear-train loss since start", getter=physics_attr("E_gear")),
    Var("E_fric", "output", "J", "friction loss since start", getter=physics_attr("E_fric")),
    Var("E_copper", "output", "J", "generator copper loss since start", getter=physics_attr("E_copper")),
    Var("d_belt", "output", "m", "belt stretch (clamp minus pulley rim travel)", getter=physics_attr("d"),
        display_unit="mm"),
    Var("stop_hits", "output", "1", "number of excursions out of the stroke", getter=physics_attr("stop_hits"),
        kind="integer"),
    Var("m_eq", "calculatedParameter", "kg", "equivalent mass, eq. (4) (plus idler pulley)",
        getter=of_parameters(drivetrain.m_eq)),
    Var("c_eq_comp", "calculatedParameter", "N.s/m", "equivalent damping in compression, eq. (5) with R_comp",
        getter=of_parameters(lambda p: generator.c_eq(p, p["R_comp"]))),
    Var("c_eq_ext", "calculatedParameter", "N.s/m", "equivalent damping in extension, eq. (5) with R_ext",
        getter=of_parameters(lambda p: generator.c_eq(p, p["R_ext"]))),
)


def _rim_limit(sign):
    return lambda p: sign * V_MAX * drivetrain.gear_ratio(p["r_pp"], p["k_ec"], p["k_mul"])


_FORCE = "a motorcycle absorber carries kilonewtons; meganewtons are a diverging coupling"
#: coupling: every bound is one a host loop overshooting leaves (the inputs are bounded,
#: so only a step too long for the coupling through the belt makes meganewtons or a
#: 100 m/s rim; x_end = x + v h leaves only by v h > 1 m, a step too long for v)
ENVELOPE = (
    Bound("F", "N", -F_MAX, F_MAX, _FORCE, coupling=True),
    Bound("F_end", "N", -F_MAX, F_MAX, _FORCE, coupling=True),
    Bound("F_mean", "N", -F_MAX, F_MAX, _FORCE, coupling=True),
    Bound("omega_gen", "rad/s", _rim_limit(-1.0), _rim_limit(1.0),
          "the pulley rim at more than 100 m/s: a diverging coupling", text="[-100 G, 100 G] rad/s", coupling=True),
    Bound("x_end", "m", -2.0 * X_PAST, lambda p: p["stroke"] + 2.0 * X_PAST,
          "the stroke at the end of the step's hold x + v h, 2 m past an end stop",
          getter=lambda s: s.physics.x, text="[-2, stroke + 2] m", coupling=True),
)


class SpEhsa(PhysicsSlave):
    """SP-EHSA shock absorber (Section II-V of the paper), FMI 2.0 co-simulation."""

    author = "sp-ehsa project"
    description = ("SP-EHSA energy-harvesting motorcycle shock absorber: belt, bevel, 13.5:1 "
                   "planetary, DC generator on a resistive load or a bridge onto a DC bus")
    license = "MIT"
    version = "0.1.0"
    TABLE = TABLE
    VARIABLES = VARIABLES
    STATE = Absorber.STATE
    ENVELOPE = ENVELOPE
    SUBSTEP = "h_max"
    CROSS_CHECK = staticmethod(cross_check)
    # model-description metadata (harness/model_description.py writes it; each claim is
    # checked by experiment in tests/test_model_description.py).
    #: 1 ms steps: h_max, and within h_warn (coupling through the belt is validated to 2 ms);
    #: 1 s: the drivetrain settles within 0.1 s (m_eq / c_eq about 15 ms), and FMPy's
    #: simulate_fmu steps at the step size only up to 1000 steps (then it doubles it)
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1e-3)
    #: every output is computed by doStep: none changes with an input set after it
    FEEDTHROUGH = {}
    _TRANSMISSION = ("r_pp", "k_ec", "k_mul", "eta_pp", "eta_ec", "eta_mul")
    INITIAL_DEPENDENCIES = {
        **dict.fromkeys(("E_mech", "E_elec", "E_loss", "E_stored", "E_gear", "E_fric", "E_copper"), ()),
        "m_eq": _TRANSMISSION + ("r_pl", "J_pl", "J_pp", "J_ec", "J_mul", "J_gen"),
        "c_eq_comp": _TRANSMISSION + ("K_gen", "K_i", "R_i", "L_i", "R_comp"),
        "c_eq_ext": _TRANSMISSION + ("K_gen", "K_i", "R_i", "L_i", "R_ext"),
    }

    _INPUTS = {v.name: v for v in VARIABLES if v.causality == "input"}

    def make_physics(self, params):
        a = Absorber(params)
        a.start(self.x, self.v, self.R_load, self.v_bus)
        return a

    def _arm(self, physics):
        super()._arm(physics)
        p = physics.p
        # the fast path's constants: the longest step it takes, the rim speed bound
        self._h_fast = min(p["h_warn"], MAX_SUBSTEPS * physics.h_max)
        self._u_max = V_MAX * physics.G

    def substep(self):
        """The absorber's internal substep [s]: h_max, or shorter where the belt mode
        needs it (``absorber.BELT_RESOLVE``)."""
        return self.physics.h_max

    def check_state(self, a):
        # the audit closes to 0.1 % (a few % with end stops and open terminals): 10 %
        # refuses only books no run can reach
        E = a.E
        stored = a.stored_energy() - a.E_stored0
        loss = a.loss_energy()
        for name in ("steps", "stop_hits"):
            if getattr(a, name) < 0:
                return out_of_range(f"state {name}", repr(getattr(a, name)), "1", range_text(0, _INF),
                                    "a count since start")
        return fmu_state.check_books(E, ("elec", "fric", "copper", "diode", "belt", "stop"),
                                     E["mech"] - E["elec"] - loss - stored,
                                     abs(E["mech"]) + E["elec"] + abs(loss) + abs(stored), 0.1)

    def check_call(self, current_time, step_size):
        reason = super().check_call(current_time, step_size)
        if reason is None:
            h_warn = self.physics.p["h_warn"]
            if step_size > H_REFUSE * h_warn * (1.0 + TIME_RTOL):     # hosts' t_(k+1) - t_k: a few ulps
                return (f"communication step {step_size!r} s exceeds {H_REFUSE:g} h_warn = {H_REFUSE * h_warn:g} s:"
                        " the inputs are held over a step, so a stroke moving within it is lost; shorten the step"
                        " (FMPy simulate_fmu steps at output_interval), or raise h_warn if the inputs are"
                        " constant over the step")
        return reason

    def check_inputs(self):
        """None, or the reason the first bad input is refused: x within 1 m of the end
        stops, |v| <= V_MAX, and R_load (load_mode 1) or v_bus (load_mode 2) in range.
        The one input check of both doStep paths (and of the start values): the common
        case is one chained test; only a refusal builds the reason."""
        x, v, lm = self.x, self.v, self.load_mode
        try:
            if (-X_PAST <= x <= self.stroke + X_PAST and -V_MAX <= v <= V_MAX
                    and (lm == 0 or (lm == 1 and 0.0 < self.R_load <= R_LOAD_MAX)
                         or (lm == 2 and 0.0 <= self.v_bus <= V_BUS_MAX))):
                return None
        except TypeError:           # not a number: named below
            pass
        return self._input_reason()

    def _input_reason(self):
        """check_inputs' reasons, case by case (None if there is none: then the chained
        test and this agree, which tests/test_sp_ehsa_regimes.py checks)."""
        for name in ("x", "v"):
            var = self._INPUTS[name]
            reason = var.check(getattr(self, name))
            if reason:
                return reason
        stroke = self.stroke if self.physics is None else self.physics.p["stroke"]
        if not -X_PAST <= self.x <= stroke + X_PAST:
            return out_of_range("input x", repr(self.x), "m", range_text(-X_PAST, stroke + X_PAST),
                                f"more than {X_PAST:g} m past an end stop: [{-X_PAST:g}, stroke + {X_PAST:g}] m;"
                                " a diverging coupling?")
        if self.load_mode == 1 and not (0.0 < self.R_load <= R_LOAD_MAX):
            return out_of_range("input R_load", repr(self.R_load), "Ohm", range_text(0.0, R_LOAD_MAX, lo_open=True),
                                f"load_mode 1; {R_LOAD_MAX:g} Ohm is an open circuit")
        if self.load_mode == 2 and not (0.0 <= self.v_bus <= V_BUS_MAX):
            return out_of_range("input v_bus", repr(self.v_bus), "V", range_text(0.0, V_BUS_MAX), "load_mode 2")
        return None

    def do_step(self, current_time, step_size):
        # the common case in one test; anything unusual takes the checked path. The
        # STATE of an Absorber is numbers only (no container), so the snapshot is the
        # attrgetter's tuple as it is.
        ph = self.physics
        if ph is not None and 0.0 < step_size <= self._h_fast and not self._terminated:
            t = self._t
            tol = TIME_RTOL * (t if t > step_size else step_size)
            if -tol <= current_time - t <= tol and self.check_inputs() is None:
                saved = self._snap(ph)
                try:
                    msgs = ph.step(self.x, self.v, self.R_load, self.v_bus, step_size)
                except Exception:       # noqa: BLE001 -- refused below, with the reason
                    return self._guarded_refusal(current_time, step_size, saved)
                um = self._u_max
                if (-F_MAX <= ph.F_out <= F_MAX and -F_MAX <= ph.F_end <= F_MAX and -F_MAX <= ph.F_mean <= F_MAX
                        and -um <= ph.u <= um and -_INF < ph.d + ph.i + ph.E_mech + ph.E_elec < _INF):
                    self._t = current_time + step_size
                    if msgs:
                        for msg in msgs:
                            self.log(msg, Fmi2Status.warning)
                    return True
                return self.refuse_step(current_time, step_size, saved)
        return super().do_step(current_time, step_size)

    def _guarded_refusal(self, current_time, step_size, saved):
        # the step raised: put the state back and take the checked path, which
        # refuses it with the exception named
        self.restore(saved)
        return super().do_step(current_time, step_size)

    def physics_step(self, t, h):
        if h > self.h_warn:
            self.warn_once("h_warn", f"communication step {h:g} s exceeds h_warn = {self.h_warn:g} s: "
                                     "coupling through the belt (k_c) is validated up to h_warn")
        return self.physics.step(self.x, self.v, self.R_load, self.v_bus, h)

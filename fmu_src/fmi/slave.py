"""The thin FMI layer every slave shares: declare variables from tables (with units
and descriptions), refuse bad parameters, inputs, call sequences and diverging states
with a message, and save the full internal state.

A slave subclasses ``PhysicsSlave`` and provides:

- ``TABLE``: the parameter table (``params_table.Param``), declared as parameters;
- ``CROSS_CHECK``: the rules between parameters, ``cross_check(p) -> list of reasons``
  (one line each, naming the parameters and values; empty if ``p`` is admissible), a
  function of the FMU's physics or params module, declared as
  ``staticmethod(cross_check)``; it sees every value inside its own range;
- ``VARIABLES``: inputs, outputs and calculated parameters (``Var``; the getters of
  outputs and calculated parameters from ``fmi.getters``);
- ``make_physics(params)``: build the physics object from validated parameters;
- ``physics_step(t, h)``: advance it; return a list of warning texts;
- ``check_inputs()``: None or a one-line reason naming a bad input (by default each
  input against its declared range: the test is ``input_reader``'s, which a fast path
  calls too, and ``Var.check`` words the reason);
- ``STATE``: attribute names of the physics object that make up its state (the physics
  class declares them, e.g. ``Motorcycle.STATE``; a blob's lists come back in the
  containers the physics holds, ``fmi.state.like``);
- ``ENVELOPE``: ``fmi.envelope.Bound`` records, the physical envelope of the state;
- ``SUBSTEP``: the name of the parameter that bounds the internal substep, if any
  (a communication step needing more than ``MAX_SUBSTEPS`` of them is refused).

The slave's module declares ``PACKAGES``: the fmu_src packages its FMU ships (the
build, ``harness.build``, reads it).

The rules every call follows (docs/hosts.md, "Error rules"):

- No exception reaches pythonfmu where a return value can carry the refusal: doStep
  returns False (fmi2Discard) with an fmi2Error message; getters return a value.
  Where only an exception can refuse (exitInitializationMode, setFMUstate, an unknown
  value reference), ``fmi.refusal.refuse`` raises it so that the host survives.
- A refused doStep leaves the FMU exactly as it was: the STATE attributes are saved
  before the step and put back, and the FMU's time does not advance.
- Value references are the declaration order, append-only: ``declarations()``.
"""

import math
import operator

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Integer, Real

from . import state as fmu_state
from ..params_table import out_of_range, range_text
from .binary_exit import release_at_exit
from .envelope import COUPLING_ADVICE, violation
from .find_class import hold_for_find_class
from .references import declaration_order
from .refusal import Refused, refuse

_CAUSALITY = {
    "input": Fmi2Causality.input,
    "output": Fmi2Causality.output,
    "parameter": Fmi2Causality.parameter,
    "calculatedParameter": Fmi2Causality.calculatedParameter,
}

#: the communication point of doStep must be the FMU's time to within this fraction of
#: max(|t|, h): hosts compute t_k + h and t_(k+1) separately (libcosim: integer
#: nanoseconds), which differ by a few ulps; a step that goes back or skips is refused
TIME_RTOL = 1.0e-9
#: most internal substeps one communication step may take (a few seconds of CPU at
#: about 20 us each): a longer step is refused, its cost would be unbounded
MAX_SUBSTEPS = 100_000


class Var:
    """A non-parameter variable: name, causality, unit, description, start, getter.

    ``getter`` is a function of the slave returning the value (outputs and
    calculated parameters); inputs are plain attributes of the slave. ``lo``/``hi``
    (inclusive; infinite: none) go into the model description as min/max, so a host
    can see the range the slave accepts (the slave checks it itself). ``display_unit``
    and ``items`` are model-description metadata, as for ``params_table.Param``.
    ``release``: 0 for the variables of the first release; a variable added later gets
    the next release number and its value reference after all earlier ones.
    """

    __slots__ = ("name", "causality", "unit", "description", "start", "getter", "kind", "lo", "hi",
                 "display_unit", "items", "release", "reason")

    def __init__(self, name, causality, unit, description, start=None, getter=None, kind="real",
                 lo=-math.inf, hi=math.inf, display_unit=None, items=None, release=0, reason=None):
        self.name = name
        self.causality = causality
        self.unit = unit
        self.description = description
        self.start = start
        self.getter = getter
        self.kind = kind
        self.lo = lo
        self.hi = hi
        self.display_unit = display_unit
        self.items = tuple(items) if items is not None else None
        self.release = release
        self.reason = reason

    def check(self, value):
        """None if the input ``value`` is a finite number in [lo, hi], else the reason."""
        if not (isinstance(value, (int, float)) and math.isfinite(value)):
            return f"input {self.name} = {value!r} {self.unit} is not finite"
        if not self.lo <= value <= self.hi:
            return out_of_range(f"input {self.name}", repr(value), self.unit, range_text(self.lo, self.hi),
                                self.reason)
        return None


def input_reader(variables):
    """f(slave) -> the values of the inputs among ``variables`` (in declaration order)
    when every one is a finite number inside its declared [lo, hi], else None.

    The one test of the declared input ranges: check_inputs accepts by it and a slave's
    fast path calls it, so both accept exactly the same inputs. Compiled from the
    declarations into one straight-line function: the bounds are literals, a chained
    comparison per input, which also refuses NaN; an infinite bound is a strict one, so
    an infinity is refused; anything that is not a number (a comparison that raises
    TypeError) is refused too. For Motorcycle4Dof's five inputs a call is 3.2 k
    instructions, a loop over the declarations 6.8 k (callgrind); its doStep costs
    132.8 k against 131.9 k with the comparisons written out in it (class B road, oil
    damper: benchmarks/bench_vehicle.py --do-step)."""
    inputs = [v for v in variables if v.causality == "input"]
    names = [f"x{k}" for k in range(len(inputs))]
    tests = []
    for n, v in zip(names, inputs):
        if not v.name.isidentifier():
            raise ValueError(f"input name {v.name!r} is not an identifier")
        lo = f"{v.lo!r} <= " if math.isfinite(v.lo) else "-inf < "
        hi = f" <= {v.hi!r}" if math.isfinite(v.hi) else " < inf"
        tests.append(f"{lo}{n}{hi}")
    values = "".join(f"{n}, " for n in names)
    code = (f"def read_inputs(s):\n"
            f"    {values}= {''.join(f's.{v.name}, ' for v in inputs)}\n"
            f"    try:\n"
            f"        if {' and '.join(tests)}:\n"
            f"            return ({values})\n"
            f"    except TypeError:\n"
            f"        pass\n"
            f"    return None\n") if inputs else "def read_inputs(s):\n    return ()\n"
    scope = {"inf": math.inf}
    exec(compile(code, "<input_reader>", "exec"), scope)
    return scope["read_inputs"]


def _safe_getter(slave, var):
    """A getter that never raises: a value that cannot be computed (a calculated
    parameter of parameters out of range, before initialisation) reads as NaN (0 for
    an integer), with one fmi2Error message naming it."""
    getter = var.getter
    fallback = 0 if var.kind == "integer" else math.nan

    def get():
        try:
            return getter(slave)
        except Exception as e:      # noqa: BLE001 -- a getter must return a value
            slave.warn_once(("getter", var.name), f"{var.name} cannot be computed ({type(e).__name__}: {e});"
                                                  f" it reads {fallback!r}", Fmi2Status.error)
            return fallback
    return get


class PhysicsSlave(Fmi2Slave):
    """Base of every slave: the FMI glue, no physics."""

    TABLE = ()
    VARIABLES = ()
    STATE = ()
    ENVELOPE = ()
    SUBSTEP = None
    CROSS_CHECK = None

    def __init_subclass__(cls, **kwargs):
        """A slave class is made: at an import, or in pythonfmu's re-run of its module
        at every instantiation, whose release of the module's dictionary this balances
        (``fmi.find_class``)."""
        super().__init_subclass__(**kwargs)
        hold_for_find_class(cls)

    @classmethod
    def declarations(cls):
        """Parameters and variables in value-reference order (``declaration_order``)."""
        return declaration_order(cls.TABLE, cls.VARIABLES)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.physics = None
        self.start_time = 0.0
        self._t = 0.0
        self._warned = set()
        self._terminated = False       # after terminate: no doStep (FMI 2.0 state machine)
        self._bounds = ()
        self._snap = operator.attrgetter(*self.STATE) if self.STATE else None
        cls = type(self)
        if "_read_inputs" not in cls.__dict__:
            cls._read_inputs = staticmethod(input_reader(cls.VARIABLES))
        self._copied = ()
        self._fmu_guid = fmu_state.model_guid(self.resources)
        release_at_exit(self.resources)
        params = {p.name for p in self.TABLE}
        for decl in self.declarations():
            cls = Integer if decl.kind == "integer" else Real
            if decl.name in params:
                setattr(self, decl.name, decl.value)
                v = cls(decl.name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                        description=f"{decl.description} [{decl.unit}]")
            elif decl.causality == "input":
                setattr(self, decl.name, decl.start)
                v = cls(decl.name, causality=Fmi2Causality.input,
                        variability=Fmi2Variability.continuous if decl.kind == "real"
                        else Fmi2Variability.discrete,
                        description=decl.description)
            else:
                variability = (Fmi2Variability.fixed if decl.causality == "calculatedParameter"
                               else (Fmi2Variability.continuous if decl.kind == "real"
                                     else Fmi2Variability.discrete))
                v = cls(decl.name, causality=_CAUSALITY[decl.causality], variability=variability,
                        description=decl.description, getter=_safe_getter(self, decl))
            self.register_variable(v)

    # -------------------------------------------------------------- metadata
    @classmethod
    def variable_units(cls):
        """name -> (unit, min, max) of every variable, for the build."""
        return {d.name: (d.unit, d.lo, d.hi) for d in cls.declarations()}

    # -------------------------------------------------------------- lifecycle
    def parameters(self):
        """Current parameter values as a mapping."""
        return {p.name: getattr(self, p.name) for p in self.TABLE}

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        start = float(start_time)
        if not math.isfinite(start):
            self._fail(f"setupExperiment: start time = {start_time!r} s refused: must be finite")
        self.start_time = start

    def _fail(self, text):
        """Log ``text`` at fmi2Error and refuse the call (fmi2Fatal, host kept alive)."""
        self.log(text, Fmi2Status.error)
        refuse(self, text)

    def exit_initialization_mode(self):
        params = self.parameters()
        problems = [r for r in (p.check(params[p.name]) for p in self.TABLE) if r]
        if not problems:  # cross-checks assume every value is in its range
            problems = self.check_parameters(params)
        if problems:
            self._fail(f"parameters refused: {'; '.join(problems)}")
        reason = self.check_inputs()
        if reason:
            self._fail(f"start values refused: {reason}")
        try:
            physics = self.make_physics(params)
        except Exception as e:          # noqa: BLE001 -- never a bare traceback to the host
            self._fail(f"initialisation failed with these parameters ({type(e).__name__}: {e})")
        try:
            self._arm(physics)
            found = self._diverged()
            reason = found[0] if found else None
        except Exception as e:          # noqa: BLE001
            reason = f"{type(e).__name__}: {e}"
        if reason:
            self.physics = None
            self._fail(f"initial state refused: {reason}")

    def _arm(self, physics):
        """Install a physics object: the envelope for its parameters, the snapshot."""
        self.physics = physics
        self._bounds = self.resolve_envelope(physics.p if hasattr(physics, "p") else self.parameters())
        values = self._snap(physics) if self._snap is not None else ()
        if len(self.STATE) == 1:
            values = (values,)
        self._copied = tuple(k for k, x in enumerate(values) if isinstance(x, (dict, list)))
        self._t = self.start_time

    @classmethod
    def resolve_envelope(cls, params):
        """(Bound, lo, hi) of every ENVELOPE bound for the parameter mapping ``params``."""
        getters = {v.name: v.getter for v in cls.VARIABLES}
        for b in cls.ENVELOPE:
            if b.getter is None:
                b.getter = getters[b.name]
        return tuple((b,) + b.resolve(params) for b in cls.ENVELOPE)

    def check_parameters(self, params):
        """The slave's ``CROSS_CHECK`` on ``params`` (every value already inside its
        range), as a list of reasons; a check that raises is itself the reason. Called
        wherever parameters take effect: exitInitializationMode and setFMUstate, which
        log and refuse."""
        if self.CROSS_CHECK is None:
            return []
        try:
            return list(self.CROSS_CHECK(params))
        except Exception as e:      # noqa: BLE001 -- a refusal, never a crash
            return [f"parameter check failed ({type(e).__name__}: {e})"]

    def check_inputs(self):
        """None, or the reason the first input out of its declared range is refused
        (the test is ``input_reader``'s, Var.check words the reason)."""
        if self._read_inputs(self) is not None:
            return None
        for var in self.VARIABLES:
            if var.causality == "input":
                reason = var.check(getattr(self, var.name))
                if reason:
                    return reason
        return "an input is outside its declared range"     # (Var.check agrees: tests)

    def _diverged(self):
        """``envelope.violation`` of the state: None, or (reason, coupling)."""
        return violation(self, self._bounds)

    # ------------------------------------------------------------------ stepping
    def snapshot(self):
        """The physics' STATE values (containers copied), to restore a refused step."""
        if self._snap is None:
            return ()
        values = self._snap(self.physics)
        if len(self.STATE) == 1:
            values = (values,)
        if self._copied:
            values = list(values)
            for k in self._copied:
                values[k] = _copy(values[k])
        return values

    def restore(self, values):
        """Put back a ``snapshot``."""
        ph = self.physics
        for name, value in zip(self.STATE, values):
            setattr(ph, name, _copy(value))

    def check_call(self, current_time, step_size):
        """None, or why doStep(current_time, step_size) is refused before any physics:
        not initialised, a step that is not finite and positive, a communication point
        that is not the FMU's time, a step needing more than MAX_SUBSTEPS substeps."""
        if self._terminated:
            return "doStep called after terminate"
        if self.physics is None:
            return "doStep called before a successful exitInitializationMode"
        if not (step_size > 0.0 and math.isfinite(step_size)):
            return f"communication step size = {step_size!r} s refused: must be finite and > 0"
        t = self._t
        if not abs(current_time - t) <= TIME_RTOL * max(abs(t), step_size):
            return (f"communication point {current_time!r} s is not the FMU's time {t!r} s (tolerance"
                    f" {TIME_RTOL:g} of max(|t|, h)): steps must follow each other; go back with"
                    " setFMUstate or reset")
        if self.SUBSTEP is not None:
            h_sub = self.substep()
            if step_size > MAX_SUBSTEPS * h_sub:
                return (f"communication step {step_size!r} s needs {math.ceil(step_size / h_sub):.4g} internal"
                        f" substeps of {h_sub:g} s ({self.SUBSTEP}), more than {MAX_SUBSTEPS}: shorten the step")
        return None

    def substep(self):
        """The internal substep [s] a communication step is divided into."""
        return self.physics.p[self.SUBSTEP]

    def do_step(self, current_time, step_size):
        reason = self.check_call(current_time, step_size)
        if reason is None:
            reason = self.check_inputs()
        if reason:
            self.log(f"doStep at t = {current_time!r} s refused: {reason}", Fmi2Status.error)
            return False
        return self._guarded_step(current_time, step_size)

    def _guarded_step(self, current_time, step_size):
        """physics_step with the state saved, the envelope checked and any exception
        turned into a refusal that leaves the state as it was."""
        saved = self.snapshot()
        warned = set(self._warned)
        try:
            msgs = self.physics_step(current_time, step_size)
            found = self._diverged()
        except Exception as e:      # noqa: BLE001 -- a refusal, never a crash
            msgs, found = (), (f"the step failed ({type(e).__name__}: {e})", False)
        if found:
            self.restore(saved)
            self._warned = warned
            self.log(_step_refusal(current_time, step_size, *found), Fmi2Status.error)
            return False
        for msg in msgs:
            self.log(msg, Fmi2Status.warning)
        self._t = current_time + step_size
        return True

    def refuse_step(self, current_time, step_size, saved):
        """The fast paths' way out: restore ``saved``, log why, return False."""
        found = self._diverged() or ("the state left its envelope", False)
        self.restore(saved)
        self.log(_step_refusal(current_time, step_size, *found), Fmi2Status.error)
        return False

    def warn_once(self, key, msg, status=Fmi2Status.warning):
        """Log a message the first time ``key`` is seen."""
        if key not in self._warned:
            self._warned.add(key)
            self.log(msg, status)

    # ----------------------------------------------------- calls without status
    def enter_initialization_mode(self):
        pass

    def terminate(self):
        """End of the run: outputs stay readable, state can still be saved; a doStep
        after it is refused (``check_call``), as the native glue's state machine does."""
        self._terminated = True

    def _lookup(self, vrs, kind):
        out = []
        for vr in vrs:
            var = self.vars.get(vr)
            if var is None or not isinstance(var, kind):
                self._fail(f"value reference {vr!r} is not a {kind.__name__} variable of {type(self).__name__}")
            out.append(var)
        return out

    def get_real(self, vrs):
        return [float(var.getter()) for var in self._lookup(vrs, Real)]

    def get_integer(self, vrs):
        out = []
        for var in self._lookup(vrs, Integer):
            value = var.getter()
            out.append(int(value) if isinstance(value, (int, bool)) or math.isfinite(value) else 0)
        return out

    def get_boolean(self, vrs):
        self._fail("this FMU has no Boolean variables")

    def get_string(self, vrs):
        self._fail("this FMU has no String variables")

    def set_real(self, vrs, values):
        self._set_all(self._lookup(vrs, Real), values)

    def set_integer(self, vrs, values):
        self._set_all(self._lookup(vrs, Integer), values)

    def _set_all(self, variables, values):
        """All or nothing: every variable is checked before any value is stored, so a
        refused call leaves every variable as it was."""
        pairs = list(zip(variables, values))
        for var, value in pairs:
            self._check_settable(var, value)
        for var, value in pairs:
            # inputs and parameters are stored as sent: their ranges are checked where a
            # status can be returned (doStep) or at exitInitializationMode
            setattr(self, var.name, value)

    def set_boolean(self, vrs, values):
        self._fail("this FMU has no Boolean variables")

    def set_string(self, vrs, values):
        self._fail("this FMU has no String variables")

    def _check_settable(self, var, value):
        """Refuse (fmi2Fatal, host kept alive) a set of ``var`` the FMU cannot take."""
        if var.causality == Fmi2Causality.parameter:
            if self.physics is not None:
                self._fail(f"parameter {var.name} cannot be set after initialisation (value {value!r}"
                           " refused): set it before exitInitializationMode, or reset")
        elif var.causality != Fmi2Causality.input:
            self._fail(f"{var.name} is an {var.causality.name} and cannot be set")

    # ------------------------------------------------------------------ state
    def _get_fmu_state(self):
        try:
            return self._state_now()
        except Exception as e:      # noqa: BLE001
            self._fail(f"getFMUstate failed ({type(e).__name__}: {e})")

    def _state_now(self):
        state = {"format": fmu_state.FORMAT, "version": fmu_state.VERSION, "model": type(self).__name__,
                 "guid": self._fmu_guid,
                 "vars": {v.name: getattr(self, v.name) for v in self.vars.values()
                          if v.causality in (Fmi2Causality.parameter, Fmi2Causality.input)},
                 "warned": sorted(k for k in self._warned if isinstance(k, str)),
                 "start_time": self.start_time, "time": self._t, "terminated": self._terminated}
        if self.physics is not None:
            state["physics"] = {name: _copy(getattr(self.physics, name)) for name in self.STATE}
        return state

    def _set_fmu_state(self, state):
        """Apply a state after checking all of it on a fresh physics object; refuse
        (fmi2Fatal, host kept alive, this instance unchanged) anything foreign or bad."""
        try:
            reason, applied = self._checked_state(state)
        except Refused:
            raise
        except Exception as e:      # noqa: BLE001
            reason, applied = f"the FMU state cannot be read ({type(e).__name__}: {e})", None
        if reason:
            self._fail(f"setFMUstate refused: {reason}; the instance is unchanged")
        vars_, warned, start_time, time, terminated, physics = applied
        for name, value in vars_.items():
            setattr(self, name, value)
        self._warned = warned
        self.start_time = start_time
        self._terminated = terminated
        if physics is None:
            self.physics = None
            self._t = start_time
        else:
            self._arm(physics)
            self._t = time

    def _checked_state(self, state):
        reason = fmu_state.check_header(state, type(self).__name__, self._fmu_guid)
        if reason:
            return reason, None
        settable = {v.name: v for v in self.vars.values()
                    if v.causality in (Fmi2Causality.parameter, Fmi2Causality.input)}
        vars_ = state.get("vars")
        if not isinstance(vars_, dict) or set(vars_) != set(settable):
            return "the FMU state does not list exactly this model's parameters and inputs", None
        table = {p.name: p for p in self.TABLE}
        for name, value in vars_.items():
            if not (isinstance(value, (int, float)) and not isinstance(value, bool)):
                return f"{name} = {value!r} in the FMU state is not a number", None
            if name in table:
                r = table[name].check(value)
                if r:
                    return f"parameter {r}", None
        warned = state.get("warned")
        if not (isinstance(warned, list) and all(isinstance(w, str) for w in warned)):
            return "the FMU state's warning list is malformed", None
        start_time, time = state.get("start_time"), state.get("time")
        for name, value in (("start_time", start_time), ("time", time)):
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                return f"{name} = {value!r} in the FMU state is not a finite number", None
        terminated = state.get("terminated")
        if not isinstance(terminated, bool):
            return f"terminated = {terminated!r} in the FMU state is not a boolean", None
        phys = state.get("physics")
        if phys is None:
            return None, (dict(vars_), set(warned), float(start_time), float(time), terminated, None)
        params = {p.name: vars_[p.name] for p in self.TABLE}
        problems = self.check_parameters(params)
        if problems:
            return "; ".join(problems), None
        if not isinstance(phys, dict) or set(phys) != set(self.STATE):
            return "the FMU state's physics entries are not this model's", None
        # build the physics the state describes beside the live one, check it whole
        saved_inputs = {n: getattr(self, n) for n in vars_ if n not in table}
        try:
            for n in saved_inputs:
                setattr(self, n, vars_[n])
            fresh = self.make_physics(params)
        finally:
            for n, value in saved_inputs.items():
                setattr(self, n, value)
        held = {name: getattr(fresh, name) for name in self.STATE}
        for name in self.STATE:
            r = fmu_state.check_like(name, held[name], phys[name])
            if r:
                return r, None
        for name in self.STATE:
            setattr(fresh, name, fmu_state.like(held[name], phys[name]))
        live = self.physics, self._bounds
        try:
            self.physics = fresh
            self._bounds = self.resolve_envelope(params)
            found = self._diverged()
        finally:
            self.physics, self._bounds = live
        if found:
            return f"its physics state is outside the envelope: {found[0]}", None
        reason = self.check_state(fresh)
        if reason:
            return reason, None
        return None, (dict(vars_), set(warned), float(start_time), float(time), terminated, fresh)

    def check_state(self, physics):
        """Hook: None, or why a physics object built from a blob is not a state this
        model can reach (negative losses, energy books that do not close)."""
        return None

    # pythonfmu calls these on the class (static): they must never raise
    @staticmethod
    def _fmu_state_to_bytes(state):
        return fmu_state.to_bytes(state)

    @staticmethod
    def _fmu_state_from_bytes(state):
        return fmu_state.from_bytes(state)


def _step_refusal(current_time, step_size, reason, coupling):
    """The message of a step refused after the physics ran (the state put back): the
    reason, and the advice to shorten the step where a diverging coupling is the
    likely cause (``envelope.Bound.coupling``; native/src/instance.c doStep)."""
    return (f"doStep at t = {current_time!r} s over h = {step_size!r} s refused: {reason}; the state is left"
            f" as it was before the step{COUPLING_ADVICE if coupling else ''}")


def _copy(value):
    if isinstance(value, dict):
        return dict(value)
    if isinstance(value, list):
        return list(value)
    return value

"""The thin FMI layer every slave shares: declare variables from tables (with units
and descriptions), refuse bad parameters and inputs with a message, and save the
full internal state.

A slave subclasses ``PhysicsSlave`` and provides:

- ``TABLE``: the parameter table (``fmi.table.Param``), declared as parameters;
- ``VARIABLES``: inputs, outputs and calculated parameters (``Var``);
- ``make_physics(params)``: build the physics object from validated parameters;
- ``physics_step(t, h)``: advance it; return a list of warning texts;
- ``check_inputs()``: return None or a one-line reason naming a bad input;
- ``STATE``: attribute names of the physics object that make up its state.
"""

import math

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Integer, Real

_CAUSALITY = {
    "input": Fmi2Causality.input,
    "output": Fmi2Causality.output,
    "parameter": Fmi2Causality.parameter,
    "calculatedParameter": Fmi2Causality.calculatedParameter,
}


class Var:
    """A non-parameter variable: name, causality, unit, description, start, getter.

    ``getter`` is a function of the slave returning the value (outputs and
    calculated parameters); inputs are plain attributes of the slave. ``lo``/``hi``
    (inclusive; infinite: none) go into the model description as min/max, so a host
    can see the range the slave accepts (the slave checks it itself). ``display_unit``
    and ``items`` are model-description metadata, as for ``fmi.table.Param``.
    """

    __slots__ = ("name", "causality", "unit", "description", "start", "getter", "kind", "lo", "hi",
                 "display_unit", "items")

    def __init__(self, name, causality, unit, description, start=None, getter=None, kind="real",
                 lo=-math.inf, hi=math.inf, display_unit=None, items=None):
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


class PhysicsSlave(Fmi2Slave):
    """Base of every slave: the FMI glue, no physics."""

    TABLE = ()
    VARIABLES = ()
    STATE = ()

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.physics = None
        self.start_time = 0.0
        self._warned = set()
        for p in self.TABLE:
            setattr(self, p.name, p.value)
            cls = Integer if p.kind == "integer" else Real
            self.register_variable(cls(p.name, causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed,
                                       description=f"{p.description} [{p.unit}]"))
        for var in self.VARIABLES:
            cls = Integer if var.kind == "integer" else Real
            if var.causality == "input":
                setattr(self, var.name, var.start)
                v = cls(var.name, causality=Fmi2Causality.input,
                        variability=Fmi2Variability.continuous if var.kind == "real"
                        else Fmi2Variability.discrete,
                        description=var.description)
            else:
                getter = var.getter
                variability = (Fmi2Variability.fixed if var.causality == "calculatedParameter"
                               else (Fmi2Variability.continuous if var.kind == "real"
                                     else Fmi2Variability.discrete))
                v = cls(var.name, causality=_CAUSALITY[var.causality], variability=variability,
                        description=var.description,
                        getter=(lambda g=getter: g(self)))
            self.register_variable(v)

    # -------------------------------------------------------------- metadata
    @classmethod
    def variable_units(cls):
        """name -> (unit, min, max) of every variable, for the build."""
        out = {}
        for p in cls.TABLE:
            out[p.name] = (p.unit, p.lo, p.hi)
        for v in cls.VARIABLES:
            out[v.name] = (v.unit, v.lo, v.hi)
        return out

    # -------------------------------------------------------------- lifecycle
    def parameters(self):
        """Current parameter values as a mapping."""
        return {p.name: getattr(self, p.name) for p in self.TABLE}

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.start_time = start_time

    def exit_initialization_mode(self):
        params = self.parameters()
        problems = [r for r in (p.check(params[p.name]) for p in self.TABLE) if r]
        if not problems:  # cross-checks assume every value is in its range
            problems = self.check_parameters(params)
        if problems:
            text = "; ".join(problems)
            # the host sees this message; pythonfmu turns the exception into fmi2Fatal
            self.log(f"parameters refused: {text}", Fmi2Status.error)
            raise ValueError(f"parameters refused: {text}")
        reason = self.check_inputs()
        if reason:
            self.log(reason, Fmi2Status.error)
            raise ValueError(reason)
        self.physics = self.make_physics(params)

    def check_parameters(self, params):
        """Cross-parameter checks beyond each range; list of reasons."""
        return []

    def do_step(self, current_time, step_size):
        if self.physics is None:
            self.log("doStep called before initialisation", Fmi2Status.error)
            return False
        if not (step_size > 0.0 and math.isfinite(step_size)):
            self.log(f"communication step size = {step_size!r} s refused: must be finite and > 0",
                     Fmi2Status.error)
            return False
        reason = self.check_inputs()
        if reason:
            self.log(f"doStep at t = {current_time:g} s refused: {reason}", Fmi2Status.error)
            return False
        for msg in self.physics_step(current_time, step_size):
            self.log(msg, Fmi2Status.warning)
        return True

    def warn_once(self, key, msg):
        """Log a warning the first time ``key`` is seen."""
        if key not in self._warned:
            self._warned.add(key)
            self.log(msg, Fmi2Status.warning)

    # ------------------------------------------------------------------ state
    def _get_fmu_state(self):
        state = {"vars": {v.name: v.getter() for v in self.vars.values()
                          if v.causality in (Fmi2Causality.parameter, Fmi2Causality.input)},
                 "warned": sorted(self._warned), "start_time": self.start_time}
        if self.physics is not None:
            state["physics"] = {name: _copy(getattr(self.physics, name)) for name in self.STATE}
        return state

    def _set_fmu_state(self, state):
        for name, value in state["vars"].items():
            setattr(self, name, value)
        self._warned = set(state["warned"])
        self.start_time = state["start_time"]
        if "physics" in state:
            self.physics = self.make_physics(self.parameters())
            for name, value in state["physics"].items():
                setattr(self.physics, name, _copy(value))
        else:
            self.physics = None


def _copy(value):
    return dict(value) if isinstance(value, dict) else value

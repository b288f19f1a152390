"""The getters of a slave's outputs and calculated parameters, built once here for
every slave: a value read from the physics object once it exists, or from the
parameters.

A ``Var.getter`` is a function of the slave. Before exitInitializationMode there is no
physics object (``slave.physics is None``): an output then reads its ``before`` value
-- a constant (0.0 unless stated), or a function of the parameter mapping (a static
value the FMU will start from, e.g. a spring preload). A calculated parameter is a
function of the parameters: those of the physics once it exists (the values it was
built with), the slave's current ones before.

Derived values that the parameters cannot give (a division by a zero set by the host
before the range checks have run) read ``invalid`` where one is given; otherwise the
error reaches ``fmi.slave``'s getter wrapper, which reads NaN and logs it once.
"""

#: the errors a function of out-of-range parameters raises (a zero divisor, the root
#: of a negative, an overflow): read as the getter's ``invalid`` value
INVALID = (ZeroDivisionError, ValueError, OverflowError)


def current_parameters(slave):
    """The parameter mapping the slave's values derive from: the physics' own once
    initialised, the slave's current parameters before."""
    return slave.physics.p if slave.physics is not None else slave.parameters()


def _before(before):
    """The pre-initialisation read of ``before``: a constant, or a function of the
    parameters whose INVALID errors read 0.0."""
    if not callable(before):
        return lambda s: before

    def get(s):
        try:
            return before(s.parameters())
        except INVALID:
            return 0.0
    return get


def physics_attr(name, before=0.0):
    """Getter of the physics attribute ``name`` (``before`` until initialised)."""
    if not callable(before):
        return lambda s: getattr(s.physics, name) if s.physics is not None else before
    pre = _before(before)
    return lambda s: getattr(s.physics, name) if s.physics is not None else pre(s)


def physics_entry(book, key, before=0.0):
    """Getter of ``physics.<book>[key]``: one term of an energy or power book (a dict),
    one component of a state tuple (``before`` until initialised)."""
    pre = _before(before)
    return lambda s: getattr(s.physics, book)[key] if s.physics is not None else pre(s)


def of_physics(fn, before=0.0):
    """Getter of ``fn(physics)`` (``before`` until initialised)."""
    pre = _before(before)
    return lambda s: fn(s.physics) if s.physics is not None else pre(s)


def of_parameters(fn, invalid=None):
    """Getter of ``fn(parameters)`` (``current_parameters``): a calculated parameter.
    ``invalid``: what it reads when the parameters cannot give it (INVALID errors);
    None lets the error through to the glue (NaN and an error message)."""
    if invalid is None:
        return lambda s: fn(current_parameters(s))

    def get(s):
        try:
            return fn(current_parameters(s))
        except INVALID:
            return invalid
    return get

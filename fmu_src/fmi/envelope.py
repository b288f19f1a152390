"""The physical envelope of a slave's state: bounds checked after every step.

A state outside its envelope (a stroke a whole stroke past the end stops, velocities
of hundreds of m/s, forces of meganewtons, a vehicle pitched over) is not physics any
more. The step is then refused (fmi2Discard) with the variable, its value and the
envelope named, and the state is left as it was before the step, so that the host
fails loudly instead of printing 1e30 -- or retries the step shorter.

Why a state leaves depends on the bound, and each bound declares it (``coupling``):
most are left by a coupled simulation diverging, usually because the host's step is
too long for the coupling, and the refusal then advises a shorter step
(``COUPLING_ADVICE``); some are left by physics the model does not cover (a pitch of
a radian is a vehicle flipping, a road too rough for it), where a shorter step is no
advice and the refusal gives none.
"""

import math


#: appended to a step refusal for a bound a diverging host coupling is the likely
#: cause of leaving (native/src/instance.c writes the same text)
COUPLING_ADVICE = " (a diverging coupling: shorten the step)"


class Bound:
    """One bound of the envelope.

    name: the output variable checked (as the host sees it).
    unit: its unit.
    lo, hi: the envelope, inclusive; a number, or a function of the parameter mapping
        (resolved once at initialisation).
    reason: one line, why a state outside is not physics (for the message and docs).
    getter: function of the slave returning the value (the output's getter if None).
    coupling: True if a diverging host coupling (a step too long for it) is the likely
        cause of a state leaving this bound: the step refusal then advises a shorter
        step; False where the model's own physics runs out (no such advice). Keyword,
        and without a default: every bound decides.
    """

    __slots__ = ("name", "unit", "lo", "hi", "reason", "getter", "text", "coupling")

    def __init__(self, name, unit, lo, hi, reason, getter=None, text=None, *, coupling):
        self.name = name
        self.unit = unit
        self.lo = lo
        self.hi = hi
        self.reason = reason
        self.getter = getter
        self.text = text
        self.coupling = bool(coupling)

    def resolve(self, params):
        """(lo, hi) as numbers for this parameter set."""
        lo = self.lo(params) if callable(self.lo) else self.lo
        hi = self.hi(params) if callable(self.hi) else self.hi
        return float(lo), float(hi)

    def range_text(self):
        """The envelope as written in the docs, e.g. "[-1e+06, 1e+06] N"."""
        if self.text is not None:
            return self.text
        return f"[{self.lo:g}, {self.hi:g}] {self.unit}"


def violation(slave, resolved):
    """The first bound of ``resolved`` ((Bound, lo, hi) triples) the slave's state
    breaks, then any output that is not finite: ``(reason, coupling)``, the reason one
    line naming the variable, its value and the envelope, ``coupling`` the bound's. A
    NaN, or a non-finite output, is a numerical failure rather than a step too long (a
    diverging loop grows over steps, through the bound, long before it overflows):
    ``coupling`` False. None if the state is inside."""
    for b, lo, hi in resolved:
        value = b.getter(slave)
        if not lo <= value <= hi:
            return (f"{b.name} = {value!r} {b.unit} left its envelope [{lo:g}, {hi:g}] {b.unit}"
                    f" ({b.reason})"), b.coupling and not math.isnan(value)
    for var in slave.VARIABLES:
        if var.causality != "output":
            continue
        value = var.getter(slave)
        if not math.isfinite(value):
            return f"{var.name} = {value!r} {var.unit} is not finite", False
    return None

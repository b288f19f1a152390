"""The physical envelope of a slave's state: bounds checked after every step.

A state outside its envelope (a stroke a whole stroke past the end stops, velocities
of hundreds of m/s, forces of meganewtons) is not physics any more: it is a coupled
simulation diverging, usually because the host's step is too long for the coupling.
The step is then refused (fmi2Discard) with the variable, its value and the envelope
named, and the state is left as it was before the step, so that the host fails loudly
instead of printing 1e30 -- or retries the step shorter.
"""

import math


class Bound:
    """One bound of the envelope.

    name: the output variable checked (as the host sees it).
    unit: its unit.
    lo, hi: the envelope, inclusive; a number, or a function of the parameter mapping
        (resolved once at initialisation).
    reason: one line, why a state outside is not physics (for the message and docs).
    getter: function of the slave returning the value (the output's getter if None).
    """

    __slots__ = ("name", "unit", "lo", "hi", "reason", "getter", "text")

    def __init__(self, name, unit, lo, hi, reason, getter=None, text=None):
        self.name = name
        self.unit = unit
        self.lo = lo
        self.hi = hi
        self.reason = reason
        self.getter = getter
        self.text = text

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
    breaks, as a one-line reason naming the variable, its value and the envelope; then
    any output that is not finite; None if the state is inside."""
    for b, lo, hi in resolved:
        value = b.getter(slave)
        if not lo <= value <= hi:
            return (f"{b.name} = {value!r} {b.unit} left its envelope [{lo:g}, {hi:g}] {b.unit}"
                    f" ({b.reason})")
    for var in slave.VARIABLES:
        if var.causality != "output":
            continue
        value = var.getter(slave)
        if not math.isfinite(value):
            return f"{var.name} = {value!r} {var.unit} is not finite"
    return None

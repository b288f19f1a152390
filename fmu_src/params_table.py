"""The parameter-table record shared by every FMU: one source of truth for the
FMU variables (start, unit, min/max, description), the README tables and the
range checks at initialisation.

A table is physics' own data (each ``params.py`` holds one), so this module sits
beside the physics packages, imports only ``math``, and ships in every FMU; the FMI
glue (``fmi/``) reads tables and is never imported by physics.
"""

import math


class Param:
    """One model parameter.

    name: FMI variable name (the paper's symbol where it has one).
    value: default value, SI units.
    unit: SI unit string as it appears in the modelDescription ("1" for dimensionless).
    description: one line, what it is.
    source: provenance; starts with "paper" (section, equation or table),
        "assumed" (with the reason and a plausible range) or "derived".
    lo, hi: the valid range; ``lo_open``/``hi_open`` make that end exclusive.
    kind: "real" or "integer".
    items: for an integer switch, one ``(name, description)`` per value from ``lo`` to
        ``hi``: an enumeration in the model description (metadata only; ``check`` and
        the value stay integers).
    display_unit: the unit a host should show the value in (a key of
        ``fmi.units.DISPLAY_UNITS`` defined on ``unit``); the value stays in ``unit``.
    release: 0 for the parameters of the first release; a parameter added later gets
        the next release number, and with it a value reference after every earlier
        variable (``fmi.references.declaration_order``), so none of those moves.
    """

    __slots__ = ("name", "value", "unit", "description", "source",
                 "lo", "hi", "lo_open", "hi_open", "kind", "items", "display_unit", "release")

    def __init__(self, name, value, unit, description, source,
                 lo=-math.inf, hi=math.inf, lo_open=False, hi_open=False, kind="real",
                 items=None, display_unit=None, release=0):
        self.name = name
        self.value = value
        self.unit = unit
        self.description = description
        self.source = source
        self.lo = lo
        self.hi = hi
        self.lo_open = lo_open
        self.hi_open = hi_open
        self.kind = kind
        self.items = tuple(items) if items is not None else None
        self.display_unit = display_unit
        self.release = release

    def check(self, value):
        """Return None if ``value`` is admissible, else a one-line reason (``out_of_range``
        for a value outside the range)."""
        if self.kind == "integer":
            if value != int(value):
                return f"{self.name} = {value!r} must be an integer"
        elif not (isinstance(value, (int, float)) and math.isfinite(value)):
            return f"{self.name} = {value!r} is not a finite number"
        if (value < self.lo) or (self.lo_open and value == self.lo) \
                or (value > self.hi) or (self.hi_open and value == self.hi):
            return out_of_range(self.name, repr(value), self.unit, self.range_text())
        return None

    def range_text(self):
        """The valid range in interval notation (``range_text``), e.g. "(0, 1]"."""
        return range_text(self.lo, self.hi, self.lo_open, self.hi_open)


def range_text(lo, hi, lo_open=False, hi_open=False):
    """An interval as every range refusal and table writes it: "[" / "]" for an end
    that is allowed, "(" / ")" for an end that is not (an infinite end is never a
    value, so always open: "(0, inf)"); the ends as ``%g`` writes them (the native
    glue formats them with C's ``%g``, the same text)."""
    left = "(" if (lo_open or lo == -math.inf) else "["
    right = ")" if (hi_open or hi == math.inf) else "]"
    return f"{left}{lo:g}, {hi:g}{right}"


def out_of_range(name, value_text, unit, allowed, why=None):
    """The one wording of a value refused for its range, by every FMU (parameters,
    inputs, FMU-state content; native/src/instance.c ``outOfRange`` writes the same):
    "NAME = VALUE UNIT is out of range RANGE (WHY)". ``value_text``: the value as the
    slave writes numbers (``repr``); ``unit`` "1" (dimensionless) is left out;
    ``allowed``: the whole allowed range, ``range_text`` or a text naming it (e.g.
    "[-1, 1.04] m"); ``why``: an optional reason for the range."""
    unit_text = "" if unit == "1" else f" {unit}"
    because = f" ({why})" if why else ""
    return f"{name} = {value_text}{unit_text} is out of range {allowed}{because}"


def check_all(table, values):
    """Check a mapping name -> value against ``table``; return the list of reasons."""
    problems = []
    for p in table:
        reason = p.check(values[p.name])
        if reason:
            problems.append(reason)
    return problems


def defaults(table):
    """Mapping name -> default value of a parameter table."""
    return {p.name: p.value for p in table}

"""modelDescription.xml of a slave, FMI 2.0 or FMI 3.0 co-simulation, from its tables.

One source of truth. A slave class (``fmu_src/<Model>.py``) declares everything a model
description says:

- ``TABLE``: the parameters (``fmu_src.params_table.Param``: name, default, unit, range,
  description, display unit, enumeration items);
- ``VARIABLES``: inputs, outputs, calculated parameters (``fmu_src.fmi.slave.Var``, the
  same fields);
- ``default_experiment`` (pythonfmu's ``DefaultExperiment``: start, stop, step size);
- ``FEEDTHROUGH``: output -> the inputs it depends on at a communication point (direct
  feedthrough); an output not named depends on no input. Absent: not declared, the
  description then omits ``dependencies`` (FMI: depends on every known);
- ``INITIAL_DEPENDENCIES``: initial unknown (output or calculated parameter) -> the knowns
  of Initialization Mode (inputs and parameters, FMI 2.0 section 2.2.8) it depends on;
  ``()`` depends on none; not named: on every known (``dependencies`` omitted);
- ``author``, ``description``, ``license``, ``version``: the model's attributes.

``variables(cls)`` resolves these into one list of ``Variable`` records; ``fmi2`` and
``fmi3`` write that list, so two descriptions of one model (the pythonfmu FMU and the
native FMI 2.0 and 3.0 FMUs) agree variable by variable (name, value reference,
causality, variability, unit, display unit, start, min/max, description) by
construction. What the caller passes is what differs between FMUs: the CoSimulation
attributes (modelIdentifier, capability flags), the log categories, the generation
tool, the GUID.

Value references are the position in ``TABLE`` then ``VARIABLES``, from 0: the order in
which ``PhysicsSlave.__init__`` registers them and pythonfmu numbers them
(``Fmi2Slave.register_variable``), so the FMUs keep the references users have connected;
``check_pythonfmu`` compares them with pythonfmu's own description on every build. FMI
3.0 adds the independent variable ``time`` at ``TIME_VALUE_REFERENCE``, outside that
range so that adding variables never moves it.

Enumerations: in FMI 3.0 a parameter with ``items`` is an ``Enumeration`` of its own
``EnumerationType`` (named after the variable; set with fmi3SetInt64, as FMI 3.0 says).
In FMI 2.0 it stays an ``Integer`` with min/max, its description naming the items:
libcosim (libcosimpy 0.0.6) ignores FMI 2.0 Enumeration variables ("FMI 2.0 Enumeration
variable type not supported, variable with name output_mode will be ignored"), which
would make the switch impossible to set there and break the SSP's parameter bindings.

Usage (the pythonfmu build, ``harness/build.py``; the native build does the same with
its own ``cosimulation`` attributes)::

    xml = fmi2(SpEhsa, {"modelIdentifier": "SpEhsa", "canGetAndSetFMUstate": True, ...})
    xml = stamp_guid(xml, entries)     # entries: every other file of the FMU, name -> bytes
"""

import hashlib
import math
import uuid
import xml.etree.ElementTree as ET
from dataclasses import dataclass

from fmu_src.fmi.references import declaration_order
from fmu_src.fmi.units import DISPLAY_UNITS, UNITS

#: the GUID / instantiationToken written until ``stamp_guid`` replaces it
PLACEHOLDER_GUID = "{00000000-0000-0000-0000-000000000000}"
#: FMI 3.0 value reference of the independent variable ``time``
TIME_VALUE_REFERENCE = 1_000_000
GENERATION_TOOL = "sp-ehsa harness/model_description.py"

_GUID_NAMESPACE = uuid.UUID("6f1c2a1e-3f0b-4b8e-9d5e-5b7e0c1d2a90")
_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass(frozen=True)
class Variable:
    """One variable as both dialects write it.

    kind: "real" or "integer" (the C/Python type); ``items`` (one (name, description) per
    value from ``min`` to ``max``) makes an integer an enumeration in FMI 3.0.
    start: None for outputs and calculated parameters; min/max: None when unbounded.
    """

    name: str
    value_reference: int
    causality: str
    variability: str
    kind: str
    unit: str
    display_unit: object
    start: object
    min: object
    max: object
    description: str
    items: object
    initial: object

    @property
    def enumeration(self):
        return self.items is not None


def _finite(x):
    return x if (x is not None and math.isfinite(x)) else None


def variables(slave_cls):
    """The slave's variables in value-reference order (``Variable`` records).

    Raises ValueError on a declaration the description cannot carry: a unit or display
    unit not in ``fmu_src/fmi/units.py``, a missing description, a duplicate name,
    enumeration items that do not cover min..max of an integer.
    """
    model = slave_cls.__name__
    out = []

    def add(decl, causality, variability, start, initial):
        kind = decl.kind
        items = getattr(decl, "items", None)
        lo, hi = _finite(decl.lo), _finite(decl.hi)
        if kind == "integer":
            lo = int(lo) if lo is not None else None
            hi = int(hi) if hi is not None else None
            start = int(start) if start is not None else None
        elif start is not None:
            start = float(start)
        var = Variable(name=decl.name, value_reference=len(out), causality=causality,
                       variability=variability, kind=kind, unit=decl.unit,
                       display_unit=getattr(decl, "display_unit", None), start=start, min=lo, max=hi,
                       description=decl.description, items=items, initial=initial)
        _check(model, var)
        out.append(var)

    params = {p.name for p in slave_cls.TABLE}
    # value-reference order: the slave's append-only declaration order
    for v in declaration_order(slave_cls.TABLE, slave_cls.VARIABLES):
        if v.name in params:
            add(v, "parameter", "fixed", v.value, None)
            continue
        moving = "continuous" if v.kind == "real" else "discrete"
        if v.causality == "input":
            add(v, "input", moving, v.start, None)
        elif v.causality == "output":
            add(v, "output", moving, None, "calculated")
        elif v.causality == "calculatedParameter":
            add(v, "calculatedParameter", "fixed", None, "calculated")
        else:
            raise ValueError(f"{model}: variable {v.name} has causality {v.causality!r}")
    names = [v.name for v in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"{model}: variable {dup[0]} is declared twice")
    return out


def _check(model, var):
    where = f"{model}: variable {var.name}"
    if not var.description:
        raise ValueError(f"{where} has no description")
    if var.kind not in ("real", "integer"):
        raise ValueError(f"{where} has kind {var.kind!r}")
    if var.unit not in UNITS:
        raise ValueError(f"{where}: unit {var.unit!r} is not in fmu_src/fmi/units.py")
    if var.display_unit is not None:
        if var.kind != "real":
            raise ValueError(f"{where}: only a real variable has a display unit")
        defined_on = DISPLAY_UNITS.get(var.display_unit, (None,))[0]
        if defined_on != var.unit:
            raise ValueError(f"{where}: display unit {var.display_unit!r} is not defined on {var.unit!r}"
                             " in fmu_src/fmi/units.py DISPLAY_UNITS")
    if var.items is not None:
        if var.kind != "integer" or var.min is None or var.max is None:
            raise ValueError(f"{where}: enumeration items need an integer with a finite range")
        if len(var.items) != var.max - var.min + 1:
            raise ValueError(f"{where}: {len(var.items)} items for the values {var.min}..{var.max}")
        item_names = [name for name, _ in var.items]
        if len(set(item_names)) != len(item_names) or not all(item_names) \
                or not all(d for _, d in var.items):
            raise ValueError(f"{where}: enumeration item names must be unique, items described")


def dependencies(slave_cls, variables_=None):
    """ModelStructure of the slave: (outputs, initial_unknowns), each a list of
    (Variable, dependencies) in value-reference order; dependencies is None (not
    declared: every known) or a tuple of the Variables it depends on.

    Outputs: on inputs (``FEEDTHROUGH``). Initial unknowns (outputs with
    initial="calculated" and calculated parameters, FMI 2.0 2.2.8): on inputs and
    parameters (``INITIAL_DEPENDENCIES``).
    """
    model = slave_cls.__name__
    vs = variables_ if variables_ is not None else variables(slave_cls)
    by_name = {v.name: v for v in vs}
    feedthrough = getattr(slave_cls, "FEEDTHROUGH", None)
    initial = getattr(slave_cls, "INITIAL_DEPENDENCIES", None) or {}

    def resolve(table, allowed, what):
        for key, names in table.items():
            if key not in by_name:
                raise ValueError(f"{model}: {what} names no variable {key!r}")
            for n in names:
                if n not in by_name or by_name[n].causality not in allowed:
                    raise ValueError(f"{model}: {what}[{key!r}] names {n!r}, which is not "
                                     f"{' or '.join(allowed)}")
        return {k: tuple(sorted((by_name[n] for n in names), key=lambda v: v.value_reference))
                for k, names in table.items()}

    ft = resolve(feedthrough or {}, ("input",), "FEEDTHROUGH")
    init = resolve(initial, ("input", "parameter"), "INITIAL_DEPENDENCIES")
    outputs = [v for v in vs if v.causality == "output"]
    unknowns = [v for v in vs if v.initial == "calculated"]
    for key in ft:
        if by_name[key].causality != "output":
            raise ValueError(f"{model}: FEEDTHROUGH names {key!r}, which is not an output")
    for key in init:
        if by_name[key].initial != "calculated":
            raise ValueError(f"{model}: INITIAL_DEPENDENCIES names {key!r}, which is not an initial unknown")
    out = [(v, (ft.get(v.name, ()) if feedthrough is not None else None)) for v in outputs]
    ini = [(v, init.get(v.name)) for v in unknowns]
    return out, ini


# ------------------------------------------------------------------ writing

def _fmt(x):
    return repr(float(x))


def _attrs(mapping):
    """XML attribute values: booleans as true/false, numbers as Python writes them."""
    out = {}
    for k, v in mapping.items():
        if v is None:
            continue
        out[k] = ("true" if v else "false") if isinstance(v, bool) else str(v)
    return out


def _root(tag_attrs, slave_cls):
    attrs = dict(tag_attrs)
    for key in ("description", "author", "version", "license", "copyright"):
        value = getattr(slave_cls, key, None)
        if isinstance(value, str):
            attrs[key] = value
    return attrs


def _unit_definitions(parent, vs, float_kind):
    used = sorted({v.unit for v in vs if v.kind == float_kind})
    if not used:
        return
    el = ET.SubElement(parent, "UnitDefinitions")
    for unit in used:
        u = ET.SubElement(el, "Unit", name=unit)
        spec = dict(UNITS[unit])
        factor = spec.pop("factor", None)
        base = {k: str(spec[k]) for k in _BASE_UNITS if k in spec}
        if factor is not None:
            base["factor"] = _fmt(factor)
        ET.SubElement(u, "BaseUnit", base)
        for name in sorted({v.display_unit for v in vs if v.unit == unit and v.display_unit}):
            ET.SubElement(u, "DisplayUnit", name=name, factor=_fmt(DISPLAY_UNITS[name][1]))


def _log_categories(parent, log_categories):
    if log_categories:
        el = ET.SubElement(parent, "LogCategories")
        for name, description in log_categories:
            ET.SubElement(el, "Category", name=name, description=description)


def _default_experiment(parent, slave_cls):
    de = getattr(slave_cls, "default_experiment", None)
    if de is None:
        return
    attrs = {"startTime": de.start_time, "stopTime": de.stop_time, "stepSize": de.step_size,
             "tolerance": de.tolerance}
    ET.SubElement(parent, "DefaultExperiment", {k: _fmt(v) for k, v in attrs.items() if v is not None})


def _cosimulation(parent, cosimulation):
    attrs = _attrs(cosimulation)
    if not attrs.get("modelIdentifier"):
        raise ValueError("the CoSimulation attributes need a modelIdentifier")
    ET.SubElement(parent, "CoSimulation", attrs)


def _bytes(root):
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def fmi2(slave_cls, cosimulation, *, guid=PLACEHOLDER_GUID, log_categories=(),
         generation_tool=GENERATION_TOOL):
    """The FMI 2.0 co-simulation modelDescription.xml of ``slave_cls`` (bytes, UTF-8).

    cosimulation: the <CoSimulation> attributes in order (modelIdentifier first;
    booleans become "true"/"false"). log_categories: (name, description) pairs.
    guid: the FMU's GUID (default: the placeholder ``stamp_guid`` replaces).
    """
    vs = variables(slave_cls)
    outputs, initial = dependencies(slave_cls, vs)
    index = {v.name: k + 1 for k, v in enumerate(vs)}
    root = ET.Element("fmiModelDescription", _root(
        {"fmiVersion": "2.0", "modelName": slave_cls.__name__, "guid": guid,
         "generationTool": generation_tool, "variableNamingConvention": "structured"}, slave_cls))
    _cosimulation(root, cosimulation)
    _unit_definitions(root, vs, "real")
    _log_categories(root, log_categories)
    _default_experiment(root, slave_cls)
    mv = ET.SubElement(root, "ModelVariables")
    for v in vs:
        sv = ET.SubElement(mv, "ScalarVariable", _attrs({
            "name": v.name, "valueReference": v.value_reference, "description": v.description,
            "causality": v.causality, "variability": v.variability, "initial": v.initial}))
        if v.kind == "real":
            ET.SubElement(sv, "Real", _attrs({
                "start": _fmt(v.start) if v.start is not None else None, "unit": v.unit,
                "displayUnit": v.display_unit, "min": _fmt(v.min) if v.min is not None else None,
                "max": _fmt(v.max) if v.max is not None else None}))
        else:
            ET.SubElement(sv, "Integer", _attrs({"start": v.start, "min": v.min, "max": v.max}))
    ms = ET.SubElement(root, "ModelStructure")
    for tag, unknowns in (("Outputs", outputs), ("InitialUnknowns", initial)):
        if unknowns:
            el = ET.SubElement(ms, tag)
            for v, deps in unknowns:
                attrs = {"index": str(index[v.name])}
                if deps is not None:
                    attrs["dependencies"] = " ".join(str(index[d.name]) for d in deps)
                ET.SubElement(el, "Unknown", attrs)
    return _bytes(root)


def fmi3(slave_cls, cosimulation, *, instantiation_token=PLACEHOLDER_GUID, log_categories=(),
         generation_tool=GENERATION_TOOL, time_value_reference=TIME_VALUE_REFERENCE):
    """The FMI 3.0 co-simulation modelDescription.xml of ``slave_cls`` (bytes, UTF-8).

    Variables are Float64 (real), Int32 (integer) or Enumeration (integer with items),
    with the same value references as ``fmi2``, plus ``time`` (independent) at
    ``time_value_reference``. ModelStructure: <Output> and <InitialUnknown> with
    dependencies by value reference. Other arguments as for ``fmi2``.
    """
    vs = variables(slave_cls)
    if any(v.value_reference == time_value_reference for v in vs):
        raise ValueError(f"time_value_reference {time_value_reference} is taken by a variable")
    outputs, initial = dependencies(slave_cls, vs)
    root = ET.Element("fmiModelDescription", _root(
        {"fmiVersion": "3.0", "modelName": slave_cls.__name__, "instantiationToken": instantiation_token,
         "generationTool": generation_tool, "variableNamingConvention": "structured"}, slave_cls))
    _cosimulation(root, cosimulation)
    _unit_definitions(root, vs, "real")
    enums = [v for v in vs if v.enumeration]
    if enums:
        td = ET.SubElement(root, "TypeDefinitions")
        for v in enums:
            et = ET.SubElement(td, "EnumerationType", name=v.name)
            for k, (name, description) in enumerate(v.items):
                ET.SubElement(et, "Item", name=name, value=str(v.min + k), description=description)
    _log_categories(root, log_categories)
    _default_experiment(root, slave_cls)
    mv = ET.SubElement(root, "ModelVariables")
    ET.SubElement(mv, "Float64", name="time", valueReference=str(time_value_reference),
                  causality="independent", variability="continuous", unit="s",
                  description="simulation time")
    for v in vs:
        common = {"name": v.name, "valueReference": v.value_reference, "description": v.description,
                  "causality": v.causality, "variability": v.variability, "initial": v.initial}
        if v.kind == "real":
            ET.SubElement(mv, "Float64", _attrs({
                **common, "start": _fmt(v.start) if v.start is not None else None, "unit": v.unit,
                "displayUnit": v.display_unit, "min": _fmt(v.min) if v.min is not None else None,
                "max": _fmt(v.max) if v.max is not None else None}))
        elif v.enumeration:
            ET.SubElement(mv, "Enumeration", _attrs({
                **common, "declaredType": v.name, "start": v.start, "min": v.min, "max": v.max}))
        else:
            ET.SubElement(mv, "Int32", _attrs({**common, "start": v.start, "min": v.min, "max": v.max}))
    ms = ET.SubElement(root, "ModelStructure")
    for tag, unknowns in (("Output", outputs), ("InitialUnknown", initial)):
        for v, deps in unknowns:
            attrs = {"valueReference": str(v.value_reference)}
            if deps is not None:
                attrs["dependencies"] = " ".join(str(d.value_reference) for d in deps)
            ET.SubElement(ms, tag, attrs)
    return _bytes(root)


# ------------------------------------------------------------------ the GUID

def content_guid(xml, entries):
    """GUID derived from the FMU's content: the description (with the placeholder) and
    every other file (name -> bytes), so it changes exactly when the FMU does."""
    h = hashlib.sha256()
    for name in sorted(entries):
        h.update(name.encode() + b"\0" + entries[name] + b"\0")
    h.update(xml)
    return "{" + str(uuid.uuid5(_GUID_NAMESPACE, h.hexdigest())) + "}"


def stamp_guid(xml, entries):
    """``xml`` (written with the placeholder GUID / instantiationToken) with the
    placeholder replaced by ``content_guid(xml, entries)``."""
    placeholder = PLACEHOLDER_GUID.encode()
    if xml.count(placeholder) != 1:
        raise ValueError("the description must hold the placeholder GUID exactly once")
    return xml.replace(placeholder, content_guid(xml, entries).encode())


# ------------------------------------------------------------------ pythonfmu

def check_pythonfmu(xml, slave_cls):
    """Raise ValueError unless pythonfmu's own description ``xml`` numbers, types and
    classifies the variables as ``variables(slave_cls)`` does (the value references
    users' connections hold)."""
    root = ET.fromstring(xml)
    theirs = [(sv.get("name"), int(sv.get("valueReference")), sv.get("causality"), sv.get("variability"),
               sv[0].tag) for sv in root.iter("ScalarVariable")]
    ours = [(v.name, v.value_reference, v.causality, v.variability, "Real" if v.kind == "real" else "Integer")
            for v in variables(slave_cls)]
    if theirs != ours:
        diff = next((a, b) for a, b in zip(theirs + [None] * len(ours), ours + [None] * len(theirs))
                    if a != b)
        raise ValueError(f"{slave_cls.__name__}: pythonfmu declares {diff[0]}, the tables {diff[1]}")

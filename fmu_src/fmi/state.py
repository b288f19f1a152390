"""The FMU state blob: what getFMUstate saves, serializeFMUstate writes, and the checks
a state must pass before setFMUstate applies any of it.

A blob is a JSON object with a header -- ``format`` (FORMAT), ``version`` (VERSION),
``model`` (the slave's model name) and ``guid`` (the GUID of the FMU's model
description) -- and the content: ``vars`` (parameters and inputs by name), ``time`` (the
next communication point), ``start_time``, ``warned``, ``terminated`` (terminate was
called: a doStep is refused) and ``physics`` (the physics object's STATE attributes,
once initialised). A blob of another model, another build
or another format is refused; so is content of the wrong type, a non-finite number, or
a parameter out of its range.
"""

import json
import math
import re
from pathlib import Path

from ..params_table import out_of_range, range_text

FORMAT = "sp-ehsa-fmu-state"
VERSION = 2          # 2: ``terminated`` added


def model_guid(resources):
    """The GUID in the model description next to the FMU's resources directory (None
    when run outside an extracted FMU)."""
    if not resources:
        return None
    try:
        text = (Path(resources).parent / "modelDescription.xml").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return None
    m = re.search(r'\bguid="([^"]*)"', text)
    return m.group(1) if m else None


def to_bytes(state):
    """The blob's bytes (UTF-8 JSON; NaN and infinities as JSON's extensions)."""
    return json.dumps(state).encode("utf-8")


def from_bytes(data):
    """The state of a blob's bytes; never raises (pythonfmu would turn an exception
    into a crash): bytes that are no JSON object come back as ``{"refused": reason}``,
    which setFMUstate refuses."""
    try:
        state = json.loads(bytes(data).decode("utf-8"))
    except (ValueError, TypeError) as e:
        return {"refused": f"the state blob ({len(data)} bytes) is not a valid FMU state: {e}"}
    if not isinstance(state, dict):
        return {"refused": f"the state blob is a JSON {type(state).__name__}, not an FMU state"}
    return state


def check_header(state, model, guid):
    """None if ``state`` carries this model's header, else the reason."""
    if not isinstance(state, dict):
        return f"the FMU state is a {type(state).__name__}, not a state of {model}"
    if "refused" in state and isinstance(state["refused"], str):
        return state["refused"]
    if state.get("format") != FORMAT or state.get("version") != VERSION:
        return (f"the FMU state has format {state.get('format')!r} version {state.get('version')!r};"
                f" {model} reads {FORMAT!r} version {VERSION}")
    if state.get("model") != model:
        return f"the FMU state belongs to model {state.get('model')!r}, not {model}"
    if guid is not None and "guid" not in state:
        return f"the FMU state carries no guid: it was not saved by this build of {model}"
    if guid is not None and state.get("guid") != guid:
        return (f"the FMU state was saved by a different build of {model} (guid {state.get('guid')!r},"
                f" this FMU {guid!r})")
    return None


def _number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def check_like(name, template, value):
    """None if ``value`` has the type and shape of ``template`` (a value the physics
    holds in that attribute) with every number finite, else the reason."""
    if isinstance(template, bool):
        ok = isinstance(value, bool)
    elif template is None or _number(template):
        # a float attribute may be None before the first step (and the reverse)
        if value is None:
            return None
        if not _number(value):
            return f"state {name} = {value!r} is not a number"
        if not math.isfinite(value):
            return f"state {name} = {value!r} is not finite"
        return None
    elif isinstance(template, dict):
        if not isinstance(value, dict) or set(value) != set(template):
            return f"state {name} does not have the entries {sorted(template)}"
        for k in template:
            r = check_like(f"{name}[{k!r}]", template[k], value[k])
            if r:
                return r
        return None
    elif isinstance(template, (list, tuple)):
        if not isinstance(value, (list, tuple)) or len(value) != len(template):
            return f"state {name} is not a sequence of {len(template)}"
        for k, (t, v) in enumerate(zip(template, value)):
            r = check_like(f"{name}[{k}]", t, v)
            if r:
                return r
        return None
    elif isinstance(template, str):
        ok = isinstance(value, str)
    else:
        ok = type(value) is type(template)
    return None if ok else f"state {name} = {value!r} has the wrong type"


def like(template, value):
    """``value``, which ``check_like(name, template, value)`` passed, in the containers
    of ``template``: the blob's JSON arrays come back as tuples where the physics holds
    tuples and as lists where it holds lists, so a physics class needs no list of which
    of its state is which; every container is new (nothing is shared with the blob)."""
    if isinstance(template, dict):
        return {k: like(template[k], v) for k, v in value.items()}
    if isinstance(template, tuple):
        return tuple(like(t, v) for t, v in zip(template, value))
    if isinstance(template, list):
        return [like(t, v) for t, v in zip(template, value)]
    return value


def check_books(energies, nonnegative, residual, scale, rtol):
    """None, or why energy books read from a blob are impossible: a term of
    ``nonnegative`` (names into the mapping ``energies``) below zero, or a ``residual``
    of the balance above ``rtol`` of ``scale`` (the books' size) plus 1 nJ."""
    for name in nonnegative:
        if energies[name] < 0.0:
            return out_of_range(f"state E_{name}", repr(energies[name]), "J", range_text(0.0, math.inf),
                                "it only ever grows from 0")
    if not abs(residual) <= rtol * scale + 1e-9:
        return (f"the state's energy books do not close: residual {residual:.6g} J of {scale:.6g} J"
                f" (more than {rtol:g})")
    return None

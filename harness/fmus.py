"""Which FMU file a run uses: one function from a model name to its path.

Every scenario, the bench, the battery pair and the SSP writer ask ``path(model)``;
a switch between FMU variants (another directory, another build) changes this module
only. ``variable`` reads a variable's declared attributes (start, min, max, unit) from
the model description, for the harness's constants that are the FMU's own limits.
"""

import functools

from harness.build import FMUS, MODELS

SPEHSA = "SpEhsa"
MOTORCYCLE = "Motorcycle4Dof"
BATTERY = "BatteryCircuit"
ROAD = "RoadProfile"


def path(model):
    """The FMU file of ``model`` (one of ``harness.build.MODELS``): fmus/<model>.fmu."""
    if model not in MODELS:
        raise KeyError(f"unknown FMU {model!r}; known: {', '.join(MODELS)}")
    return FMUS / f"{model}.fmu"


@functools.lru_cache(maxsize=None)
def model_description(model):
    """FMPy's reading of the model description of ``path(model)`` (cached per process)."""
    from fmpy import read_model_description
    return read_model_description(str(path(model)))


def variable(model, name):
    """The ``ScalarVariable`` ``name`` of ``model`` (FMPy's object: .start, .min, .max,
    .unit, ...); KeyError if the FMU has none of that name."""
    for v in model_description(model).modelVariables:
        if v.name == name:
            return v
    raise KeyError(f"{model} has no variable {name!r}")

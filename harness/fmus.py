"""Which FMU file a run uses: one function from a model name to its path.

Every scenario, the bench, the battery pair and the SSP writer ask ``path(model)``;
a switch between FMU variants changes this module only. Two variants:

- ``"python"`` (the default): the pythonfmu FMUs in fmus/<Model>.fmu, the readable
  reference;
- ``"native"``: the C FMUs of ``harness.native_build`` for the models that have one
  (``NATIVE_MODELS``: SpEhsa and BatteryCircuit, FMI 2.0 by default,
  fmus/native/fmi<2|3>/<Model>.fmu); RoadProfile and Motorcycle4Dof stay Python.

The variant is process-wide (``set_variant``, ``using``; the CLI's ``--native`` sets it).
``harness.sweep`` hands it to its worker processes with every task and puts it in every
run's key, so a run on one variant is never taken for a run on the other.

``variable`` reads a variable's declared attributes (start, min, max, unit) from the
model description, for the harness's constants that are the FMU's own limits (the two
variants declare the same ones: tests/test_native_fmu.py compares them).
"""

import contextlib
import functools

from harness.build import FMUS, MODELS

SPEHSA = "SpEhsa"
MOTORCYCLE = "Motorcycle4Dof"
BATTERY = "BatteryCircuit"
ROAD = "RoadProfile"

VARIANTS = ("python", "native")
#: the models with a native (C) FMU; the others are Python in every variant
NATIVE_MODELS = (SPEHSA, BATTERY)
NATIVE = FMUS / "native"

_variant = "python"


def variant():
    """The process's FMU variant, one of ``VARIANTS``."""
    return _variant


def set_variant(name):
    """Make ``path`` answer for variant ``name`` ("python" or "native") from now on."""
    global _variant
    if name not in VARIANTS:
        raise ValueError(f"unknown FMU variant {name!r}; known: {', '.join(VARIANTS)}")
    _variant = name


@contextlib.contextmanager
def using(name):
    """``set_variant(name)`` for the block, the previous variant restored after it."""
    prev = _variant
    set_variant(name)
    try:
        yield
    finally:
        set_variant(prev)


def native_path(model, fmi=2):
    """The native FMU of ``model`` for FMI version ``fmi`` (2 or 3)."""
    if model not in NATIVE_MODELS:
        raise KeyError(f"{model!r} has no native FMU; native: {', '.join(NATIVE_MODELS)}")
    if fmi not in (2, 3):
        raise ValueError(f"FMI version {fmi!r}: 2 or 3")
    return NATIVE / f"fmi{fmi}" / f"{model}.fmu"


def path(model):
    """The FMU file of ``model`` (one of ``harness.build.MODELS``) in the current variant:
    fmus/<model>.fmu, or fmus/native/fmi2/<model>.fmu for a native model when the
    variant is "native"."""
    if model not in MODELS:
        raise KeyError(f"unknown FMU {model!r}; known: {', '.join(MODELS)}")
    if _variant == "native" and model in NATIVE_MODELS:
        return native_path(model, 2)
    return FMUS / f"{model}.fmu"


def model_description(model):
    """FMPy's reading of the model description of ``path(model)`` (cached per file)."""
    return _read_model_description(str(path(model)))


@functools.lru_cache(maxsize=None)
def _read_model_description(filename):
    from fmpy import read_model_description
    return read_model_description(filename)


def variable(model, name):
    """The ``ScalarVariable`` ``name`` of ``model`` (FMPy's object: .start, .min, .max,
    .unit, ...); KeyError if the FMU has none of that name."""
    for v in model_description(model).modelVariables:
        if v.name == name:
            return v
    raise KeyError(f"{model} has no variable {name!r}")


class InVariant:
    """``fn`` called in FMU variant ``name``: a picklable callable that a worker process
    (spawned, or on a cluster) runs with the variant of the process that made it."""

    def __init__(self, fn, name):
        self.fn, self.name = fn, name

    def __call__(self, task):
        with using(self.name):
            return self.fn(task)

"""Shared fixtures: the committed FMUs, a sine driver over the pure physics, and the
loop that steps an FMU through sampled inputs."""

import math
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from fmu_src.sp_ehsa.absorber import Absorber
from fmu_src.sp_ehsa.params import parameter_set

ROOT = Path(__file__).resolve().parent.parent
FMUS = ROOT / "fmus"


@pytest.fixture(scope="session")
def spehsa_fmu():
    path = FMUS / "SpEhsa.fmu"
    assert path.exists(), "fmus/SpEhsa.fmu is missing: run `python -m harness build`"
    return path


def step_through(slave, inputs, outputs, h):
    """Step a ``harness.fmi_host.Slave`` once per sample of ``inputs`` ({input: values},
    all as long), each sample set before its step of h [s]. Returns {output: array of
    its value after each step}."""
    names = list(inputs)
    columns = [inputs[n] for n in names]
    inp, out = slave.port(names), slave.port(list(outputs))
    rows = np.empty((len(columns[0]), len(outputs)))
    for k in range(len(rows)):
        inp.set(tuple(c[k] for c in columns))
        slave.step(h)
        rows[k] = out.get()
    return {n: rows[:, j] for j, n in enumerate(outputs)}


def run_sine(params, amp=0.01, freq=1.0, offset=0.02, t_end=3.0, h=1e-3, R_load=5.0, v_bus=12.0,
             record=None, phase=0.0, instantaneous=False):
    """Drive the pure-Python Absorber with a sine: the chord velocity per step, or with
    ``instantaneous`` the exact x'(t_k), as a coupled vehicle model sends it.
    Returns the absorber; ``record(a, t)`` is called after each step if given."""
    a = Absorber(params)
    w = 2.0 * math.pi * freq
    n = int(round(t_end / h))
    x = [offset + amp * math.sin(w * k * h + phase) for k in range(n + 1)]
    if instantaneous:
        v = [amp * w * math.cos(w * k * h + phase) for k in range(n + 1)]
    else:
        v = [(x[k + 1] - x[k]) / h for k in range(n)]
    a.start(x[0], v[0], R_load, v_bus)
    for k in range(n):
        a.step(x[k], v[k], R_load, v_bus, h)
        if record is not None:
            record(a, (k + 1) * h)
    return a


@pytest.fixture
def motorcycle():
    return parameter_set("motorcycle")


def require_tool(*names, install="apt-get install gcc binutils"):
    """The path of the first of ``names`` on PATH. When none is there the test skips,
    except where SPEHSA_REQUIRE_TOOLS=1 (.ci/run sets it after installing them): there a
    missing tool is a failure, so a skip cannot hide what the test would find."""
    for name in names:
        path = shutil.which(name)
        if path:
            return path
    what = "/".join(names)
    if os.environ.get("SPEHSA_REQUIRE_TOOLS") == "1":
        pytest.fail(f"SPEHSA_REQUIRE_TOOLS=1 but {what} is not installed ({install})")
    pytest.skip(f"{what} is not installed ({install})")

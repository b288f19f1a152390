"""Trivial: the benchmark's baseline slave, the SpEhsa interface shape without physics.

Same base class (``fmu_src.fmi.slave.PhysicsSlave``), same build pipeline, the same
inputs (x, v, R_load, v_bus) and output F the benchmark sets and gets, a couple of
parameters (including ``load_mode``, which the benchmark sets), and the same
``check_inputs``, so that what it costs per doStep is the FMI / pythonfmu / glue
overhead alone. ``physics_step`` does nothing and returns no warnings.
"""

import math

from fmu_src.fmi.slave import PhysicsSlave, Var
from fmu_src.params_table import Param

#: no physics package: the FMU ships the shared modules only (harness/build.py reads it)
PACKAGES = ()

TABLE = (
    Param("load_mode", 0, "1", "0: R_comp/R_ext by direction, 1: R_load input, 2: bridge onto v_bus",
          "assumed (mirrors SpEhsa's parameter; no effect here)", lo=0, hi=2, kind="integer"),
    Param("gain", 1.0, "N/m", "unused stiffness-like parameter (interface shape only)",
          "assumed (benchmark placeholder)", lo=0.0),
    Param("h_max", 1.0e-3, "s", "unused largest internal substep (interface shape only)",
          "assumed (mirrors SpEhsa's parameter; no effect here)", lo=0.0, lo_open=True),
)


class _Nothing:
    """The physics object: holds nothing, does nothing."""

    F = 0.0


VARIABLES = (
    Var("x", "input", "m", "stroke: compression from full extension", 0.02),
    Var("v", "input", "m/s", "stroke velocity dx/dt, compression positive", 0.0),
    Var("R_load", "input", "Ohm", "external load resistance (unused)", 5.0),
    Var("v_bus", "input", "V", "DC-bus voltage (unused)", 12.0),
    Var("F", "output", "N", "force on the mounts (always 0)",
        getter=lambda s: s.physics.F if s.physics is not None else 0.0),
)


class Trivial(PhysicsSlave):
    """No physics: the FMI-call baseline of benchmarks/bench_step.py."""

    author = "sp-ehsa project"
    description = "Trivial baseline slave for the doStep benchmark (no physics)"
    license = "MIT"
    version = "0.1.0"
    TABLE = TABLE
    VARIABLES = VARIABLES
    STATE = ()

    def make_physics(self, params):
        return _Nothing()

    def check_inputs(self):
        # the same checks SpEhsa makes, so the glue path is identical
        for name in ("x", "v"):
            value = getattr(self, name)
            if not math.isfinite(value):
                return f"input {name} = {value!r} is not finite"
        if self.load_mode == 1 and not (self.R_load > 0.0 and math.isfinite(self.R_load)):
            return f"input R_load = {self.R_load!r} Ohm must be finite and > 0 (load_mode 1)"
        if self.load_mode == 2 and not (self.v_bus >= 0.0 and math.isfinite(self.v_bus)):
            return f"input v_bus = {self.v_bus!r} V must be finite and >= 0 (load_mode 2)"
        return None

    def physics_step(self, t, h):
        return []

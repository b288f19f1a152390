"""The bench model of the prototype: the parameters the harness's bench tests run with.

``bench_params()`` is the ``prototype`` set of SpEhsa with the generator constant
calibrated to Fig. 13 (``harness.calibration``), the paper's Coulomb friction T_cu
(SpEhsa's default, paper IV) and a backlash (0 unless asked: the paper's model has
none; ``BACKLASH`` is the value our synthetic prototype is given). ``run_test`` is the
rig's (``harness.rig``) with this model as its default.

The layers: ``harness.motion`` (waveforms) and ``harness.rig`` (the FMU on the bench)
know no calibration; ``harness.calibration`` fits the generator on the rig; this
module puts the two together. The rig's names are importable from here too.
"""

from harness import rig
from harness.calibration import calibrated_generator
from harness.motion import CORNER, OFFSET, Sine, Triangle, waveform  # noqa: F401  (the bench's waveforms)
from harness.rig import (BACKLASH, OPEN_CIRCUIT, OUTPUTS, SHORT_CIRCUIT, T_CU_PAPER, BenchRun,  # noqa: F401
                         prototype_params, simulate_samples)


def bench_params(T_cu=T_CU_PAPER, backlash=0.0, generator=None, **overrides):
    """The bench model of the prototype: the ``prototype`` set, the generator constant
    calibrated to Fig. 13 (``generator`` overrides it, e.g. ``{}`` for the datasheet
    values), Coulomb friction T_cu, backlash, then any other override."""
    if generator is None:
        generator = calibrated_generator()
    return prototype_params(generator, T_cu=T_cu, backlash=backlash, **overrides)


def run_test(kind, amplitude, frequency, R_load, params=None, cycles=3, settle=1, h=1e-3,
             offset=OFFSET, outputs=OUTPUTS, **wave_kw):
    """One bench test on the FMU (``rig.run_test``); ``params`` defaults to ``bench_params()``."""
    params = bench_params() if params is None else params
    return rig.run_test(kind, amplitude, frequency, R_load, params, cycles=cycles, settle=settle, h=h,
                        offset=offset, outputs=outputs, **wave_kw)

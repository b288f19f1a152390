"""A bench record replayed on the FMU: the record's displacement (low-passed) and load
drive SpEhsa at the record's own samples."""

import numpy as np

from harness.errors import UserError
from harness.motion import STROKE
from harness.rig import simulate_samples
from harness.signals import lowpass, mean_crossings


def test_frequency(rec):
    """The record's test frequency [Hz]: its ``frequency_Hz`` metadata, else estimated
    from the mean crossings of the displacement."""
    f = rec.number("frequency_Hz")
    if f is not None:
        return f
    n = mean_crossings(rec.x)
    if n < 2:
        raise UserError(f"{rec.name}: cannot tell the test frequency (displacement crosses its middle "
                        f"{n} times); add a '# frequency_Hz: ...' line")
    return 0.5 * n / (rec.t[-1] - rec.t[0])


def model_input(rec, cutoff=None):
    """The displacement the model is driven with: the measured one, low-passed at
    ``cutoff`` [Hz] (default 20 x the test frequency) to keep sensor noise out of the
    model's inertia and belt forces. Returns (x_in, cutoff)."""
    if cutoff is None:
        cutoff = 20.0 * test_frequency(rec)
    return lowpass(rec.t, rec.x, cutoff), cutoff


def simulate_record(rec, params, cutoff=None, outputs=("F_end", "u_gen"), x_in=None):
    """The FMU driven by a record's (low-passed) displacement and load, stepping at the
    record's samples (the internal substep h_max is raised to the sample step: the
    per-regime update is exact at any step). Returns a dict of output arrays."""
    if x_in is None:
        x_in, _ = model_input(rec, cutoff)
    h = float(np.max(np.diff(rec.t)))
    p = dict(params)
    p["h_max"] = max(p.get("h_max", 1e-3), h * (1 + 1e-9))
    p["h_warn"] = max(p.get("h_warn", 2e-3), h * 1.01)
    return simulate_samples(rec.t, np.clip(x_in, 0.0, STROKE), rec.R, p, outputs)

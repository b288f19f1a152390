"""Drive one SpEhsa instance with a prescribed stroke motion (a bench, or Fig. 5).

The stroke is given as a function x(t) (``harness.motion``), fed by ``motion.chord_hold``:
each step sends x(t_k) and the chord slope (x(t_k+1) - x(t_k))/h as v, so the FMU's
first-order hold reproduces x(t) at every communication point. Returns numpy arrays of
the requested outputs.
"""

import numpy as np

from harness import fmus
from harness.fmi_host import Slave
from harness.motion import chord_hold


def drive(motion, t_end, h, params=None, outputs=("F",), inputs=None, fmu=None, name="bench"):
    """Run SpEhsa over [0, t_end] with step h under the stroke ``motion``.

    ``inputs`` maps extra input names (R_load, v_bus) to constants. Returns a dict of
    arrays: "t" (communication points after each step), "x", "v" (the step's
    chord velocity), and each output read after each step. ``fmu`` defaults to
    ``fmus.path("SpEhsa")``.
    """
    t, x, v = chord_hold(motion, t_end, h)
    n = len(v)
    start = {"x": float(x[0]), "v": float(v[0])}
    start.update(inputs or {})
    s = Slave(fmu or fmus.path(fmus.SPEHSA), name, params=params, start_values=start)
    try:
        inp = s.port(["x", "v"])
        out = s.port(outputs)
        rec = np.empty((n, len(outputs)))
        for k in range(n):
            inp.set((x[k], v[k]))
            s.step(h)
            rec[k] = out.get()
    finally:
        s.free()
    res = {"t": t[1:], "t_mid": t[:-1] + 0.5 * h, "x": x[1:], "v": v, "x_start": x[:-1]}
    for j, name_ in enumerate(outputs):
        res[name_] = rec[:, j]
    return res

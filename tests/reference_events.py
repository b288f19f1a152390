"""Event-located integration for the independent references (reference_spehsa.py,
reference_battery.py): one regime of a piecewise-smooth ODE integrated by SciPy until
its first switching event, the event time found by root-finding on the solver's dense
output. Like the references it imports nothing of fmu_src.
"""

import numpy as np
from scipy.integrate import LSODA, Radau
from scipy.optimize import brentq

SOLVERS = {"LSODA": LSODA, "Radau": Radau}
#: brentq's own default relative tolerance
BRENT_RTOL = 4 * np.finfo(float).eps


class _Stalled(Exception):
    pass


def march(rhs, events, t0, y0, t1, outs, record, rtol, atol, jac=None, method="LSODA", event_rtol=BRENT_RTOL,
          max_evals=None, fallback=None):
    """Integrate one regime from t0 towards t1 until its first event.

    ``events``: [(g, direction, what)]: an event fires where g crosses zero in its
    direction (g(t0) on the far side of zero does not count: a switch just made); its
    time is located by brentq on the dense output to 1e-15 s and ``event_rtol``.
    ``record(t, y)`` is called at each time of ``outs`` (ascending) reached before the
    event; those times are removed from ``outs``. Returns (y, t, index of the event or
    None at t1). Should the solver use more than ``max_evals`` evaluations of ``rhs``
    (LSODA can stall on a stiff current at tight tolerances), the regime is
    integrated again from t0 with the ``fallback`` method and no limit.
    """
    budget = [max_evals if max_evals is not None else float("inf")]

    def counted(t, yy):
        budget[0] -= 1
        if budget[0] < 0:
            raise _Stalled
        return rhs(t, yy)
    pending = list(outs)
    try:
        solver = SOLVERS[method](counted, t0, y0, t1, rtol=rtol, atol=atol, jac=jac)
        g_old = [g(t0, y0) for g, _d, _w in events]
        while solver.status == "running":
            msg = solver.step()
            if solver.status == "failed":
                raise RuntimeError(f"{method}: {msg}")
            ta, tb, yb = solver.t_old, solver.t, solver.y
            sol = None
            first = None
            g_new = []
            for j, (g, direction, _what) in enumerate(events):
                gb = g(tb, yb)
                g_new.append(gb)
                if (direction > 0 and g_old[j] < 0.0 <= gb) or (direction < 0 and g_old[j] > 0.0 >= gb):
                    sol = sol or solver.dense_output()
                    ga = g(ta, sol(ta))
                    if (ga < 0.0) == (gb < 0.0):   # the interpolant already past it at ta
                        te = ta
                    else:
                        te = brentq(lambda s: g(s, sol(s)), ta, tb, xtol=1e-15, rtol=event_rtol)
                    if first is None or te < first[0]:
                        first = (te, j)
            end = first[0] if first else tb
            while pending and pending[0] <= end:
                tk = pending.pop(0)
                if tk == tb and first is None:
                    record(tk, yb.copy())
                else:
                    sol = sol or solver.dense_output()
                    record(tk, sol(tk))
            if first is not None:
                outs[:] = pending
                sol = sol or solver.dense_output()
                return sol(first[0]), first[0], first[1]
            g_old = g_new
        outs[:] = pending
        return solver.y.copy(), solver.t, None
    except _Stalled:
        return march(rhs, events, t0, y0, t1, outs, record, rtol, atol, jac, fallback, event_rtol)

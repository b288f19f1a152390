"""The friction identification of paper IV (Fig. 10): SQP on a bench record.

1. The model (bench model without backlash, as the paper's) is driven by the record's
   displacement, low-passed at 20 x the test frequency, stepping at the record's
   samples (``harness.experiments.replay``; the FMU's per-regime update is exact at
   any step, so a 50 Hz quasi-static record is a few thousand steps).
2. At quasi-static speed the force is affine in T_cu: two FMU runs (T_cu = 0 and a
   reference) give F = F0 + T_cu g, and linear least squares gives the initial guess.
3. SLSQP (scipy.optimize.minimize) on T_cu >= 0 minimises the mean squared force error
   over the samples away from the reversals (``signals.steady_mask``: there the force is
   the backlash's lost motion and impact, which the paper's model does not contain).
4. With T_cu fixed, SLSQP on f_vi >= 0 over dynamic records (Fig. 11's).

``DATA`` holds the shipped records: SYNTHETIC (made by the model with known T_cu,
backlash and noise, ``harness.synthetic``): recovering their T_cu tests the procedure,
not the model.
"""

import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from harness.bench import bench_params
from harness.bench_record import read_record
from harness.errors import UserError
from harness.experiments.replay import model_input, simulate_record
from harness.signals import steady_mask
from harness.synthetic import SYNTHETIC_RECORDS

DATA = Path(__file__).resolve().parents[2] / "data" / "bench"
PRIMARY = "SYNTHETIC_fig10_triangle_10mm_0.03Hz_10ohm_Tcu0.0327.csv"
QUASI_STATIC = [n for n in SYNTHETIC_RECORDS if n.startswith("SYNTHETIC_fig10")]
DYNAMIC = [n for n in SYNTHETIC_RECORDS if n.startswith("SYNTHETIC_fig11")]
T_REF = 0.03          # N.m, the second run of the affine initial guess
F_VI_REF = 1.0e-4     # N.m.s/rad, likewise for the viscous term


def fit_base():
    """The model the friction is fitted in: the bench model without backlash."""
    return bench_params(T_cu=0.0, backlash=0.0, f_vi=0.0)


class Fit:
    """An SQP fit of one parameter: value, FMU evaluations, objective, timing."""

    def __init__(self, name, value, init, evals, J, success, message, seconds):
        self.name, self.value, self.init, self.evals = name, value, init, evals
        self.J, self.success, self.message, self.seconds = J, success, message, seconds


class Problem:
    """Force error of the FMU against one or more records as a function of one
    parameter; every distinct value is one FMU run per record (memoised)."""

    def __init__(self, recs, base, pname, cutoff, use_mask):
        self.recs = recs
        self.base = base
        self.pname = pname
        self.inputs = [model_input(r, cutoff)[0] for r in recs]
        self.masks = [steady_mask(r.t, xi) if use_mask else np.ones(len(r), bool)
                      for r, xi in zip(recs, self.inputs)]
        self.scale = [float(np.var(r.F[m])) for r, m in zip(recs, self.masks)]
        for r, sc in zip(recs, self.scale):
            if not sc > 0.0:
                raise UserError(f"{r.name}: the force is constant over the fitted samples; "
                                "there is no friction to identify")
        self.cache = {}
        self.evals = 0

    def sims(self, value):
        """The FMU runs of every record with the parameter at ``value`` (memoised)."""
        key = float(value)
        if key not in self.cache:
            p = dict(self.base)
            p[self.pname] = key
            self.cache[key] = [simulate_record(r, p, x_in=xi, outputs=("F_end", "u_gen"))
                               for r, xi in zip(self.recs, self.inputs)]
            self.evals += len(self.recs)
        return self.cache[key]

    def J(self, value):
        """Mean over records of the masked mean squared force error / variance."""
        sims = self.sims(value)
        return float(np.mean([np.mean((s["F_end"][m] - r.F[m]) ** 2) / v
                              for s, r, m, v in zip(sims, self.recs, self.masks, self.scale)]))

    def affine_guess(self, ref):
        """LS solution of F = F0 + value * g, g from the runs at 0 and ref (kept as the
        sensitivity for the gradient)."""
        num = den = 0.0
        self.g = []
        for s0, s1, r, m, v in zip(self.sims(0.0), self.sims(ref), self.recs, self.masks, self.scale):
            g = (s1["F_end"][m] - s0["F_end"][m]) / ref
            self.g.append(g)
            e = r.F[m] - s0["F_end"][m]
            num += float(g @ e) / (v * m.sum())
            den += float(g @ g) / (v * m.sum())
        return max(num / den, 0.0) if den > 0 else ref

    def dJ(self, value):
        """dJ/dvalue with the sensitivity g of the affine runs: exact where the force is
        affine in the parameter (quasi-static sliding), so no finite differences."""
        sims = self.sims(value)
        return float(np.mean([2.0 * float(g @ (s["F_end"][m] - r.F[m])) / (v * m.sum())
                              for g, s, r, m, v in zip(self.g, sims, self.recs, self.masks, self.scale)]))


def sqp(prob, ref, upper, guess=True):
    """SLSQP on ``prob``'s parameter in [0, upper], scaled by ``ref``, from the affine
    least-squares guess (or from ``ref`` when ``guess`` is False). Returns a ``Fit``."""
    t0 = time.perf_counter()
    init = prob.affine_guess(ref)
    if not guess:
        init = ref                   # start SLSQP from the reference value instead
    s0 = init / ref if init > 0 else 1.0
    res = minimize(lambda s: prob.J(s[0] * ref), [s0], jac=lambda s: np.array([prob.dJ(s[0] * ref) * ref]),
                   method="SLSQP", bounds=[(0.0, upper / ref)], options={"ftol": 1e-10, "maxiter": 30})
    value = float(res.x[0] * ref)
    return Fit(prob.pname, value, init, prob.evals, prob.J(value), bool(res.success), str(res.message),
               time.perf_counter() - t0)


def identify_coulomb(rec, cutoff=None, mask=True, base=None, guess=True):
    """SQP fit of T_cu to a quasi-static record. Returns (Fit, problem). ``guess``
    False starts SLSQP at T_REF rather than at the affine least-squares value."""
    prob = Problem([rec], fit_base() if base is None else base, "T_cu", cutoff, mask)
    return sqp(prob, T_REF, 1.0, guess), prob


def identify_viscous(recs, T_cu, cutoff=None, mask=True, base=None):
    """SQP fit of f_vi to dynamic records with T_cu fixed. Returns (Fit, problem)."""
    b = dict(fit_base() if base is None else base, T_cu=T_cu)
    prob = Problem(recs, b, "f_vi", cutoff, mask)
    return sqp(prob, F_VI_REF, 1.0e-2), prob


def truth(rec, key="T_cu"):
    """The known value of a synthetic record (its truth_* metadata), else None."""
    return rec.number(f"truth_{key}") if rec.synthetic else None


def records(paths=None, default=QUASI_STATIC):
    """The bench records at ``paths``, or the shipped ones named in ``default``."""
    paths = paths or [DATA / n for n in default]
    return [read_record(p) for p in paths]


def primary_T_cu():
    """T_cu by the procedure on the shipped quasi-static record (truth: the paper's value)."""
    fit, _ = identify_coulomb(read_record(DATA / PRIMARY))
    return fit.value

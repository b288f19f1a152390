"""Calibration of the prototype's generator to Fig. 13 (the only prototype powers the
paper gives).

What is fitted
    ONE parameter: the generator constant K = K_gen = K_i (tied, as for any ideal DC
    machine in SI units). R_i stays at the datasheet-class value of ``PROTOTYPE``
    (0.611 ohm), L_i and J_gen too.

On which data
    Fig. 13 (paper IV): "0.4 W for a sinusoidal displacement of amplitude 5 mm and 1 Hz"
    and "up to 2.5 W for ... 10 mm and 2 Hz". The paper does not state the load; we
    assume R_LOAD = 10 ohm, the load of its other prototype tests (Fig. 10, 11). It
    does not state the statistic either; we read both numbers as the peaks of the
    plotted instantaneous power traces (READING "peak": "reaching up to 2.5 W").

How
    On the bench model (``rig.prototype_params``: prototype set, paper's T_cu, no
    backlash, i.e. the paper's validated model), least squares on the logarithms of the
    two powers, sum_i ln(P_i(K) / P_i*)^2 -> min, solved by a fixed-point on the FMU
    (P_elec is proportional to K^2 when the stroke is imposed, so
    K <- K * (prod_i P_i*/P_i)^(1/4) converges in two or three steps; every step is
    two FMU runs, and the last one is the reported result).

Why one parameter, not two, and why the targets are not both met
    Under a prescribed stroke, with a stiff belt, the generator speed is G v(t) whatever
    K, R_i, L_i, the friction or the gear efficiencies are. On a fixed resistor R the
    electrical power is then R (K G v)^2 / (R + R_i)^2 (L_i omega << R): every
    parameter enters through one factor, and P scales as (A f)^2. Test (b) has 4 times
    the stroke speed of test (a), so the model's ratio P_b / P_a is 16 for any
    generator; the paper's 2.5 / 0.4 is 6.25. The Jacobian of (ln P_a, ln P_b) with
    respect to (ln K, ln R_i) is singular (``identifiability``): R_i cannot be fitted
    from these two numbers, and no K meets both. ``hypotheses`` quantifies with the FMU
    what could reconcile them (friction, backlash, inductance, peak vs mean, mechanical
    power) -- none does within the model; see docs/bench.md.
"""

import functools
import math

import numpy as np

from fmu_src.sp_ehsa.params import PROTOTYPE
from harness import rig

R_LOAD = 10.0        # ohm, assumed (the paper's Fig. 10-11 load); Fig. 13 gives none
READING = "peak"     # both Fig. 13 numbers read as peaks of the power traces
FITTED = ("K_gen", "K_i")      # one value, tied
FIXED = ("R_i", "L_i", "J_gen")
CYCLES = 3           # analysed periods (after one settling period)
H = 1e-3

#: Fig. 13: (label, amplitude [m], frequency [Hz], power [W])
TARGETS = (("a", 0.005, 1.0, 0.4), ("b", 0.010, 2.0, 2.5))
READINGS = {
    "peak": ("P_elec_peak", "P_elec_peak"),
    "mean": ("P_elec_mean", "P_elec_mean"),
    "mean-a, peak-b": ("P_elec_mean", "P_elec_peak"),
    "peak-a, mean-b": ("P_elec_peak", "P_elec_mean"),
}


def start_generator():
    """The datasheet-class generator of ``params.PROTOTYPE`` (the starting point)."""
    return {k: PROTOTYPE[k] for k in ("K_gen", "K_i", "R_i", "L_i", "J_gen")}


def powers(generator, R_load=R_LOAD, T_cu=None, backlash=0.0, cycles=CYCLES, targets=TARGETS, **overrides):
    """The Fig. 13 tests on the FMU: a list of ``BenchRun.metrics()`` dicts."""
    T_cu = rig.T_CU_PAPER if T_cu is None else T_cu
    p = rig.prototype_params(generator, T_cu=T_cu, backlash=backlash, **overrides)
    return [rig.run_test("sine", A, f, R_load, p, cycles=cycles, h=H).metrics() for _, A, f, _ in targets]


def _with_K(gen, K):
    g = dict(gen)
    g["K_gen"] = g["K_i"] = K
    return g


class Calibration:
    """Result of ``calibrate``: the fitted generator and what it predicts."""

    def __init__(self, generator, reading, R_load, metrics, iterations, K_start, targets=TARGETS):
        self.generator = generator
        self.reading = reading
        self.R_load = R_load
        self.metrics = metrics
        self.iterations = iterations
        self.K_start = K_start
        self.tests = targets
        keys = READINGS[reading]
        self.model = [m[k] for m, k in zip(metrics, keys)]
        self.targets = [t[3] for t in targets]

    @property
    def K(self):
        return self.generator["K_gen"]

    @property
    def ratios(self):
        """model / paper for each target."""
        return [m / t for m, t in zip(self.model, self.targets)]

    @property
    def model_ratio(self):
        return self.model[1] / self.model[0]

    @property
    def paper_ratio(self):
        return self.targets[1] / self.targets[0]

    def summary(self):
        lines = [f"fitted K_gen = K_i = {self.K:.5g} V.s/rad (start {self.K_start:.4g}), R_i fixed at "
                 f"{self.generator['R_i']:.4g} ohm, load {self.R_load:g} ohm, reading {self.reading!r}, "
                 f"{self.iterations} iterations"]
        for (lab, A, f, P), mod, r in zip(self.tests, self.model, self.ratios):
            lines.append(f"  Fig. 13{lab} ({A * 1e3:g} mm, {f:g} Hz): paper {P:g} W, model {mod:.4g} W "
                         f"(x{r:.3f})")
        lines.append(f"  ratio b/a: paper {self.paper_ratio:.3g}, model {self.model_ratio:.4g}")
        return "\n".join(lines)


def calibrate(reading=READING, R_load=R_LOAD, generator=None, tol=1e-5, max_iter=8, targets=TARGETS):
    """Fit K_gen = K_i to the two Fig. 13 powers (log least squares). Returns a
    ``Calibration``. Every evaluation is an FMU run; nothing is computed outside it.
    ``targets`` (label, amplitude, frequency, power) replaces Fig. 13's, e.g. for a
    user's own bench."""
    if reading not in READINGS:
        raise ValueError(f"unknown reading {reading!r}; choose one of {sorted(READINGS)}")
    gen = dict(generator or start_generator())
    K0 = gen["K_gen"]
    K = K0
    keys = READINGS[reading]
    for it in range(1, max_iter + 1):
        g = _with_K(gen, K)
        ms = powers(g, R_load, targets=targets)
        logs = [math.log(m[k] / t[3]) for m, k, t in zip(ms, keys, targets)]
        step = -sum(logs) / (2.0 * len(logs))     # P ~ K^2: d(sum ln P)/d(ln K) = 2 n
        if abs(step) < tol:
            return Calibration(g, reading, R_load, ms, it, K0, targets)
        K *= math.exp(step)
    raise RuntimeError(f"calibration did not converge in {max_iter} iterations (K = {K})")


@functools.lru_cache(maxsize=None)
def _cached(reading, R_load):
    return calibrate(reading, R_load)


def calibrated_generator(reading=READING, R_load=R_LOAD):
    """The calibrated generator overrides (cached per process)."""
    return dict(_cached(reading, R_load).generator)


def calibration_result(reading=READING, R_load=R_LOAD):
    """The cached ``Calibration``."""
    return _cached(reading, R_load)


# ---------------------------------------------------------------- diagnostics
def identifiability(generator, R_load=R_LOAD, reading=READING, rel=0.02):
    """Finite-difference Jacobian of (ln P_a, ln P_b) w.r.t. (ln K, ln R_i) on the FMU,
    and its singular values: a second singular value near zero means that the two
    powers fix only one combination of K and R_i."""
    keys = READINGS[reading]

    def logp(g):
        return np.array([math.log(m[k]) for m, k in zip(powers(g, R_load), keys)])

    base = logp(generator)
    J = np.empty((2, 2))
    gK = _with_K(generator, generator["K_gen"] * math.exp(rel))
    gR = dict(generator, R_i=generator["R_i"] * math.exp(rel))
    J[:, 0] = (logp(gK) - base) / rel
    J[:, 1] = (logp(gR) - base) / rel
    s = np.linalg.svd(J, compute_uv=False)
    return J, s


def hypotheses(cal):
    """What might reconcile the paper's ratio 6.25 with the model's, each on the FMU.
    Returns a list of (variant, ratio b/a of peak powers, ratio of mean powers, comment)."""
    gen = cal.generator

    def both(ms):
        return (ms[1]["P_elec_peak"] / ms[0]["P_elec_peak"], ms[1]["P_elec_mean"] / ms[0]["P_elec_mean"])

    out = []
    ms0 = cal.metrics
    out.append((f"calibrated model (T_cu {rig.T_CU_PAPER:g} N.m, no backlash)", *both(ms0),
                f"(a) {ms0[0]['P_elec_peak']:.3g} W peak, {ms0[0]['P_elec_mean']:.3g} W mean; "
                f"(b) {ms0[1]['P_elec_peak']:.3g} W peak, {ms0[1]['P_elec_mean']:.3g} W mean"))
    out.append(("friction off (T_cu 0)", *both(powers(gen, cal.R_load, T_cu=0.0)),
                "friction changes the force, not the imposed generator speed"))
    for bl in (rig.BACKLASH, 2.0e-3):
        out.append((f"backlash {bl * 1e3:g} mm", *both(powers(gen, cal.R_load, backlash=bl)),
                    "lost motion costs the small stroke more: the mean ratio rises"))
    out.append(("inductance L_i = 1 H (table limit; datasheet 0.12 mH)",
                *both(powers(dict(gen, L_i=1.0), cal.R_load)),
                "L_i omega must rival R_i + R: even 1 H does not bring the ratio to 6.25"))
    for name, keys in READINGS.items():
        r = ms0[1][keys[1]] / ms0[0][keys[0]]
        out.append((f"statistic read: {name}", r, r, "peak = 2 x mean for a sine power trace"))
    pm = [m["P_mech_mean"] for m in ms0]
    out.append(("mechanical power F.v, mean (not electrical)", pm[1] / pm[0], pm[1] / pm[0],
                f"(a) {pm[0]:.3g} W, (b) {pm[1]:.3g} W: friction part ~ A f, damping part ~ (A f)^2; "
                f"friction alone is {ms0[0]['E_fric_per_cycle'] * TARGETS[0][2]:.2g} W in (a), above 0.4 W"))
    return out


def inductance_for_ratio(generator, R_load, target_ratio, reading=READING):
    """The L_i [H] at which the model's b/a power ratio would equal target_ratio
    (bisection in log L_i on the FMU), or nan if none up to the table's limit, 1 H."""
    keys = READINGS[reading]

    def f(logL):
        g = dict(generator, L_i=math.exp(logL))
        ms = powers(g, R_load, cycles=2, h_max=1e-3)
        return ms[1][keys[1]] / ms[0][keys[0]] - target_ratio

    lo, hi = math.log(generator["L_i"]), math.log(1.0)
    flo, fhi = f(lo), f(hi)
    if flo * fhi > 0:
        return math.nan
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        if fm * flo > 0:
            lo, flo = mid, fm
        else:
            hi = mid
        if hi - lo < 0.01:
            break
    return math.exp(0.5 * (lo + hi))

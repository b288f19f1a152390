"""The bench: the SpEhsa FMU under a prescribed stroke, as on the DMELab test rig.

A bench test is a waveform (sine or rounded triangle) of amplitude A and frequency f
about mid-stroke, applied to the FMU with the prototype parameter set on a resistive
load R_load (``SHORT_CIRCUIT`` and ``OPEN_CIRCUIT`` are the two limits, as resistances
the FMU accepts). Nothing here computes physics: the force, voltage and powers are the
FMU's outputs; this module only builds inputs, runs the FMU (``harness.drive``) and
reduces the outputs (cycle windows, peak force, equivalent damping, mean power).

The *bench model* of the prototype is ``bench_params()``: the ``prototype`` set with
the generator constant calibrated to Fig. 13 (``harness.calibration``), the paper's
Coulomb friction T_cu = 0.0327 N.m and a backlash (0 unless asked: the paper's model
has none; ``BACKLASH`` is the value our synthetic prototype is given).
"""

import math

import numpy as np

from fmu_src.sp_ehsa.params import parameter_set
from harness.drive import drive
from harness.errors import UserError
from harness.fmi_host import Slave
from harness.drive import SPEHSA

OFFSET = 0.020          # m: tests run about mid-stroke (stroke 40 mm)
SHORT_CIRCUIT = 1e-6    # ohm: the FMU needs R_load > 0; 1 uOhm is a short beside R_i
OPEN_CIRCUIT = 1e9      # ohm: open terminals (current ~ 1e-10 of the 10 ohm case)
T_CU_PAPER = 0.0327     # N.m: paper IV, SQP fit on the quasi-static test (Fig. 10)
BACKLASH = 5.0e-4       # m at the stroke: the synthetic prototype's free play (assumed, see docs/bench.md)
CORNER = 0.05           # triangle corner rounding: fraction of the period spent reversing
FIT_MIN_SPEED = 0.6     # damping regression uses |v| > 0.6 v_peak

#: FMU outputs a bench run records
OUTPUTS = ("F_mean", "F_end", "u_gen", "i_gen", "omega_gen", "P_elec", "P_mech", "E_mech",
           "E_elec", "E_loss", "E_stored", "E_fric", "d_belt")


# --------------------------------------------------------------------- waveforms
class Sine:
    """x(t) = offset + A sin(2 pi f t): starts at mid-stroke at full speed."""

    kind = "sine"

    def __init__(self, amplitude, frequency, offset=OFFSET):
        self.A, self.f, self.offset = float(amplitude), float(frequency), float(offset)
        self.w = 2.0 * math.pi * self.f

    def __call__(self, t):
        return self.offset + self.A * np.sin(self.w * np.asarray(t, float))

    def velocity(self, t):
        return self.A * self.w * np.cos(self.w * np.asarray(t, float))

    def acceleration(self, t):
        return -self.A * self.w ** 2 * np.sin(self.w * np.asarray(t, float))

    @property
    def v_peak(self):
        return self.A * self.w


class Triangle:
    """Triangular stroke of amplitude A, with parabolic corners: the speed reverses
    linearly over ``corner`` of the period (a servo actuator cannot reverse in zero
    time; ``corner`` 0 is the sharp triangle). The apexes stay at offset +- A; the
    constant speed is V = 4 A / (T - tau), tau = corner T. Starts at mid-stroke rising."""

    kind = "triangle"

    def __init__(self, amplitude, frequency, offset=OFFSET, corner=CORNER):
        if not (0.0 <= corner < 0.5):
            raise UserError(f"triangle corner {corner!r} must be in [0, 0.5)")
        self.A, self.f, self.offset = float(amplitude), float(frequency), float(offset)
        self.T = 1.0 / self.f
        self.tau = corner * self.T
        self.V = 4.0 * self.A / (self.T - self.tau)

    def _dist(self, t):
        """Distance in time to the nearest top corner (t = T/4 + k T) and its sign of change."""
        r = np.mod(np.asarray(t, float) - 0.25 * self.T, self.T)
        d = np.minimum(r, self.T - r)
        s = np.where(r < 0.5 * self.T, 1.0, -1.0)   # d grows after a top corner
        return d, s

    def _g(self, d):
        A, V, tau = self.A, self.V, self.tau
        lin = A + 0.25 * V * tau - V * d
        if tau == 0.0:
            return lin
        return np.where(d <= 0.5 * tau, A - V * d * d / tau, lin)

    def _gp(self, d):
        V, tau = self.V, self.tau
        if tau == 0.0:
            return -V * np.ones_like(d)
        return np.where(d <= 0.5 * tau, -2.0 * V * d / tau, -V)

    def __call__(self, t):
        d, _ = self._dist(t)
        half = 0.5 * self.T
        y = np.where(d <= 0.25 * self.T, self._g(d), -self._g(half - d))
        return self.offset + y

    def velocity(self, t):
        d, s = self._dist(t)
        half = 0.5 * self.T
        gp = np.where(d <= 0.25 * self.T, self._gp(d), self._gp(half - d))
        return s * gp

    def acceleration(self, t):
        d, _ = self._dist(t)
        if self.tau == 0.0:
            return np.zeros_like(d)
        a = 2.0 * self.V / self.tau
        return np.where(d <= 0.5 * self.tau, -a, np.where(0.5 * self.T - d <= 0.5 * self.tau, a, 0.0))

    @property
    def v_peak(self):
        return self.V


WAVES = {"sine": Sine, "triangle": Triangle}


def waveform(kind, amplitude, frequency, offset=OFFSET, **kw):
    """A stroke motion by name ("sine" or "triangle"), checked against the stroke."""
    if kind not in WAVES:
        raise UserError(f"unknown waveform {kind!r}; choose sine or triangle")
    if not (amplitude > 0.0 and math.isfinite(amplitude)):
        raise UserError(f"amplitude {amplitude!r} m must be > 0")
    if amplitude > offset or offset + amplitude > 0.040:
        raise UserError(f"amplitude {amplitude!r} m about x = {offset} m leaves the 40 mm stroke")
    if not (0.0 < frequency <= 50.0):
        raise UserError(f"frequency {frequency!r} Hz must be in (0, 50]")
    return WAVES[kind](amplitude, frequency, offset, **kw)


# ------------------------------------------------------------------ parameters
def bench_params(T_cu=T_CU_PAPER, backlash=0.0, generator=None, **overrides):
    """The bench model of the prototype: the ``prototype`` set, the generator constant
    calibrated to Fig. 13 (``generator`` overrides it, e.g. ``{}`` for the datasheet
    values), Coulomb friction T_cu, backlash, then any other override."""
    p = parameter_set("prototype")
    if generator is None:
        from harness.calibration import calibrated_generator
        generator = calibrated_generator()
    p.update(generator)
    p.update(T_cu=T_cu, backlash=backlash)
    p.update(overrides)
    return p


# ----------------------------------------------------------------------- runs
class BenchRun:
    """The FMU's outputs over one bench test, and the analysed window (the last
    ``cycles`` whole periods after ``settle`` periods)."""

    def __init__(self, motion, R_load, params, res, cycles, settle, h):
        self.motion = motion
        self.R_load = R_load
        self.params = params
        self.res = res
        self.cycles = cycles
        self.settle = settle
        self.h = h
        t0 = settle / motion.f
        self.win = res["t_mid"] > t0
        self.i0 = int(np.argmax(self.win))      # first step of the window

    def __getitem__(self, name):
        return self.res[name]

    def w(self, name):
        """Output ``name`` over the analysed window."""
        return self.res[name][self.win]

    def delta(self, name):
        """Change of an energy output over the window [J]."""
        e = self.res[name]
        e0 = e[self.i0 - 1] if self.i0 > 0 else 0.0
        return float(e[-1] - e0)

    @property
    def duration(self):
        return float(np.count_nonzero(self.win) * self.h)

    def metrics(self):
        """Peak force, equivalent damping, powers, energy audit, over the window.

        ``c_energy`` = absorbed energy / integral of v^2 (the damping of a linear damper
        dissipating as much; includes friction and backlash); ``c_fit``, ``F_fric_fit``,
        ``m_fit``: least squares F = c v + F_c sign(v) + m a + F0 on the samples with
        |v| > FIT_MIN_SPEED v_peak (friction separated from the damping). On a triangle
        |v| is constant and a = 0 there, so c v, F_c sign(v) and m a cannot be told apart:
        the three are None (use ``c_energy``)."""
        m = self.motion
        t = self.w("t_mid")
        v = self.w("v")
        F = self.w("F_mean")
        x = self.res["x_start"][self.win] + 0.5 * v * self.h
        a = m.acceleration(t)
        T = self.duration
        v2 = float(np.sum(v * v) * self.h)
        e_mech = self.delta("E_mech")
        # regression F = c v + F_c sign(v) + m a + F0 away from the reversals
        # (|v| > FIT_MIN_SPEED v_peak), where friction reverses and the backlash is crossed
        keep = np.abs(v) > FIT_MIN_SPEED * m.v_peak
        if m.kind == "sine":
            A = np.c_[v, np.sign(v), a, np.ones_like(t)][keep]
            coef, *_ = np.linalg.lstsq(A, F[keep], rcond=None)
            coef = [float(c) for c in coef]
            fit_rms = float(np.sqrt(np.mean((F[keep] - A @ np.array(coef)) ** 2)))
        else:
            coef, fit_rms = [None, None, None], None
        audit = (self.delta("E_mech") - self.delta("E_elec") - self.delta("E_loss")
                 - self.delta("E_stored"))
        P = self.w("P_elec")
        return {
            "F_peak": float(np.max(np.abs(F))),
            "F_max": float(np.max(F)),
            "F_min": float(np.min(F)),
            "c_energy": e_mech / v2,
            "c_fit": coef[0],
            "F_fric_fit": coef[1],
            "m_fit": coef[2],
            "fit_rms": fit_rms,
            "P_elec_mean": self.delta("E_elec") / T,
            "P_elec_peak": float(np.max(P)),
            "P_mech_mean": e_mech / T,
            "E_fric_per_cycle": self.delta("E_fric") / self.cycles,
            "u_rms": float(np.sqrt(np.mean(self.w("u_gen") ** 2))),
            "u_peak": float(np.max(np.abs(self.w("u_gen")))),
            "energy_error": float(audit),
            "energy_error_rel": float(audit / max(abs(e_mech), 1e-300)),
        }


def run_test(kind, amplitude, frequency, R_load, params=None, cycles=3, settle=1, h=1e-3,
             offset=OFFSET, outputs=OUTPUTS, **wave_kw):
    """One bench test on the FMU. ``params`` defaults to ``bench_params()``."""
    motion = waveform(kind, amplitude, frequency, offset, **wave_kw)
    if not (0.0 < R_load <= OPEN_CIRCUIT):
        raise UserError(f"R_load {R_load!r} ohm must be in (0, {OPEN_CIRCUIT:g}] "
                        f"(short circuit: {SHORT_CIRCUIT:g}, open: {OPEN_CIRCUIT:g})")
    params = bench_params() if params is None else params
    t_end = (settle + cycles) / frequency
    n = int(round(t_end / h))
    res = drive(motion, n * h, h, params=params, outputs=tuple(outputs),
                inputs={"R_load": float(R_load)}, name=f"bench_{kind}")
    return BenchRun(motion, R_load, params, res, cycles, settle, h)


# ----------------------------------------------------------- sampled records
def simulate_samples(t, x, R_load, params, outputs=("F_end", "u_gen"), fmu=SPEHSA):
    """Run the FMU through sampled inputs: communication points at the samples t
    (strictly increasing; jitter below 1e-6 of the step is ignored), the stroke x held
    first-order between them, R_load (scalar
    or per sample) held over each step. Outputs are the FMU's at each sample (the
    first sample repeats the second's values: the FMU has not stepped yet)."""
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    R = np.broadcast_to(np.asarray(R_load, float), t.shape)
    h = np.diff(t)
    hm = float(np.median(h))
    if np.all(np.abs(h - hm) <= 1e-6 * hm):
        h = np.full(h.shape, hm)     # uniform sampling: one step length (the FMU caches its update per h)
    v = np.diff(x) / h
    s = Slave(fmu, "record", params=params,
              start_values={"x": float(x[0]), "v": float(v[0]), "R_load": float(R[0])})
    try:
        inp = s.port(["x", "v", "R_load"])
        out = s.port(outputs)
        rec = np.empty((len(t), len(outputs)))
        for k in range(len(h)):
            inp.set((x[k], v[k], R[k]))
            s.step(float(h[k]))
            rec[k + 1] = out.get()
        rec[0] = rec[1]
    finally:
        s.free()
    return {name: rec[:, j] for j, name in enumerate(outputs)}


# ------------------------------------------------ records: model input and scoring
def test_frequency(rec):
    """The record's test frequency [Hz]: its ``frequency_Hz`` metadata, else estimated
    from the mean crossings of the displacement."""
    f = rec.number("frequency_Hz")
    if f is not None:
        return f
    x = rec.x - 0.5 * (rec.x.max() + rec.x.min())
    s = np.signbit(x)
    n = np.count_nonzero(s[1:] != s[:-1])
    if n < 2:
        raise UserError(f"{rec.name}: cannot tell the test frequency (displacement crosses its middle "
                        f"{n} times); add a '# frequency_Hz: ...' line")
    return 0.5 * n / (rec.t[-1] - rec.t[0])


def lowpass(t, x, cutoff):
    """Zero-phase 2nd-order Butterworth low-pass (applied forward and backward) of a
    sampled signal; the sampling must be (nearly) uniform."""
    from scipy.signal import butter, filtfilt
    dt = float(np.median(np.diff(t)))
    nyq = 0.5 / dt
    if cutoff >= 0.9 * nyq:
        return np.array(x, float)
    b, a = butter(2, cutoff / nyq)
    return filtfilt(b, a, x, padtype="odd", padlen=min(len(x) - 1, 3 * max(len(a), len(b)) * 10))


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
    return simulate_samples(rec.t, np.clip(x_in, 0.0, 0.040), rec.R, p, outputs)


def reversals(t, x):
    """Times of the displacement's reversals (apexes): the extreme of each excursion
    beyond half the amplitude on either side of the middle (robust to noise)."""
    x = np.asarray(x, float)
    mid = 0.5 * (np.max(x) + np.min(x))
    y = x - mid
    th = 0.25 * (np.max(x) - np.min(x))
    side = np.where(y > th, 1, np.where(y < -th, -1, 0))
    out = []
    k, n = 0, len(y)
    while k < n:
        if side[k] == 0:
            k += 1
            continue
        j = k
        while j < n and side[j] != -side[k]:
            j += 1
        seg = slice(k, j)
        i = k + int(np.argmax(side[k] * y[seg]))
        if 0 < i < n - 1:            # an apex, not the record's edge
            out.append(t[i])
        while j < n and side[j] == 0:
            j += 1
        k = j
    return np.array(out)


def steady_mask(t, x, before=0.05, after=0.15):
    """Samples away from the reversals: excluded are [t_r - before H, t_r + after H]
    around each apex t_r, H the half period, and the first ``after`` H. There the force is set by the backlash
    (lost motion, re-engagement impact) and the speed reversal, which the friction
    identification is not about."""
    tr = reversals(t, x)
    if len(tr) < 2:
        return np.ones(len(t), bool)
    H = float(np.median(np.diff(tr)))
    keep = t > t[0] + after * H          # the start is a transient too
    for r in tr:
        keep &= ~((t >= r - before * H) & (t <= r + after * H))
    return keep


def nrmsd(sim, meas, mask=None):
    """Normalised RMS deviation [%]: RMS(sim - meas) / (max(meas) - min(meas)) x 100,
    both over ``mask`` (all samples by default)."""
    sim = np.asarray(sim)
    meas = np.asarray(meas)
    if mask is not None:
        sim, meas = sim[mask], meas[mask]
    span = float(np.max(meas) - np.min(meas))
    if not span > 0.0:
        raise UserError(f"NRMSD undefined: the measured signal is constant ({float(meas[0])!r})")
    return 100.0 * float(np.sqrt(np.mean((sim - meas) ** 2)) / span)


# ------------------------------------------------------------ synthetic records
#: parameters every synthetic record states (others only where they differ from "prototype")
TRUTH_KEYS = ("T_cu", "f_vi", "backlash", "K_gen", "K_i", "R_i", "L_i", "J_gen", "k_c", "c_c",
              "load_mode", "efficiency_model")
#: seeded Gaussian sensor noise of the synthetic records (1 sigma)
NOISE = {"x": 2.0e-6, "F": 0.3, "u": 0.003}    # m (LVDT), N (load cell), V


def synthesize_record(kind, amplitude, frequency, R_load, periods, rate, truth, seed,
                      noise=NOISE, h=1e-3, offset=OFFSET, corner=CORNER):
    """A synthetic bench record: the FMU with the ``truth`` parameters driven by the
    exact waveform at step h, sampled at ``rate`` [Hz] (F_end, u_gen at the sample
    instants), plus seeded Gaussian noise on displacement, force and voltage. Returns
    a ``BenchRecord`` whose metadata state all of it."""
    from harness.bench_record import BenchRecord
    motion = waveform(kind, amplitude, frequency, offset, **({"corner": corner} if kind == "triangle" else {}))
    every = int(round(1.0 / (rate * h)))
    if abs(every * h * rate - 1.0) > 1e-9:
        raise ValueError(f"rate {rate} Hz is not a whole divisor of 1/h = {1 / h:g} Hz")
    t_end = periods / frequency
    n = int(round(t_end / h))
    res = drive(motion, n * h, h, params=truth, outputs=("F_end", "u_gen"),
                inputs={"R_load": float(R_load)}, name="synthetic")
    sel = slice(every - 1, None, every)
    t = res["t"][sel]
    rng = np.random.default_rng(seed)
    x = res["x"][sel] + rng.normal(0.0, noise["x"], t.shape)
    F = res["F_end"][sel] + rng.normal(0.0, noise["F"], t.shape)
    u = res["u_gen"][sel] + rng.normal(0.0, noise["u"], t.shape)
    meta = {
        "synthetic": "yes",
        "test": kind, "amplitude_m": f"{amplitude:g}", "frequency_Hz": f"{frequency:g}",
        "offset_m": f"{offset:g}", "rate_Hz": f"{rate:g}",
        "periods": f"{periods:g}",
    }
    if kind == "triangle":
        meta["corner"] = f"{corner:g}"
    meta.update({"noise_x_m": f"{noise['x']:g}", "noise_F_N": f"{noise['F']:g}",
                 "noise_u_V": f"{noise['u']:g}", "seed": str(seed), "model_step_s": f"{h:g}"})
    base = parameter_set("prototype")
    for k in sorted(truth):
        if k in TRUTH_KEYS or (k not in ("h_max", "h_warn") and truth[k] != base.get(k)):
            meta[f"truth_{k}"] = f"{truth[k]:.6g}"
    return BenchRecord(t, x, F, u, np.full(t.shape, float(R_load)), meta)


#: the shipped synthetic records: file name -> (kind, A, f, R, periods, rate, T_cu, seed)
SYNTHETIC_RECORDS = {
    "SYNTHETIC_fig10_triangle_10mm_0.03Hz_10ohm_Tcu0.0200.csv": ("triangle", 0.010, 0.03, 10.0, 2, 50.0, 0.0200, 1020),
    "SYNTHETIC_fig10_triangle_10mm_0.03Hz_10ohm_Tcu0.0327.csv": ("triangle", 0.010, 0.03, 10.0, 2, 50.0, 0.0327, 1033),
    "SYNTHETIC_fig10_triangle_10mm_0.03Hz_10ohm_Tcu0.0500.csv": ("triangle", 0.010, 0.03, 10.0, 2, 50.0, 0.0500, 1050),
    "SYNTHETIC_fig11_triangle_10mm_0.5Hz_10ohm.csv": ("triangle", 0.010, 0.5, 10.0, 2, 1000.0, T_CU_PAPER, 1105),
    "SYNTHETIC_fig11_triangle_10mm_2Hz_10ohm.csv": ("triangle", 0.010, 2.0, 10.0, 4, 1000.0, T_CU_PAPER, 1120),
    "SYNTHETIC_fig11_triangle_10mm_4Hz_10ohm.csv": ("triangle", 0.010, 4.0, 10.0, 6, 1000.0, T_CU_PAPER, 1140),
}


def synthetic_truth(T_cu, backlash=BACKLASH):
    """The synthetic prototype: bench model with friction T_cu and backlash."""
    return bench_params(T_cu=T_cu, backlash=backlash)


def make_synthetic_records(out_dir, names=None):
    """(Re)generate the shipped synthetic records into out_dir; returns the paths."""
    from pathlib import Path
    from harness.bench_record import write_record
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, (kind, A, f, R, periods, rate, T_cu, seed) in SYNTHETIC_RECORDS.items():
        if names and name not in names:
            continue
        rec = synthesize_record(kind, A, f, R, periods, rate, synthetic_truth(T_cu), seed)
        comments = [
            "SYNTHETIC DATA -- NOT MEASURED. Generated by the SpEhsa FMU (harness.bench.synthesize_record)",
            "with the known parameters truth_* below (bench model: prototype set, generator calibrated to",
            "Fig. 13, Coulomb friction T_cu, backlash) plus seeded Gaussian sensor noise (noise_*).",
            "It stands in for the paper's unpublished bench data. Regenerate: python data/bench/regenerate.py",
        ]
        paths.append(write_record(out_dir / name, rec, comments))
    return paths

"""Prescribed stroke motions: the bench waveforms and the hold that feeds them to an FMU.

A motion is a callable x(t) [m] on arrays of times (numpy), with ``velocity`` and
``acceleration`` where the harness needs them (the bench regression, Fig. 19's
analysis). Two waveforms: ``Sine`` and ``Triangle`` (rounded corners, as a servo
actuator reverses). ``waveform`` builds one by name and checks it against the stroke.

``chord_hold`` is how every prescribed-stroke run feeds a motion to SpEhsa: at each
communication point t_k the input x is x(t_k) and v is the chord slope
(x(t_k+1) - x(t_k)) / h, so the FMU's first-order hold of x reproduces x(t) at every
communication point.
"""

import math

import numpy as np

from fmu_src.sp_ehsa.params import DEFAULTS as SPEHSA_DEFAULTS
from harness.errors import UserError

STROKE = SPEHSA_DEFAULTS["stroke"]   # m: SpEhsa's usable stroke (its ``stroke`` parameter)
OFFSET = 0.5 * STROKE   # m: bench tests run about mid-stroke
CORNER = 0.05           # triangle corner rounding: fraction of the period spent reversing
MAX_FREQUENCY = 50.0    # Hz: the fastest bench waveform accepted


class Sine:
    """x(t) = offset + A sin(2 pi f t): starts at mid-stroke at full speed."""

    kind = "sine"

    def __init__(self, amplitude, frequency, offset=OFFSET):
        self.A, self.f, self.offset = float(amplitude), float(frequency), float(offset)
        self.w = 2.0 * math.pi * self.f

    def __call__(self, t):
        return self.offset + self.A * np.sin(self.w * np.asarray(t, float))

    def velocity(self, t):
        """dx/dt [m/s]."""
        return self.A * self.w * np.cos(self.w * np.asarray(t, float))

    def acceleration(self, t):
        """d2x/dt2 [m/s^2]."""
        return -self.A * self.w ** 2 * np.sin(self.w * np.asarray(t, float))

    @property
    def v_peak(self):
        """Largest |dx/dt| [m/s]."""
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
        """dx/dt [m/s]."""
        d, s = self._dist(t)
        half = 0.5 * self.T
        gp = np.where(d <= 0.25 * self.T, self._gp(d), self._gp(half - d))
        return s * gp

    def acceleration(self, t):
        """d2x/dt2 [m/s^2]: +-2 V / tau in the corners, 0 on the flanks."""
        d, _ = self._dist(t)
        if self.tau == 0.0:
            return np.zeros_like(d)
        a = 2.0 * self.V / self.tau
        return np.where(d <= 0.5 * self.tau, -a, np.where(0.5 * self.T - d <= 0.5 * self.tau, a, 0.0))

    @property
    def v_peak(self):
        """Largest |dx/dt| [m/s]: the flanks' speed."""
        return self.V


WAVES = {"sine": Sine, "triangle": Triangle}


def waveform(kind, amplitude, frequency, offset=OFFSET, **kw):
    """A stroke motion by name ("sine" or "triangle"), checked against the stroke."""
    if kind not in WAVES:
        raise UserError(f"unknown waveform {kind!r}; choose sine or triangle")
    if not (amplitude > 0.0 and math.isfinite(amplitude)):
        raise UserError(f"amplitude {amplitude!r} m must be > 0")
    if amplitude > offset or offset + amplitude > STROKE:
        raise UserError(f"amplitude {amplitude!r} m about x = {offset} m leaves the "
                        f"{STROKE * 1e3:g} mm stroke")
    if not (0.0 < frequency <= MAX_FREQUENCY):
        raise UserError(f"frequency {frequency!r} Hz must be in (0, {MAX_FREQUENCY:g}]")
    return WAVES[kind](amplitude, frequency, offset, **kw)


def chord_velocity(x, h):
    """The chord slopes (x[k+1] - x[k]) / h of sampled positions (h a step or an array
    of steps): the v that makes an FMU's first-order hold of x pass through the samples."""
    return np.diff(x) / h


def chord_hold(motion, t_end, h):
    """The inputs of a prescribed-stroke run over [0, t_end] at step h: communication
    points t_k = k h (k = 0..n, n = round(t_end / h)), x(t_k), and the chord velocity
    of each step (n values). Returns (t, x, v)."""
    n = int(round(t_end / h))
    t = np.arange(n + 1) * h
    x = motion(t)
    return t, x, chord_velocity(x, h)

"""Signal processing of sampled records: low-pass, reversals, the steady-state mask,
the mean-crossing frequency and the normalised RMS deviation. Pure numpy/scipy on
arrays; nothing here runs an FMU."""

import numpy as np

from harness.errors import UserError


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


def mean_crossings(x):
    """How many times the signal crosses the middle of its range."""
    y = x - 0.5 * (x.max() + x.min())
    s = np.signbit(y)
    return int(np.count_nonzero(s[1:] != s[:-1]))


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

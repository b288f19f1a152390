"""The bench rig: the SpEhsa FMU under a prescribed stroke on a resistive load, as on
the DMELab test rig, and the reduction of its outputs.

A bench test is a waveform of ``harness.motion`` applied to the FMU on a resistive load
R_load (``SHORT_CIRCUIT`` and ``OPEN_CIRCUIT`` are the two limits, as resistances the
FMU accepts). Nothing here computes physics: the force, voltage and powers are the
FMU's outputs; this module only runs the FMU (``harness.drive``) and reduces the
outputs (cycle windows, peak force, equivalent damping, mean power). Which parameters
the FMU runs with is the caller's: ``prototype_params`` composes the prototype set with
a generator, a friction and a backlash; ``harness.bench`` holds the calibrated bench
model.
"""

import numpy as np

from fmu_src.sp_ehsa.params import BY_NAME, parameter_set
from harness import fmus
from harness.drive import drive
from harness.errors import UserError
from harness.fmi_host import Slave
from harness.motion import OFFSET, chord_velocity, waveform

SHORT_CIRCUIT = 1e-6    # ohm: the FMU needs R_load > 0; 1 uOhm is a short beside R_i
#: ohm: open terminals, the largest R_load SpEhsa accepts (its model description's max;
#: the current is ~1e-10 of the 10 ohm case)
OPEN_CIRCUIT = float(fmus.variable(fmus.SPEHSA, "R_load").max)
#: N.m: paper IV, SQP fit on the quasi-static test (Fig. 10): SpEhsa's default T_cu
T_CU_PAPER = BY_NAME["T_cu"].value
BACKLASH = 5.0e-4       # m at the stroke: the synthetic prototype's free play (assumed, see docs/bench.md)
FIT_MIN_SPEED = 0.6     # damping regression uses |v| > 0.6 v_peak

#: FMU outputs a bench run records
OUTPUTS = ("F_mean", "F_end", "u_gen", "i_gen", "omega_gen", "P_elec", "P_mech", "E_mech",
           "E_elec", "E_loss", "E_stored", "E_fric", "d_belt")


def prototype_params(generator, T_cu=T_CU_PAPER, backlash=0.0, **overrides):
    """The ``prototype`` set with the ``generator`` overrides (K_gen, K_i, R_i, ...),
    Coulomb friction T_cu, backlash, then any other override."""
    p = parameter_set("prototype")
    p.update(generator)
    p.update(T_cu=T_cu, backlash=backlash)
    p.update(overrides)
    return p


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
        """Length of the analysed window [s]."""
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


def run_test(kind, amplitude, frequency, R_load, params, cycles=3, settle=1, h=1e-3,
             offset=OFFSET, outputs=OUTPUTS, **wave_kw):
    """One bench test on the FMU with ``params``: ``settle`` + ``cycles`` periods of the
    waveform ``kind`` on the load R_load. Returns a ``BenchRun``."""
    motion = waveform(kind, amplitude, frequency, offset, **wave_kw)
    if not (0.0 < R_load <= OPEN_CIRCUIT):
        raise UserError(f"R_load {R_load!r} ohm must be in (0, {OPEN_CIRCUIT:g}] "
                        f"(short circuit: {SHORT_CIRCUIT:g}, open: {OPEN_CIRCUIT:g})")
    t_end = (settle + cycles) / frequency
    n = int(round(t_end / h))
    res = drive(motion, n * h, h, params=params, outputs=tuple(outputs),
                inputs={"R_load": float(R_load)}, name=f"bench_{kind}")
    return BenchRun(motion, R_load, params, res, cycles, settle, h)


def simulate_samples(t, x, R_load, params, outputs=("F_end", "u_gen"), fmu=None):
    """Run the FMU through sampled inputs: communication points at the samples t
    (strictly increasing; jitter below 1e-6 of the step is ignored), the stroke x held
    first-order between them, R_load (scalar
    or per sample) held over each step. Outputs are the FMU's at each sample (the
    first sample repeats the second's values: the FMU has not stepped yet). ``fmu``
    defaults to ``fmus.path("SpEhsa")``."""
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    R = np.broadcast_to(np.asarray(R_load, float), t.shape)
    h = np.diff(t)
    hm = float(np.median(h))
    if np.all(np.abs(h - hm) <= 1e-6 * hm):
        h = np.full(h.shape, hm)     # uniform sampling: one step length (the FMU caches its update per h)
    v = chord_velocity(x, h)
    s = Slave(fmu or fmus.path(fmus.SPEHSA), "record", params=params,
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

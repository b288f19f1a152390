"""The native SpEhsa physics (native/sp_ehsa, native/numerics, C99) against the Python
physics (fmu_src/sp_ehsa, fmu_src/numerics): the same inputs through both, every state
variable and output compared after every step.

The C is compiled here into a shared library (gcc, and `python -m ziglang cc` for the
x86_64 glibc 2.17 target the native FMU ships) with a small probe generated from the
Python's own lists (params.TABLE, Absorber.STATE, ENERGY_TERMS), so a field
that one side has and the other lacks fails to compile or to match. The C mirrors the
Python operation for operation (the matrix exponential included) and links the same
libm in this process, so the claim is bit-identity: every value equal to the last bit,
every warning text equal. Each case also asserts that the Python run reached the
regimes it is named for (the regime codes its stepping visited, stop hits, ...).
"""

import ctypes
import math
import random
import subprocess

import pytest

from fmu_src.numerics import linalg
from fmu_src.sp_ehsa import drivetrain, endstop, friction, generator
from fmu_src.sp_ehsa.absorber import ENERGY_TERMS, Absorber
from fmu_src.sp_ehsa.params import BY_NAME, DEFAULTS, PROTOTYPE, TABLE

from conftest import ROOT
import native_compare
from native_compilers import compiler_fixtures

SRC = ROOT / "native" / "sp_ehsa"
NUM = ROOT / "native" / "numerics"
UTIL = ROOT / "native" / "util"
SOURCES = [SRC / f for f in ("absorber.c", "drivetrain.c", "generator.c", "friction.c", "endstop.c")] \
    + [NUM / "linalg.c", UTIL / "textlog.c"]
FLAGS = ["-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Wpedantic", "-Werror",
         "-fPIC", "-shared"]


# ------------------------------------------------------------------ build
def _state_fields():
    """(Python name, C expression) of every number in Absorber.STATE: the energies
    E_<k> as the array s.E[TERM_k]; F_mean_prev, which the Python sets to None before
    the second step, as two numbers (is None, the value or 0); V_off as s.Voff."""
    out = []
    energies = {"E_" + k: k for k in ENERGY_TERMS}
    for name in Absorber.STATE:
        if name in energies:
            out.append((f"E[{energies[name]}]", f"a->s.E[TERM_{energies[name]}]"))
        elif name == "F_mean_prev":
            out += [("F_mean_prev is None", "!a->s.has_F_mean_prev"),
                    ("F_mean_prev", "a->s.has_F_mean_prev ? a->s.F_mean_prev : 0.0")]
        else:
            out.append((name, f"a->s.{'Voff' if name == 'V_off' else name}"))
    return out


FIELDS = _state_fields()
# what the FMU outputs beyond the state: functions of it
DERIVED = (("loss_energy", "absorber_loss_energy(a)"), ("stored_energy", "absorber_stored_energy(a)"),
           ("terminal_voltage", "absorber_terminal_voltage(a)"),
           ("force_output(0)", "absorber_force_output(a, 0)"), ("force_output(1)", "absorber_force_output(a, 1)"),
           ("force_output(2)", "absorber_force_output(a, 2)"))
NAMES = [n for n, _ in FIELDS] + [n for n, _ in DERIVED]
# Absorber._derive's values (Python attribute, C expression)
DERIVED_CONSTANTS = (("G", "a->G"), ("M0", "a->M0"), ("M[True]", "a->M[1]"), ("M[False]", "a->M[0]"),
                     ("B[True]", "a->B[1]"), ("B[False]", "a->B[0]"), ("use_direction", "a->use_direction"),
                     ("mode", "a->mode"), ("hb", "a->hb"), ("eps", "a->eps"), ("Vd", "a->Vd"), ("kc", "a->kc"),
                     ("cc", "a->cc"), ("KgG", "a->KgG"), ("stroke", "a->stroke"), ("h_max", "a->h_max"),
                     ("Ri", "a->Ri"), ("dK", "a->dK"), ("has_fric", "a->has_fric"),
                     ("output_mode", "a->output_mode"), ("Ki", "a->Ki"))


def _probe_source():
    names = [p.name for p in TABLE]
    lines = ["#include <stddef.h>", '#include "absorber.h"', '#include "endstop.h"', '#include "friction.h"',
             '#include "linalg.h"',
             "size_t probe_sizeof_absorber(void) { return sizeof(Absorber); }",
             "size_t probe_sizeof_state(void) { return sizeof(AbsorberState); }",
             "size_t probe_sizeof_cache(void) { return sizeof(AbsorberCache); }",
             "size_t probe_sizeof_params(void) { return sizeof(SpEhsaParams); }",
             "static const size_t offsets[] = {"
             + ", ".join(f"offsetof(SpEhsaParams, {n})" for n in names) + "};",
             "static const size_t sizes[] = {"
             + ", ".join(f"sizeof(((SpEhsaParams *)0)->{n})" for n in names) + "};",
             "size_t probe_param_offset(int i) { return offsets[i]; }",
             "size_t probe_param_size(int i) { return sizes[i]; }",
             "void probe_state(const Absorber *a, double *out) {"]
    lines += [f"    out[{j}] = (double)({expr});" for j, (_, expr) in enumerate(FIELDS)]
    lines += [f"    out[{len(FIELDS) + j}] = {expr};" for j, (_, expr) in enumerate(DERIVED)]
    lines += ["}", "void probe_derived(const Absorber *a, double *out) {"]
    lines += [f"    out[{j}] = (double)({expr});" for j, (_, expr) in enumerate(DERIVED_CONSTANTS)]
    lines += ["}",
              "void probe_save(const Absorber *a, AbsorberState *to) { *to = a->s; }",
              "void probe_restore(Absorber *a, const AbsorberState *from) { a->s = *from; }",
              "void probe_set_ui(Absorber *a, double u, double i, double x) { a->s.u = u; a->s.i = i; a->s.x = x; }",
              "int probe_cache_used(const Absorber *a) { return a->cache.n_entries; }",
              "int probe_expm(int n, const double *in, double *out, int minus_identity) {",
              "    LinalgMat A = {{{0.0}}}, E; int r, c, rc;",
              "    for (r = 0; r < n; r++) for (c = 0; c < n; c++) A.m[r][c] = in[r * n + c];",
              "    rc = minus_identity ? linalg_expm_minus_identity(n, &A, &E) : linalg_expm(n, &A, &E);",
              "    for (r = 0; r < n; r++) for (c = 0; c < n; c++) out[r * n + c] = E.m[r][c];",
              "    return rc;", "}",
              "void probe_endstop(double x0, double v, double h, double stroke, double k, double c, double *out) {",
              "    endstop_step(x0, v, h, stroke, k, c, &out[0], &out[1], &out[2]);", "}",
              "void probe_friction_affine(int band, double T_cu, double f_vi, double eps, double *out) {",
              "    friction_affine(band, T_cu, f_vi, eps, &out[0], &out[1]);", "}"]
    return "\n".join(lines) + "\n"


class Params(ctypes.Structure):
    """SpEhsaParams, built from params.TABLE (the C struct must have this layout)."""
    _fields_ = [(p.name, ctypes.c_int if p.kind == "integer" else ctypes.c_double) for p in TABLE]


def build(cc, d):
    """Compile native/sp_ehsa, native/numerics and the probe with ``cc`` into d; the
    loaded library."""
    (d / "probe.c").write_text(_probe_source())
    so = d / "libspehsa.so"
    r = subprocess.run(cc + FLAGS + [f"-I{SRC}", f"-I{NUM}", f"-I{UTIL}", "-o", str(so)] + [str(f) for f in SOURCES]
                       + [str(d / "probe.c"), "-lm"], capture_output=True, text=True)
    assert r.returncode == 0, f"{' '.join(cc)} failed:\n{r.stderr}"
    L = ctypes.CDLL(str(so))
    vp, dbl, size, pd = ctypes.c_void_p, ctypes.c_double, ctypes.c_size_t, ctypes.POINTER(ctypes.c_double)
    pp = ctypes.POINTER(Params)
    for name, res, args in (
            ("absorber_init", None, [vp, pp]),
            ("absorber_start", None, [vp, dbl, dbl, dbl, dbl]),
            ("absorber_step", ctypes.c_int, [vp, dbl, dbl, dbl, dbl, dbl, ctypes.c_char_p, size]),
            ("absorber_stored_energy", dbl, [vp]),
            ("absorber_loss_energy", dbl, [vp]),
            ("absorber_terminal_voltage", dbl, [vp]),
            ("absorber_force_output", dbl, [vp, ctypes.c_int]),
            ("absorber_cache_clear", None, [vp]),
            ("drivetrain_m_eq", dbl, [pp]), ("generator_c_eq", dbl, [pp, dbl]),
            ("generator_c_eq_at", dbl, [pp, dbl, dbl]), ("generator_k_eq", dbl, [pp, dbl, dbl]),
            ("generator_dead_band_velocity", dbl, [pp, dbl]),
            ("generator_bridge_threshold", dbl, [dbl, dbl]),
            ("friction_torque", dbl, [dbl, dbl, dbl, dbl]),
            ("endstop_energy", dbl, [dbl, dbl, dbl]),
            ("probe_sizeof_absorber", size, []), ("probe_sizeof_state", size, []),
            ("probe_sizeof_cache", size, []), ("probe_sizeof_params", size, []),
            ("probe_param_offset", size, [ctypes.c_int]), ("probe_param_size", size, [ctypes.c_int]),
            ("probe_state", None, [vp, pd]), ("probe_derived", None, [vp, pd]),
            ("probe_save", None, [vp, vp]), ("probe_restore", None, [vp, vp]),
            ("probe_set_ui", None, [vp, dbl, dbl, dbl]), ("probe_cache_used", ctypes.c_int, [vp]),
            ("probe_expm", ctypes.c_int, [ctypes.c_int, pd, pd, ctypes.c_int]),
            ("probe_endstop", None, [dbl, dbl, dbl, dbl, dbl, dbl, pd]),
            ("probe_friction_affine", None, [ctypes.c_int, dbl, dbl, dbl, pd])):
        f = getattr(L, name)
        f.restype, f.argtypes = res, args
    return L


builds, lib, libs = compiler_fixtures(build, "native_spehsa")


class Native(native_compare.Native):
    """One C Absorber in a ctypes buffer, with the Python Absorber's interface."""

    PREFIX, PARAMS, TABLE, NAMES, MSG_SIZE = "absorber", Params, TABLE, NAMES, 4096


def py_state(a):
    out = []
    for name, _ in FIELDS:
        if name.startswith("E["):
            out.append(float(getattr(a, "E_" + name[2:-1])))
        elif name == "F_mean_prev is None":
            out.append(float(a.F_mean_prev is None))
        elif name == "F_mean_prev":
            out.append(0.0 if a.F_mean_prev is None else float(a.F_mean_prev))
        else:
            out.append(float(getattr(a, name)))
    return out + [float(a.loss_energy()), float(a.stored_energy()), float(a.terminal_voltage())] \
        + [float(a.force_output(m)) for m in (0, 1, 2)]


def py_derived(a):
    out = []
    for name, _ in DERIVED_CONSTANTS:
        if "[" in name:
            d, k = name[:-1].split("[")
            out.append(float(getattr(a, d)[k == "True"]))
        else:
            out.append(float(getattr(a, name)))
    return out


def regimes_seen(a):
    """Make the Python absorber record the regime of every piece it advances: its
    hot path reads the regime code through ``self._code`` (read once per piece); the
    wrapper returns the same value and keeps the decoded tuples in a.seen."""
    a.seen = set()
    code = a._code

    def recording(d, u, i, v, v_bus):
        c = code(d, u, i, v, v_bus)
        a.seen.add(Absorber.decode(c))
        return c
    a._code = recording
    return a


def seen(a, field):
    """The values a regime field (pol, band, fwd, cond, bz) took in the run."""
    k = ("pol", "band", "fwd", "cond", "bz").index(field)
    return {key[k] for key in a.seen}


class Compare(native_compare.Compare):
    """The Python absorber (its regimes recorded, ``regimes_seen``) beside one C
    absorber per library (``native_compare.Compare``), started at ``start``; the inputs
    are (x, v, R_load, v_bus)."""

    def __init__(self, libs, p, start=(0.02, 0.0, 5.0, 12.0)):
        for q in TABLE:
            assert q.check(p[q.name]) is None, q.check(p[q.name])
        assert p["K_i"] >= p["K_gen"], "the slave refuses K_i < K_gen"
        super().__init__(regimes_seen(Absorber(p)), {cid: Native(L, p) for cid, L in libs.items()}, py_state, NAMES)
        self.start(*start)

    def run(self, drive, h, t_end):
        """drive(t) -> (x, v, R_load, v_bus) sent at the start of each step"""
        t0 = self.py.t
        for k in range(int(round(t_end / h))):
            t = t0 + k * h
            self.step(*drive(t), h, f"t = {t:.6g}")


def P(**over):
    p = dict(DEFAULTS)
    p.update(over)
    return p


def PROTO(**over):
    return P(**{**PROTOTYPE, **over})


# ------------------------------------------------------------------ inputs
def sine(amp, freq, offset=0.02, R_load=5.0, v_bus=12.0):
    """The bench sine: x and its instantaneous velocity at each step start."""
    w = 2.0 * math.pi * freq
    return lambda t: (offset + amp * math.sin(w * t), amp * w * math.cos(w * t), R_load, v_bus)


def triangle(speed, amp, offset=0.02, R_load=5.0, v_bus=12.0):
    """Constant |v| = speed between the turning points offset +- amp."""
    period = 4.0 * amp / speed

    def f(t):
        ph = (t / period) % 1.0
        if ph < 0.25:
            return offset + speed * ph * period, speed, R_load, v_bus
        if ph < 0.75:
            return offset + amp - speed * (ph - 0.25) * period, -speed, R_load, v_bus
        return offset - amp + speed * (ph - 0.75) * period, speed, R_load, v_bus
    return f


def with_R(drive, R_of_t):
    return lambda t: drive(t)[:2] + (R_of_t(t), drive(t)[3])


def with_bus(drive, bus_of_t):
    return lambda t: drive(t)[:3] + (bus_of_t(t),)


def chord(drive, h):
    """x at the step start and the chord velocity to the next step's x (no gap)."""
    return lambda t: (drive(t)[0], (drive(t + h)[0] - drive(t)[0]) / h) + drive(t)[2:]


def E(name):
    return lambda a: getattr(a, "E_" + name)


BACKLASH = P(backlash=0.002)

# each case: parameters, a list of segments (drive, h, duration) or ("start", x, v, R, v_bus),
# and what the Python run must show (so the case covers what its name says)
CASES = {
    "bench sine, mode 0 (R_comp / R_ext by direction)": (
        P(), [(sine(0.01, 2.0), 1e-3, 1.0)],
        lambda a, m: seen(a, "pol") == {1, -1} and seen(a, "band") == {1, 0, -1} and a.E_elec > 0),
    "bench sine, efficiency by power flow: back-driven pieces": (
        P(efficiency_model=1), [(sine(0.01, 3.0), 1e-3, 1.0)],
        lambda a, m: seen(a, "fwd") == {True, False} and a.E_gear > 0),
    "bench sine, efficiency model 0 (paper)": (
        P(efficiency_model=0), [(sine(0.01, 3.0), 1e-3, 1.0)],
        lambda a, m: seen(a, "fwd") == {True}),
    "prototype sine, R_load 1 Ohm": (
        PROTO(), [(sine(0.01, 2.0, R_load=1.0), 1e-3, 1.0)], lambda a, m: a.R_load == 1.0 and a.E_elec > 0),
    "prototype sine, R_load 20 Ohm": (
        PROTO(), [(sine(0.015, 1.5, R_load=20.0), 1e-3, 1.0)], lambda a, m: a.E_elec > 0),
    "prototype sine, R_load 200 Ohm": (
        PROTO(), [(sine(0.01, 4.0, R_load=200.0), 1e-3, 0.6)], lambda a, m: a.E_elec > 0),
    "prototype triangle 0.1 m/s, R_load 5 Ohm": (
        PROTO(), [(triangle(0.1, 0.01, R_load=5.0), 1e-3, 1.2)],
        lambda a, m: seen(a, "band") == {1, 0, -1} and a.E_fric > 0),
    "motorcycle triangle 0.3 m/s, mode 1, R_load 3 Ohm": (
        P(load_mode=1), [(triangle(0.3, 0.012, R_load=3.0), 1e-3, 0.8)], lambda a, m: a.E_copper > 0),
    "short circuit (R_load 1e-6 Ohm)": (
        PROTO(), [(sine(0.01, 2.0, R_load=1e-6), 1e-3, 0.6)],
        lambda a, m: a.E_copper > 1e3 * a.E_elec > 0),
    "open circuit (R_load 1e9 Ohm)": (
        PROTO(), [(sine(0.01, 2.0, R_load=1e9), 1e-3, 0.6)],
        lambda a, m: 0 < a.E_copper < 1e-6 * a.E_elec and a.E_fric > 0),
    "backlash 2 mm: the belt leaves both flanks": (
        BACKLASH, [(sine(0.01, 3.0), 1e-3, 1.0)], lambda a, m: seen(a, "bz") == {1, 0, -1}),
    "backlash with the bridge": (
        P(backlash=0.001, load_mode=2), [(sine(0.01, 3.0), 1e-3, 1.0)],
        lambda a, m: seen(a, "bz") == {1, 0, -1} and seen(a, "cond") == {1, 0, -1}),
    "end stops: both, several hits": (
        P(), [(sine(0.026, 1.5), 1e-3, 2.0)],
        lambda a, m: a.stop_hits >= 4 and a.E_stop > 0 and any("compression" in x for x in m)
        and any("extension" in x for x in m)),
    "end stop at full compression, slow, with chord velocities": (
        P(), [(chord(sine(0.03, 0.5, offset=0.015), 1e-3), 1e-3, 2.0)],
        lambda a, m: a.stop_hits >= 1 and a.E_stop > 0),
    "load_mode 2: bridge at a constant v_bus": (
        P(load_mode=2), [(sine(0.016, 3.5, v_bus=12.0), 1e-3, 1.0)],
        lambda a, m: seen(a, "cond") == {1, 0, -1} and a.E_diode > 0 and a.E_elec > 0),
    "load_mode 2: bridge with a swinging v_bus": (
        P(load_mode=2), [(with_bus(sine(0.016, 3.5), lambda t: 12.5 + 2.0 * math.sin(2 * math.pi * 7.0 * t)),
                          1e-3, 1.0)],
        lambda a, m: seen(a, "cond") == {1, 0, -1} and a.E_elec > 0),
    "load_mode 2: v_bus 0 (conducts above 2 V_f)": (
        P(load_mode=2), [(sine(0.01, 2.0, v_bus=0.0), 1e-3, 0.6)], lambda a, m: seen(a, "cond") == {1, 0, -1}),
    "load_mode 2, efficiency model 0": (
        P(load_mode=2, efficiency_model=0), [(sine(0.016, 3.5), 1e-3, 0.6)],
        lambda a, m: seen(a, "cond") == {1, 0, -1} and seen(a, "fwd") == {True}),
    "output_mode 0 (end of step)": (
        P(output_mode=0), [(sine(0.01, 2.0), 1e-3, 0.5)], lambda a, m: a.F_out == a.F_end != a.F_mean),
    "output_mode 1 (mean)": (
        P(output_mode=1), [(sine(0.01, 2.0), 1e-3, 0.5)], lambda a, m: a.F_out == a.F_mean != a.F_end),
    "output_mode 2 (extrapolated)": (
        P(output_mode=2), [(sine(0.01, 2.0), 1e-3, 0.5)],
        lambda a, m: a.F_out == 2.0 * a.F_mean - a.F_mean_prev != a.F_mean),
    "R_load switching every 37 ms": (
        PROTO(), [(with_R(sine(0.01, 2.0), lambda t: (2.0, 40.0, 0.5, 7.0)[int(t / 0.037) % 4]), 1e-3, 1.0)],
        lambda a, m: a.E_elec > 0),
    "R_load switching with steps longer than h_max (2.5 ms)": (
        PROTO(), [(with_R(sine(0.01, 2.0), lambda t: (3.0, 8.0)[int(t / 0.04) % 2]), 2.5e-3, 1.0)],
        lambda a, m: a.E_elec > 0 and a.steps == 400),
    "R_load switching to an open circuit (the power-balance books of a stiff piece)": (
        P(load_mode=1), [(with_R(sine(0.01, 2.0), lambda t: (5.0, 1e9)[int(t / 0.01) % 2]), 1e-3, 0.2)],
        lambda a, m: 0 < a.E_elec < a.E_mech),
    "open-circuit compression, 3 Ohm extension (the load switches at each reversal)": (
        P(R_comp=1e9, c_c=2e5), [(sine(0.02, 10.0), 1e-3, 0.2)], lambda a, m: 0 < a.E_elec < a.E_mech),
    "K_i above K_gen (machine loss), viscous friction": (
        P(K_i=0.11, f_vi=2e-5), [(sine(0.01, 2.0), 1e-3, 0.5)], lambda a, m: a.E_machine > 0),
    "no friction (T_cu = f_vi = 0)": (
        P(T_cu=0.0), [(sine(0.01, 2.0), 1e-3, 0.5)], lambda a, m: a.E_fric == 0.0 and not a.has_fric),
    "steps longer than h_max (2.5 ms: 3 substeps)": (
        P(), [(sine(0.01, 2.0), 2.5e-3, 1.0)], lambda a, m: a.steps == 400),
    "variable step sizes": (
        BACKLASH, [(sine(0.01, 2.0), h, 0.1) for h in (1e-3, 2.5e-4, 2e-3, 7e-4, 1.5e-3, 1e-4, 1e-3)] * 2,
        lambda a, m: seen(a, "bz") == {1, 0, -1}),
    "restart via start()": (
        P(load_mode=2), [(sine(0.01, 2.0), 1e-3, 0.3), ("start", 0.01, 0.2, 5.0, 10.0),
                         (sine(0.015, 3.0, v_bus=10.0), 1e-3, 0.3)],
        lambda a, m: abs(a.t - 0.3) < 1e-9 and a.steps == 300),
    "start outside the stroke": (
        P(), [("start", -0.003, 0.0, 5.0, 12.0), (sine(0.002, 2.0, offset=-0.003), 1e-3, 0.5)],
        lambda a, m: a.E_stop > 0 and a.stop_hits == 0 and a.outside and not m),
}


def _random_params(seed):
    """A parameter set within the table ranges: every real entry log-uniform within a
    factor 3 of its default (clipped to its range; a zero default stays zero but for
    backlash and f_vi), the switches uniform; K_i >= K_gen as the slave demands."""
    rng = random.Random(seed)
    p = {}
    for q in TABLE:
        if q.kind == "integer":
            p[q.name] = rng.randint(int(q.lo), int(q.hi))
            continue
        base = q.value if q.value != 0.0 else {"backlash": 1e-3, "f_vi": 1e-5}.get(q.name, 0.0)
        val = base * math.exp(rng.uniform(-1.1, 1.1))
        if q.name.startswith("eta_"):
            val = rng.uniform(0.6, 1.0)
        p[q.name] = min(max(val, q.lo), q.hi)
    p["K_i"] = max(p["K_i"], p["K_gen"])
    p["h_warn"] = max(p["h_warn"], 2e-3)
    return p


for _seed in range(8):
    CASES[f"random parameter set {_seed}"] = (
        _random_params(_seed), [(sine(0.015, 3.0, R_load=4.0, v_bus=10.0), 1e-3, 0.5)],
        lambda a, m: a.E_mech != 0.0 and len(a.seen) >= 3)


# ------------------------------------------------------------------ tests
def test_params_struct_is_the_python_table(lib):
    """SpEhsaParams: one field per TABLE entry, same names, order and types."""
    native_compare.assert_params_struct_is_the_table(lib, Params, TABLE)


@pytest.mark.parametrize("name", list(CASES))
def test_c_equals_python_every_step(libs, name):
    """Every state variable, output and warning text equal to the last bit after
    every step, with every compiler."""
    native_compare.run_case(Compare, CASES, libs, name).assert_bit_identical(name)


def test_long_run_through_cache_clears(libs):
    """20 s (20000 steps of 1 ms) of a sine into the end stops in load_mode 1, with
    R_load stepping through 24 values (one every 40 ms): several hundred update keys,
    so the C table empties itself again and again while the Python keeps its dicts;
    the results stay the Python's to the last bit."""
    Rs = [0.5 * 1.25 ** k for k in range(24)]
    cmp = Compare(libs, PROTO())
    drive = with_R(sine(0.024, 1.5), lambda t: Rs[int(t / 0.04 + 1e-9) % len(Rs)])
    clears = {cid: 0 for cid in cmp.cs}
    last = {cid: 0 for cid in cmp.cs}
    for k in range(20000):
        cmp.step(*drive(k * 1e-3), 1e-3, f"step {k}")
        for cid, c in cmp.cs.items():
            used = c.lib.probe_cache_used(c.mem)
            clears[cid] += used < last[cid]
            last[cid] = used
    cmp.assert_bit_identical("long run")
    assert cmp.py.stop_hits >= 40 and all(n >= 3 for n in clears.values()), (cmp.py.stop_hits, clears)


@pytest.mark.parametrize("seed", range(4))
def test_random_inputs_and_steps(libs, seed):
    """A host that jumps: a random walk of x across both stops with random (not
    consistent) velocities, step sizes from 50 us to 3 ms, R_load and v_bus from small
    sets changing at random, under random parameters of every load and output mode.
    Bit-identical after every step."""
    rng = random.Random(100 + seed)
    p = _random_params(1000 + seed)
    p["load_mode"] = seed % 3
    cmp = Compare(libs, p)
    x, stroke = 0.5 * p["stroke"], p["stroke"]
    R, vb = 5.0, 12.0
    for k in range(1500):
        x = min(max(x + rng.gauss(0.0, 0.04 * stroke), -0.2 * stroke), 1.2 * stroke)
        v = rng.gauss(0.0, 0.3)
        if rng.random() < 0.05:
            R = rng.choice([0.3, 2.0, 5.0, 40.0, 1e9])
        if rng.random() < 0.05:
            vb = rng.choice([0.0, 6.0, 12.0, 14.4])
        h = rng.choice([5e-5, 2.5e-4, 1e-3, 1e-3, 1e-3, 3e-3])
        cmp.step(x, v, R, vb, h, f"step {k}")
    cmp.assert_bit_identical(f"random inputs {seed}")
    assert cmp.py.stop_hits >= 3 and len(cmp.py.seen) >= 6, (cmp.py.stop_hits, cmp.py.seen)


def test_derived_values_and_calculated_parameters(lib):
    """Absorber._derive, drivetrain.m_eq, generator.c_eq / k_eq / dead band,
    friction and end-stop functions: the Python's values to the last bit."""
    for seed, p in [(None, P()), (None, PROTO())] + [(s, _random_params(s)) for s in range(20)]:
        c = Native(lib, p)
        out = (ctypes.c_double * len(DERIVED_CONSTANTS))()
        lib.probe_derived(c.mem, out)
        assert list(out) == py_derived(Absorber(p)), seed
        cp = ctypes.byref(c.params)
        assert lib.drivetrain_m_eq(cp) == drivetrain.m_eq(p)
        for R in (p["R_comp"], p["R_ext"], 1e-6, 1e9):
            assert lib.generator_c_eq(cp, R) == generator.c_eq(p, R)
            for w in (0.0, 3.0, 60.0, 2e4):
                assert lib.generator_c_eq_at(cp, R, w) == generator.c_eq(p, R, w)
                assert lib.generator_k_eq(cp, R, w) == generator.k_eq(p, R, w)
        for vb in (0.0, 12.0, 14.4):
            assert lib.generator_dead_band_velocity(cp, vb) == generator.dead_band_velocity(p, vb)
            assert lib.generator_bridge_threshold(vb, p["V_f"]) == generator.bridge_threshold(vb, p["V_f"])
        for w in (-10.0, -0.5, -0.2, 0.0, 0.3, 0.5, 7.0):
            assert lib.friction_torque(w, p["T_cu"], p["f_vi"], p["omega_eps"]) == \
                friction.friction_torque(w, p["T_cu"], p["f_vi"], p["omega_eps"])
        for band in (-1, 0, 1):
            out2 = (ctypes.c_double * 2)()
            lib.probe_friction_affine(band, p["T_cu"], p["f_vi"], p["omega_eps"], out2)
            assert tuple(out2) == friction.friction_affine(band, p["T_cu"], p["f_vi"], p["omega_eps"])


def test_endstop_step_every_branch(lib):
    """endstop_step over entries, exits, crossings of both stops, resting in contact
    (v = 0) and separating faster than the rubber recovers (the relaxation loss)."""
    rng = random.Random(5)
    stroke, k, c = 0.04, 5e5, 2e3
    relax = cross = 0
    for _ in range(4000):
        x0 = rng.choice([-0.003, 0.0, 0.04, 0.043, 0.02]) + rng.uniform(-0.004, 0.004)
        v = rng.choice([0.0, rng.uniform(-2.0, 2.0), rng.uniform(-0.05, 0.05)])
        h = rng.choice([1e-4, 1e-3, 5e-3])
        out = (ctypes.c_double * 3)()
        lib.probe_endstop(x0, v, h, stroke, k, c, out)
        py = endstop.endstop_step(x0, v, h, stroke, k, c)
        assert tuple(out) == py, (x0, v, h)
        relax += py[1] > 0 and v * (x0 - 0.02) < 0 and abs(v) > 0.5
        cross += (x0 - stroke) * (x0 + v * h - stroke) < 0 or x0 * (x0 + v * h) < 0
        for x in (x0, x0 + v * h):
            assert lib.endstop_energy(x, stroke, k) == endstop.endstop_energy(x, stroke, k)
    assert relax > 50 and cross > 50


def test_expm_is_the_python_expm(lib):
    """linalg_expm_minus_identity and linalg_expm against the Python's on random 12 x 12 (and smaller) matrices of
    norms from 1e-13 (no squaring) to 1e6 (about 25 squarings), half the entries zero;
    the large ones made stable (Gershgorin: a negative diagonal dominating its row) as
    a passive regime's are, so that exp does not overflow."""
    rng = random.Random(11)
    squarings = set()
    for trial in range(60):
        n = rng.choice([3, 6, 12])
        scale = 10.0 ** rng.uniform(-13, 6)
        a = [[(rng.gauss(0, 1) * scale if rng.random() < 0.5 else 0.0) for _ in range(n)] for _ in range(n)]
        if scale > 1.0:
            for r in range(n):
                a[r][r] = -1.1 * sum(abs(v) for v in a[r]) - scale
        norm = max(sum(abs(v) for v in row) for row in a)
        squarings.add(max(0, math.ceil(math.log2(norm / 0.5)) + 1) if norm > 0.5 else 0)
        flat = (ctypes.c_double * (n * n))(*[v for row in a for v in row])
        for minus_identity, f in ((1, linalg.expm_minus_identity), (0, linalg.expm)):
            out = (ctypes.c_double * (n * n))()
            assert lib.probe_expm(n, flat, out, minus_identity) == 0
            want = f(a)
            assert list(out) == [v for row in want for v in row], (f.__name__, trial, n, scale)
    assert 0 in squarings and max(squarings) > 20


def test_stored_energy_uses_pow_as_python_does(lib):
    """CPython's u ** 2 is libm pow(u, 2.0), not u * u: they differ in the last bit
    for about one argument in 1200. Where they do, the C must give the pow value."""
    xs = [0.3 + k * 1.2345678901e-4 for k in range(40000)]
    xs = [x for x in xs if x ** 2 != x * x][:20]
    assert len(xs) >= 5, "pow(x, 2) and x * x no longer differ here: the check is void"
    py = Absorber(P())
    c = Native(lib, P())
    for x in xs:
        py.u, py.i, py.x = x, 7.0 * x, 0.04 + x / 100.0
        lib.probe_set_ui(c.mem, x, 7.0 * x, 0.04 + x / 100.0)
        assert lib.absorber_stored_energy(c.mem) == py.stored_energy()


def test_restored_state_gives_the_same_future_whatever_the_cache_holds(lib):
    """The state struct alone carries the future: restored after other steps (which
    filled the cache with other keys) or with the cache emptied, the run continues bit
    for bit as the uninterrupted one and as the Python restored the way the slave
    restores it (a new Absorber, the state attributes set)."""
    p = P(backlash=0.001, load_mode=2)
    drive = sine(0.026, 2.0)
    ref = Compare({"c": lib}, p)
    ref.run(drive, 1e-3, 0.3)
    c = ref.cs["c"]
    saved = c.save()
    py_saved = {k: getattr(ref.py, k) for k in Absorber.STATE}
    tail = [drive(0.3 + k * 1e-3) + (1e-3,) for k in range(400)]
    hits = ref.py.stop_hits
    expect = []
    for args in tail:
        ref.step(*args, "tail")
        expect.append(c.state())
    assert ref.unequal["c"] == 0 and ref.py.stop_hits > hits, "the tail must hit a stop"
    for scramble in ("other steps", "cache cleared"):
        c.restore(saved)
        if scramble == "other steps":
            for h in (3e-3, 7e-4, 2e-2):
                c.step(0.03, -0.5, 5.0, 3.0, h)
        else:
            lib.absorber_cache_clear(c.mem)
        c.restore(saved)
        for args, want in zip(tail, expect):
            c.step(*args)
            assert c.state() == want, scramble
    py = Absorber(p)
    py.start(0.02, 0.0, 5.0, 12.0)
    for k, v in py_saved.items():
        setattr(py, k, dict(v) if isinstance(v, dict) else v)
    for args in tail:
        py.step(*args)
    assert py_state(py) == expect[-1]


def test_two_instances_interleaved_are_independent(lib):
    """Two absorbers with different parameters stepped alternately give what each
    gives alone."""
    pa, pb = P(backlash=0.002), PROTO(load_mode=1)
    da, db = sine(0.026, 2.0), sine(0.01, 3.0, R_load=2.0)
    alone = {}
    for key, p, drive in (("a", pa, da), ("b", pb, db)):
        c = Native(lib, p)
        c.start(0.02, 0.0, 5.0, 12.0)
        alone[key] = []
        for k in range(500):
            c.step(*drive(k * 1e-3), 1e-3)
            alone[key].append(c.state())
    ca, cb = Native(lib, pa), Native(lib, pb)
    ca.start(0.02, 0.0, 5.0, 12.0)
    cb.start(0.02, 0.0, 5.0, 12.0)
    for k in range(500):
        ca.step(*da(k * 1e-3), 1e-3)
        cb.step(*db(k * 1e-3), 1e-3)
        assert ca.state() == alone["a"][k] and cb.state() == alone["b"][k], k


def test_messages_that_do_not_fit_are_left_out_whole_and_counted(lib):
    """The stroke-left warning: written whole when it fits, else left out; counted
    either way."""
    py = Absorber(P())
    py.start(0.039, 0.5, 5.0, 12.0)
    texts = list(py.step(0.039, 0.5, 5.0, 12.0, 4e-3))
    assert len(texts) == 1 and "stroke left" in texts[0]
    for size in (0, 1, len(texts[0]), len(texts[0]) + 1):
        c = Native(lib, P(), msg_size=max(size, 1))
        c.start(0.039, 0.5, 5.0, 12.0)
        n = lib.absorber_step(c.mem, 0.039, 0.5, 5.0, 12.0, 4e-3, c.msg if size else None, size)
        assert n == 1
        got = c.msg.value.decode() if size else ""
        assert got == (texts[0] if size > len(texts[0]) else "")


@pytest.mark.parametrize("h", [0.0, -1e-3, math.nan, math.inf])
def test_step_refuses_a_step_it_cannot_take_and_keeps_the_state(lib, h):
    c = Native(lib, P())
    c.step(0.02, 0.1, 5.0, 12.0, 1e-3)
    before = c.state()
    n, texts = c.step(0.02, 0.1, 5.0, 12.0, h)
    assert n == -1 and "refused" in texts[0] and c.state() == before


def test_step_refuses_more_substeps_than_its_limit_instead_of_looping(lib):
    """h_max = 1e-6 s is the smallest the table accepts; a step of 20 s (the slave
    warns above h_warn but takes it) would take 2e7 substeps, which the Python runs
    for ten minutes and more (the glue's own limit on substeps is far lower). The C
    refuses it with the state kept, and takes what it can."""
    p = P(h_max=1e-6)
    assert all(q.check(p[q.name]) is None for q in TABLE)
    c = Native(lib, p)
    before = c.state()
    n, texts = c.step(0.02, 0.1, 5.0, 12.0, 20.0)
    assert n == -1 and "substeps" in texts[0] and c.state() == before
    n, texts = c.step(0.02, 0.01, 5.0, 12.0, 1.0)    # 1e6 substeps, inside the stroke: taken
    assert n == 0 and c.state() != before, texts


def test_step_refuses_an_update_the_python_cannot_form(lib):
    """The physics does not rely on the glue for this: with L_i = 1e-308 H (below the
    table's 10 uH, the glue refuses it) the regime matrix holds K_gen G / L_i = inf and the
    Python's expm raises OverflowError. The C refuses the step and keeps the state
    instead of returning NaN."""
    p = P(L_i=1e-308)
    assert BY_NAME["L_i"].check(p["L_i"]) is not None
    with pytest.raises(OverflowError):
        Absorber(p).step(0.02, 0.1, 5.0, 12.0, 1e-3)
    c = Native(lib, p)
    before = c.state()
    n, texts = c.step(0.02, 0.1, 5.0, 12.0, 1e-3)
    assert n == -1 and "not finite" in texts[0] and c.state() == before


def test_struct_sizes(lib):
    """The state the glue copies is small; the cache is most of the instance."""
    state, cache, total = lib.probe_sizeof_state(), lib.probe_sizeof_cache(), lib.probe_sizeof_absorber()
    print(f"\nsizeof AbsorberState {state} B, AbsorberCache {cache} B, Absorber {total} B")
    assert state < 400 and total < 100000 and cache > total / 2

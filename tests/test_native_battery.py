"""The native BatteryCircuit physics (native/battery, C99) against the Python physics
(fmu_src/battery): the same inputs through both, every state variable and output
compared after every step.

The C is compiled here into a shared library (gcc, and `python -m ziglang cc` for the
x86_64 glibc 2.17 target the native FMU ships) with a small probe generated from the
Python's own lists (params.TABLE, circuit_state_names(), ENERGY_TERMS), so a field
that one side has and the other lacks fails to compile or to match. The C mirrors the
Python operation for operation and links the same libm in this process, so the claim
is bit-identity: every value equal to the last bit, every event text equal. Each case
also asserts that it reached the regime it is named for.
"""

import ctypes
import math
import subprocess

import pytest

from fmu_src.battery import controller
from fmu_src.battery.circuit import ENERGY_TERMS, Circuit, circuit_state_names
from fmu_src.battery.params import DEFAULTS, TABLE, cross_check
from fmu_src.params_table import check_all

from conftest import ROOT
import native_compare
from native_compilers import compiler_fixtures

SRC = ROOT / "native" / "battery"
UTIL = ROOT / "native" / "util"
SOURCES = [SRC / f for f in ("circuit.c", "cell.c", "controller.c", "ocv.c", "coupling.c")] + [UTIL / "textlog.c"]
FLAGS = ["-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Wpedantic", "-Werror",
         "-fPIC", "-shared"]


# ------------------------------------------------------------------ build
def _state_fields():
    """(Python name, C expression) of every number in circuit_state_names(); the
    dicts E and P expanded over ENERGY_TERMS (C: s.E[TERM_k])."""
    out = []
    for name in circuit_state_names():
        if name in ("E", "P"):
            out += [(f"{name}[{k}]", f"c->s.{name}[TERM_{k}]") for k in ENERGY_TERMS]
        else:
            out.append((name, f"c->s.{name}"))
    return out


FIELDS = _state_fields()
# what the FMU outputs beyond the state: functions of it
DERIVED = ("loss_energy", "stored_energy", "balance_residual")
NAMES = [n for n, _ in FIELDS] + list(DERIVED)


def _probe_source():
    names = [p.name for p in TABLE]
    lines = ["#include <stddef.h>", '#include "circuit.h"',
             "size_t probe_sizeof_circuit(void) { return sizeof(Circuit); }",
             "size_t probe_sizeof_state(void) { return sizeof(CircuitState); }",
             "size_t probe_sizeof_cache(void) { return sizeof(CircuitCache); }",
             "size_t probe_sizeof_params(void) { return sizeof(BatteryParams); }",
             "static const size_t offsets[] = {"
             + ", ".join(f"offsetof(BatteryParams, {n})" for n in names) + "};",
             "static const size_t sizes[] = {"
             + ", ".join(f"sizeof(((BatteryParams *)0)->{n})" for n in names) + "};",
             "size_t probe_param_offset(int i) { return offsets[i]; }",
             "size_t probe_param_size(int i) { return sizes[i]; }",
             "void probe_state(const Circuit *c, double *out) {"]
    lines += [f"    out[{j}] = (double)({expr});" for j, (_, expr) in enumerate(FIELDS)]
    lines += [f"    out[{len(FIELDS) + j}] = circuit_{name}(c);" for j, name in enumerate(DERIVED)]
    lines += ["}",
              "void probe_save(const Circuit *c, CircuitState *to) { *to = c->s; }",
              "void probe_restore(Circuit *c, const CircuitState *from) { c->s = *from; }",
              "void probe_set_v(Circuit *c, double v, double v1) { c->s.v = v; c->s.v1 = v1; }",
              "double probe_h_sub(const Circuit *c) { return c->h_sub; }"]
    return "\n".join(lines) + "\n"


class Params(ctypes.Structure):
    """BatteryParams, built from params.TABLE (the C struct must have this layout)."""
    _fields_ = [(p.name, ctypes.c_int if p.kind == "integer" else ctypes.c_double) for p in TABLE]


def build(cc, d):
    """Compile native/battery and the probe with ``cc`` into d; the loaded library."""
    (d / "probe.c").write_text(_probe_source())
    so = d / "libbattery.so"
    r = subprocess.run(cc + FLAGS + [f"-I{SRC}", f"-I{UTIL}", "-o", str(so)] + [str(f) for f in SOURCES]
                       + [str(d / "probe.c"), "-lm"], capture_output=True, text=True)
    assert r.returncode == 0, f"{' '.join(cc)} failed:\n{r.stderr}"
    L = ctypes.CDLL(str(so))
    vp, dbl, size = ctypes.c_void_p, ctypes.c_double, ctypes.c_size_t
    for name, res, args in (
            ("circuit_init", None, [vp, ctypes.POINTER(Params)]),
            ("circuit_start", None, [vp, dbl]),
            ("circuit_step", ctypes.c_int, [vp, dbl, dbl, ctypes.c_char_p, size]),
            ("circuit_stored_energy", dbl, [vp]),
            ("circuit_loss_energy", dbl, [vp]),
            ("circuit_cache_clear", None, [vp]),
            ("circuit_h_couple_max", dbl, [ctypes.POINTER(Params)]),
            ("circuit_tau_bus", dbl, [ctypes.POINTER(Params)]),
            ("probe_sizeof_circuit", size, []), ("probe_sizeof_state", size, []),
            ("probe_sizeof_cache", size, []), ("probe_sizeof_params", size, []),
            ("probe_param_offset", size, [ctypes.c_int]), ("probe_param_size", size, [ctypes.c_int]),
            ("probe_state", None, [vp, ctypes.POINTER(dbl)]),
            ("probe_save", None, [vp, vp]), ("probe_restore", None, [vp, vp]),
            ("probe_set_v", None, [vp, dbl, dbl]), ("probe_h_sub", dbl, [vp])):
        f = getattr(L, name)
        f.restype, f.argtypes = res, args
    return L


builds, lib, libs = compiler_fixtures(build, "native_battery")


class Native(native_compare.Native):
    """One C Circuit in a ctypes buffer, with the Python Circuit's interface."""

    PREFIX, PARAMS, TABLE, NAMES, MSG_SIZE = "circuit", Params, TABLE, NAMES, 1 << 20


def py_state(c):
    out = []
    for name, _ in FIELDS:
        if "[" in name:
            d, k = name[:-1].split("[")
            out.append(float(getattr(c, d)[k]))
        else:
            out.append(float(getattr(c, name)))
    return out + [float(getattr(c, name)()) for name in DERIVED]


class Compare(native_compare.Compare):
    """The Python circuit beside one C circuit per library (``native_compare.Compare``);
    the inputs are (i_in,)."""

    def __init__(self, libs, p):
        assert not check_all(TABLE, p) and not cross_check(p), "the parameters must be ones the FMU accepts"
        super().__init__(Circuit(p), {cid: Native(L, p) for cid, L in libs.items()}, py_state, NAMES)

    def run(self, i_in, h, t_end):
        t = 0.0
        for k in range(int(round(t_end / h))):
            i = i_in(t) if callable(i_in) else i_in
            self.step(i, h, f"t = {self.py.t:.6g}")
            t = (k + 1) * h


def P(**over):
    p = dict(DEFAULTS)
    p.update(over)
    return p


def rectified_sine(I, f):
    """|sin|: the bridge's i_dc on a sine stroke"""
    return lambda t: I * abs(math.sin(2.0 * math.pi * f * t))


def rectified_cube(I, f):
    """|sin|^3: every half-wave a pulse"""
    return lambda t: I * abs(math.sin(2.0 * math.pi * f * t)) ** 3


def pulses(I, f):
    """sin^3 half-waves: the rectifier's current on a road's bumps"""
    return lambda t: I * max(0.0, math.sin(2.0 * math.pi * f * t)) ** 3


NON_DEFAULT = dict(C_bus=0.02, Q_nom=0.004, soc0=0.97, R_0=0.05, R_1=0.02, C_1=500.0, R_s=0.02, V_max=14.5,
                   V_rec=13.5, dump_latch=0, V_dump=14.3, R_slope=0.008, R_dump=0.4, P_aux_nom=20.0, V_lvd=10.5,
                   V_lvd_on=12.5, h_int=2.0e-4, R_src=0.2)


# a small battery near full with an aux load: it reaches the cut-off, and the load
# brings the terminal voltage back to V_rec
HYSTERESIS = P(soc0=0.995, Q_nom=0.002, P_aux_nom=50.0, V_rec=13.7)

# each case: parameters, a list of segments (input, h, duration) or ("start", i_in),
# and what the Python run must show (so the case covers what its name says)
CASES = {
    "constant 10 A": (P(), [(10.0, 1e-3, 3.0)], lambda c, m: c.closed and c.i_b > 9.0),
    "rectified sine 40 A 5 Hz": (P(), [(rectified_sine(40.0, 5.0), 1e-3, 4.0)], lambda c, m: c.E["R_1"] > 0),
    "pulses through every regime": (
        P(soc0=0.99, Q_nom=0.003, P_aux_nom=30.0, V_rec=13.9), [(pulses(60.0, 1.0), 1e-3, 2.0)],
        lambda c, m: c.cutoffs >= 1 and any("closed" in x for x in m) and all(c.E[k] != 0.0 for k in ENERGY_TERMS)),
    "cut-off at V_max and back (hysteresis)": (
        HYSTERESIS, [(10.0, 1e-3, 0.6), (0.0, 2e-3, 20.0)],
        lambda c, m: any("opened" in x for x in m) and any("charge path closed" in x for x in m)),
    "cut-off, dump_latch 0": (
        P(soc0=0.996, Q_nom=0.2, dump_latch=0, V_dump=14.0), [(10.0, 1e-3, 0.2)],
        lambda c, m: c.cutoffs == 1 and c.V_set == 14.0 and c.dump_mode == controller.DUMP_REGULATING),
    "dump regulating": (
        P(soc0=1.0, dump_latch=0, V_dump=14.5), [(10.0, 1e-3, 0.3)],
        lambda c, m: c.dump_mode == controller.DUMP_REGULATING),
    "dump saturating": (
        P(soc0=1.0, dump_latch=0, V_dump=14.5), [(80.0, 1e-3, 0.6)],
        lambda c, m: c.dump_mode == controller.DUMP_FULL),
    "dump switching off/regulating/full": (
        P(soc0=1.0), [(rectified_sine(80.0, 3.0), 1e-3, 2.0)],
        lambda c, m: c.E["dump"] > 0.0),
    "aux load: low-voltage disconnect and reconnect": (
        P(soc0=0.08, Q_nom=0.002, P_aux_nom=50.0), [(0.0, 1e-2, 20.0), (20.0, 1e-3, 3.0)],
        lambda c, m: any("disconnected" in x for x in m) and any("reconnected" in x for x in m)),
    "soc above 1 (no cut-off)": (
        P(soc0=0.999, Q_nom=0.0005, V_max=20.0, V_rec=19.0), [(20.0, 1e-3, 0.5)],
        lambda c, m: c.soc > 1.0 and any("left [0, 1]" in x for x in m)),
    "soc below 0 (aux load, low LVD)": (
        P(soc0=0.01, Q_nom=0.0002, P_aux_nom=100.0, V_lvd=1.0, V_lvd_on=2.0), [(0.0, 1e-3, 1.0)],
        lambda c, m: c.soc < 0.0 and any("left [0, 1]" in x for x in m)),
    "restart via start()": (
        P(soc0=0.99, Q_nom=0.003), [(pulses(60.0, 1.0), 1e-3, 2.0), ("start", 7.5), (7.5, 1e-3, 1.0),
                                     ("start", 0.0), (pulses(60.0, 2.0), 1e-3, 1.0)],
        lambda c, m: c.t == pytest.approx(1.0)),
    "variable step sizes": (
        HYSTERESIS, [(pulses(30.0, 2.0), h, 0.25) for h in (1e-3, 2.5e-3, 4e-4, 2e-2, 1e-3, 7e-3, 1e-4)] * 2,
        lambda c, m: c.cutoffs >= 1 and any("charge path closed" in x for x in m)),
    "non-default parameters": (
        P(**NON_DEFAULT), [(pulses(40.0, 2.0), 1e-3, 2.0)],
        lambda c, m: c.cutoffs >= 1 and c.E["aux"] > 0.0 and c.h_sub < 2.0e-4),
    "closing held off while it would exceed V_max (one cut-off per pulse)": (
        P(soc0=0.98, P_aux_nom=100.0, V_rec=13.6), [(rectified_cube(70.0, 2.5), 1e-3, 1.0)],
        lambda c, m: c.cutoffs == 5 and sum("charge path closed" in x for x in m) == 5),
    "R_0 = 0 (no RC time constant)": (
        P(R_0=0.0, soc0=0.99, Q_nom=0.003), [(pulses(60.0, 1.0), 1e-3, 4.0)],
        lambda c, m: c.cutoffs >= 1),
}
STEP_SIZES = (1e-4, 5e-4, 7e-4, 1e-3, 3e-3, 1e-2, 0.05)
for _h in STEP_SIZES:
    CASES[f"pulsed charge, hysteresis and aux at h = {_h:g} s"] = (
        HYSTERESIS, [(pulses(30.0, 2.0), _h, 1.0)],
        lambda c, m: c.cutoffs >= 1 and any("charge path closed" in x for x in m))


# ------------------------------------------------------------------ tests
def test_params_struct_is_the_python_table(lib):
    """BatteryParams: one field per TABLE entry, same names, order and types."""
    native_compare.assert_params_struct_is_the_table(lib, Params, TABLE)


@pytest.mark.parametrize("name", list(CASES))
def test_c_equals_python_every_step(libs, name):
    """Every state variable, output and event text equal to the last bit after
    every step, with every compiler."""
    native_compare.run_case(Compare, CASES, libs, name).assert_bit_identical(name)


def test_calculated_parameters(lib):
    for p in (P(), P(**NON_DEFAULT)):
        cp = Params(**p)
        assert lib.circuit_h_couple_max(ctypes.byref(cp)) == p["R_src"] * p["C_bus"]
        assert lib.circuit_tau_bus(ctypes.byref(cp)) == p["C_bus"] * (p["R_s"] + p["R_0"])
        assert lib.probe_h_sub(Native(lib, p).mem) == Circuit(p).h_sub


def test_stored_energy_uses_pow_as_python_does(lib):
    """CPython's v ** 2 is libm pow(v, 2.0), not v * v: they differ in the last bit
    for about one argument in 1200. Where they do, the C must give the pow value."""
    xs = [14.0 + k * 1.2345678901e-3 for k in range(20000)]
    xs = [x for x in xs if x ** 2 != x * x][:20]
    assert len(xs) >= 5, "pow(x, 2) and x * x no longer differ here: the check is void"
    py = Circuit(P())
    c = Native(lib, P())
    for x in xs:
        py.v, py.v1 = x, -x / 100.0
        lib.probe_set_v(c.mem, x, -x / 100.0)
        assert lib.circuit_stored_energy(c.mem) == py.stored_energy()


def test_restored_state_gives_the_same_future_whatever_the_cache_holds(lib):
    """The state struct alone carries the future: restored after other steps (which
    filled the cache with other step sizes and evicted this one's) or with the cache
    emptied, the run continues bit for bit as the uninterrupted one and as the
    Python restored the way the slave restores it."""
    i_in = pulses(30.0, 2.0)
    ref = Compare({"c": lib}, HYSTERESIS)
    ref.run(i_in, 1e-3, 0.5)
    c = ref.cs["c"]
    saved = c.save()
    py_saved = {k: (dict(v) if isinstance(v, dict) else v)
                for k, v in ((k, getattr(ref.py, k)) for k in circuit_state_names())}
    cutoffs = ref.py.cutoffs
    tail = [(i_in(0.5 + k * 1e-3), 1e-3) for k in range(500)]
    expect = []
    for i, h in tail:
        ref.step(i, h, "tail")
        expect.append(c.state())
    assert ref.unequal["c"] == 0 and ref.py.cutoffs > cutoffs, "the tail must switch regimes"
    for scramble in ("other steps", "cache cleared"):
        c.restore(saved)
        if scramble == "other steps":
            for h in (3e-3, 7e-4, 2e-2):
                c.step(80.0, h)
        else:
            lib.circuit_cache_clear(c.mem)
        c.restore(saved)
        for (i, h), want in zip(tail, expect):
            c.step(i, h)
            assert c.state() == want, scramble
    py = Circuit(HYSTERESIS)
    for k, v in py_saved.items():
        setattr(py, k, dict(v) if isinstance(v, dict) else v)
    for i, h in tail:
        py.step(i, h)
    assert py_state(py) == expect[-1]


def test_messages_that_do_not_fit_are_left_out_whole_and_counted(lib):
    """The buffer holds the first texts that fit whole, in order; the count is all."""
    p = P(soc0=0.995, Q_nom=0.002, P_aux_nom=50.0, V_rec=13.7)
    texts = Circuit(p).step(10.0, 0.6)      # one long step: the cut-off and more inside
    assert len(texts) >= 2
    whole = "\n".join(texts)
    for size in (0, 1, len(texts[0]), len(texts[0]) + 1, len(whole), len(whole) + 1):
        c = Native(lib, p, msg_size=max(size, 1))
        n = lib.circuit_step(c.mem, 10.0, 0.6, c.msg if size else None, size)
        assert n == len(texts)
        got = c.msg.value.decode() if size else ""
        kept = got.split("\n") if got else []
        assert kept == texts[:len(kept)]
        assert len(got) < max(size, 1)
        if len(kept) < len(texts):      # the next one would not have fitted
            assert len("\n".join(texts[:len(kept) + 1])) + 1 > size
    assert kept == texts


@pytest.mark.parametrize("h", [0.0, -1e-3, math.nan, math.inf])
def test_step_refuses_a_step_it_cannot_take_and_keeps_the_state(lib, h):
    c = Native(lib, P())
    c.step(10.0, 1e-3)
    before = c.state()
    n, texts = c.step(10.0, h)
    assert n == -1 and "refused" in texts[0] and c.state() == before


def test_step_refuses_more_substeps_than_its_limit_instead_of_looping(lib):
    """R_0 = 1e-12 Ohm passes the range check; the RC pair's time constant seen from
    the bus, C_1 R_1 R_0 / (R_1 + R_0) = 2e-9 s, becomes the substep, and a 1 s step
    would take 5e8 substeps (the Python loops for minutes; at R_0 = 1e-300, for ever)."""
    p = P(R_0=1e-12)
    assert not check_all(TABLE, p) and not cross_check(p)
    c = Native(lib, p)
    assert 1.0 / lib.probe_h_sub(c.mem) > 1e8
    before = c.state()
    n, texts = c.step(10.0, 1.0)
    assert n == -1 and "substeps" in texts[0] and c.state() == before
    n, _ = c.step(10.0, 1e-6)          # a step it can take still works
    assert n == 0 and c.state() != before


def test_struct_sizes(lib):
    """The state the glue copies is small; the cache is most of the instance."""
    state, cache, total = lib.probe_sizeof_state(), lib.probe_sizeof_cache(), lib.probe_sizeof_circuit()
    print(f"\nsizeof CircuitState {state} B, CircuitCache {cache} B, Circuit {total} B")
    assert state < 400 and total < 24000 and cache > total / 2

"""SpEhsa's fused fast forms against their readable definitions.

The regime has one definition, ``Absorber.regime`` (the key tuple), and one layout,
``REGIME_FIELDS``, from which the integer code, ``encode``, ``decode`` and the terms
the hot path adds derive. The hot path's ``_code`` closure is ``regime`` fused into
that integer for speed; it must be the same rule. So, for every load mode, with and
without backlash, with and without the direction-dependent efficiencies:

- every key the physics allows is reached (and only those: a polarity against the
  friction band, or a driving direction inside the backlash, cannot be), and at every
  state of the grid decode(_code(s)) is regime(s);
- the same on the boundaries between two regimes (the friction band edge
  G u = +-omega_eps, the backlash edges d = +-hb, the bridge's threshold
  emf = +-(v_bus + 2 V_f), zero belt power) and on random states about them.

The output force of a step is ``output_force`` of the parameter output_mode, and the
slave's input check (one chained test for the common case) accepts exactly the inputs
its case-by-case reasons accept.
"""

import itertools
import math
import random

import pytest

from fmu_src.sp_ehsa.absorber import N_REGIMES, REGIME_FIELDS, REGIME_TERM, Absorber, output_force
from fmu_src.sp_ehsa.params import parameter_set

CONFIGS = [dict(load_mode=m, backlash=b, efficiency_model=e)
           for m in (0, 1, 2) for b in (0.0, 4e-4) for e in (0, 1)]
IDS = [f"mode{c['load_mode']}-hb{c['backlash']:g}-em{c['efficiency_model']}" for c in CONFIGS]
V_BUSES = (0.0, 12.0)


def _absorber(cfg):
    return Absorber({**parameter_set("motorcycle"), **cfg})


def _allowed_keys(a):
    """The keys the regime rule can give for ``a``'s parameters, from the physics:
    the polarity is the direction of u only in load_mode 0; a rim speed past the
    friction band has the band's sign; no backlash means the belt always bites;
    inside the backlash the belt carries no force, so the power is never reversed;
    the direction counts only with efficiency_model 1; the bridge alone conducts
    either way or not at all."""
    keys = set()
    for pol, band, fwd, cond, bz in itertools.product(*(values for _, values in REGIME_FIELDS)):
        if a.mode != 0 and pol != 1:
            continue
        if a.mode == 0 and band != 0 and pol != band:
            continue
        if a.hb == 0.0 and bz != 1:
            continue
        if not fwd and (not a.use_direction or bz == 0):
            continue
        if a.mode != 2 and cond != 1:
            continue
        keys.add((pol, band, fwd, cond, bz))
    return keys


def _states(a, v_bus):
    """(d, u, i, v): every rim speed class (zero, inside the friction band, on its edge,
    past it, on and past the bridge threshold, both signs) x every stretch class
    (inside the play, on its edges, past them) x belt forces of both signs and zero x
    currents of both signs and zero."""
    th = (v_bus + a.Vd) / a.KgG
    us = {0.0}
    for s in (1.0, -1.0):
        us |= {s * 0.5 * a.eps / a.G, s * a.eps / a.G, s * 2.0 * a.eps / a.G, s * th, s * 2.0 * th, s * 0.3}
    hb = a.hb
    ds = {0.0, 1e-4, -1e-4, 2e-3, -2e-3}
    if hb:
        ds |= {hb, -hb, 0.5 * hb, -0.5 * hb, 1.5 * hb, -1.5 * hb, 3.0 * hb, -3.0 * hb}
    for d, u, i in itertools.product(sorted(ds), sorted(us), (0.0, 0.5, -0.5)):
        bz = 1 if (hb == 0.0 or d > hb) else (-1 if d < -hb else 0)
        spring = a.kc * (d - bz * hb) if bz else 0.0
        for f_b in (1000.0, -1000.0, 0.0):
            # the clamp speed that gives the belt force f_b (about: rounding), and plain ones
            yield d, u, i, u + (f_b - spring) / a.cc
        for v in (u, u + 0.2, u - 0.2, 0.0):
            yield d, u, i, v
    # zero belt power with the belt in contact: fb = 0 exactly (v - u = -k d / c)
    d = 2e-3 + hb
    yield d, 0.1, 0.0, 0.1 - a.kc * (d - hb) / a.cc


def _random_states(a, v_bus, n, seed):
    """States about every boundary: each coordinate a boundary value times 1 + a few
    ulps to a few per cent, or a plain random value."""
    rng = random.Random(seed)
    th = (v_bus + a.Vd) / a.KgG
    u_edges = [a.eps / a.G, th, 0.0, 0.3]
    d_edges = [a.hb, 0.0, 1e-3]

    def near(edges):
        x = rng.choice(edges) * rng.choice((1.0, -1.0))
        return x * (1.0 + rng.choice((0.0, 1e-16, -1e-16, 1e-9, -1e-9, 0.03, -0.03))) if x else rng.uniform(-1e-3, 1e-3)
    for _ in range(n):
        d, u = near(d_edges), near(u_edges)
        i = rng.choice((0.0, 0.0, rng.uniform(-1.0, 1.0)))
        yield d, u, i, u + rng.uniform(-0.3, 0.3)


@pytest.mark.parametrize("cfg", CONFIGS, ids=IDS)
def test_the_hot_path_code_is_the_regime_in_every_regime(cfg):
    a = _absorber(cfg)
    reached = set()
    for v_bus in V_BUSES:
        for d, u, i, v in _states(a, v_bus):
            key = a.regime(d, u, i, v, v_bus)
            code = a._code(d, u, i, v, v_bus)
            assert a.decode(code) == key, (d, u, i, v, v_bus, code)
            assert a.encode(key) == code
            reached.add(key)
    allowed = _allowed_keys(a)
    assert reached == allowed, (sorted(allowed - reached), sorted(reached - allowed))
    # every configuration has its own number of regimes (mode 2, backlash, em 1: 45)
    n = ((4 if a.mode == 0 else 3) * ((2 * 2 + 1) if a.use_direction else 3) if a.hb
         else (4 if a.mode == 0 else 3) * (2 if a.use_direction else 1)) * (3 if a.mode == 2 else 1)
    assert len(allowed) == n


@pytest.mark.parametrize("cfg", CONFIGS, ids=IDS)
def test_the_hot_path_code_is_the_regime_about_every_boundary(cfg):
    a = _absorber(cfg)
    for k, v_bus in enumerate(V_BUSES):
        for d, u, i, v in _random_states(a, v_bus, 3000, seed=k):
            assert a.decode(a._code(d, u, i, v, v_bus)) == a.regime(d, u, i, v, v_bus), (d, u, i, v, v_bus)


def test_the_code_is_the_mixed_radix_number_of_the_key():
    keys = list(itertools.product(*(values for _, values in REGIME_FIELDS)))
    assert N_REGIMES == len(keys) == 108
    codes = [Absorber.encode(k) for k in keys]
    assert sorted(codes) == list(range(N_REGIMES))        # dense: 0 .. 107, one per key
    assert all(Absorber.decode(c) == k and type(Absorber.decode(c)[2]) is bool for c, k in zip(codes, keys))
    # pol is the lowest digit, bz the highest: the terms the hot path adds
    assert REGIME_TERM["pol"] == {-1: 0, 1: 1} and REGIME_TERM["bz"] == {-1: 0, 0: 36, 1: 72}


def test_output_force_is_the_rule_of_each_output_mode():
    assert output_force(0, 3.0, 5.0, 4.0) == 3.0                 # end of step
    assert output_force(1, 3.0, 5.0, 4.0) == 5.0                 # mean
    assert output_force(2, 3.0, 5.0, 4.0) == 6.0                 # 2 mean - previous mean
    assert output_force(2, 3.0, 5.0, None) == 5.0                # first step: the mean


@pytest.mark.parametrize("output_mode", [0, 1, 2])
def test_the_step_force_is_force_output(output_mode):
    """step() writes out force_output(output_mode) (F_out); the two agree bit for bit on
    a run through the end stops, with backlash, and mode 2 extrapolates."""
    a = Absorber({**parameter_set("motorcycle"), "output_mode": output_mode, "backlash": 3e-4})
    h = 1e-3
    for k in range(1500):
        x0, x1 = (0.02 + 0.03 * math.sin(2 * math.pi * 2.0 * j * h) for j in (k, k + 1))
        prev = a.F_mean if k else None
        a.step(x0, (x1 - x0) / h, 5.0, 12.0, h)
        assert a.F_out == a.force_output(output_mode), k
        want = (a.F_end, a.F_mean, a.F_mean if prev is None else 2.0 * a.F_mean - prev)[output_mode]
        assert a.F_out == want, k
    assert a.stop_hits > 0


def _input_values(stroke):
    nan, inf = math.nan, math.inf
    return {"x": (0.0, stroke, -1.0, stroke + 1.0, -1.0000001, stroke + 1.0000001, 1.9, 2.5, nan, inf, -inf, "a"),
            "v": (0.0, 100.0, -100.0, 100.0000001, -100.0000001, nan, inf),
            "R_load": (5.0, 0.0, -1.0, 1e9, 1.0000001e9, nan, inf),
            "v_bus": (12.0, 0.0, -1e-9, 1e3, 1.0000001e3, nan, -inf)}


@pytest.mark.parametrize("load_mode", [0, 1, 2])
def test_the_input_check_accepts_exactly_what_its_reasons_accept(load_mode):
    """The fast test and the case-by-case reasons agree on every input at and past its
    limits (NaN, infinities, a string), one input off its start at a time."""
    from fmu_src.SpEhsa import SpEhsa
    s = SpEhsa(instance_name="inputs")
    s.load_mode = load_mode
    start = {n: getattr(s, n) for n in ("x", "v", "R_load", "v_bus")}
    refused = 0
    for name, values in _input_values(s.stroke).items():
        for value in values:
            setattr(s, name, value)
            reason = s._input_reason()
            assert s.check_inputs() == reason, (name, value)
            refused += reason is not None
            if reason is not None:
                assert name in reason, reason
            setattr(s, name, start[name])
    # x: 8 values refused, v: 4; R_load (5) only in load_mode 1, v_bus (4) only in 2
    assert refused == 12 + (0, 5, 4)[load_mode]

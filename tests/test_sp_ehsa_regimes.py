"""SpEhsa's regime has two definitions: ``Absorber.regime`` (the tuple, read by the
reference paths and the outputs) and the hot path's integer ``_code`` with ``decode``
and ``encode``. They must be one rule: on a grid of states through every regime, and on
its boundaries (the friction band edge G u = +-omega_eps, the backlash edges d = +-hb,
the bridge's threshold emf = +-(v_bus + 2 V_f), zero belt power), decode(_code(s)) is
regime(s), for every load mode, with and without backlash, with and without the
direction-dependent efficiencies."""

import itertools

import pytest

from fmu_src.sp_ehsa.absorber import Absorber
from fmu_src.sp_ehsa.params import parameter_set

CONFIGS = [dict(load_mode=m, backlash=b, efficiency_model=e)
           for m in (0, 1, 2) for b in (0.0, 4e-4) for e in (0, 1)]


def _grid(a, v_bus):
    """States (d, u, i, v) through every branch of the regime rule of ``a``."""
    hb = a.hb
    us = {0.0, 1e-3, -1e-3, 0.3, -0.3}
    us |= {s * a.eps / a.G for s in (1, -1)}                       # |G u| = omega_eps exactly
    us |= {s * (v_bus + a.Vd) / a.KgG for s in (1, -1)}            # emf = +-threshold exactly
    ds = {0.0, 1e-4, -1e-4, 2e-3, -2e-3}
    if hb:
        ds |= {hb, -hb, 0.5 * hb, -0.5 * hb, 1.5 * hb, -1.5 * hb}
    for d, u, i in itertools.product(sorted(ds), sorted(us), (0.0, 0.5, -0.5)):
        for v in (u, u + 0.2, u - 0.2, 0.0):
            yield d, u, i, v
    # zero belt power with the belt in contact: fb = 0 exactly (v - u = -k d / c)
    d = 2e-3 + hb
    yield d, 0.1, 0.0, 0.1 - a.kc * (d - hb) / a.cc


@pytest.mark.parametrize("cfg", CONFIGS, ids=[f"mode{c['load_mode']}-hb{c['backlash']:g}-em{c['efficiency_model']}"
                                              for c in CONFIGS])
def test_the_hot_path_code_is_the_regime(cfg):
    a = Absorber({**parameter_set("motorcycle"), **cfg})
    seen = set()
    for v_bus in (0.0, 12.0):
        for d, u, i, v in _grid(a, v_bus):
            key = a.regime(d, u, i, v, v_bus)
            code = a._code(d, u, i, v, v_bus)
            assert a.decode(code) == key, (d, u, i, v, v_bus, code)
            assert a.encode(key) == code
            seen.add(key)
    # the grid reaches every value of every component the configuration allows
    pols, bands, fwds, conds, bzs = (set(c) for c in zip(*seen))
    assert pols == ({-1, 1} if cfg["load_mode"] == 0 else {1})
    assert bands == {-1, 0, 1}
    assert fwds == ({False, True} if cfg["efficiency_model"] == 1 else {True})
    assert conds == ({-1, 0, 1} if cfg["load_mode"] == 2 else {1})
    assert bzs == ({-1, 0, 1} if cfg["backlash"] else {1})


def test_encode_and_decode_are_inverse_on_every_key():
    keys = list(itertools.product((-1, 1), (-1, 0, 1), (False, True), (-1, 0, 1), (-1, 0, 1)))
    codes = [Absorber.encode(k) for k in keys]
    assert sorted(codes) == list(range(len(keys)))        # dense: 0 .. 107, one per key
    assert all(Absorber.decode(c) == k for c, k in zip(codes, keys))


@pytest.mark.parametrize("output_mode", [0, 1, 2])
def test_the_step_force_is_force_output(output_mode):
    """step() writes out force_output(output_mode) (F_out); the two agree bit for bit on
    a run through the end stops, with backlash."""
    import math
    a = Absorber({**parameter_set("motorcycle"), "output_mode": output_mode, "backlash": 3e-4})
    h = 1e-3
    for k in range(1500):
        x0, x1 = (0.02 + 0.03 * math.sin(2 * math.pi * 2.0 * j * h) for j in (k, k + 1))
        a.step(x0, (x1 - x0) / h, 5.0, 12.0, h)
        assert a.F_out == a.force_output(output_mode), k
    assert a.stop_hits > 0

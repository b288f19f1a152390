"""Motorcycle4Dof's energy books close at the corners of its tyre and suspension ranges.

Every tyre and suspension parameter is set, one at a time, to each end of its documented
range (the others at their defaults, rear oil damper and rear stops on), and the vehicle
is driven with 1 ms steps and chord slopes over two roads: a 30 mm, 3 Hz sine (its rate
steps at every communication point, so each step kicks the fast modes) and the paper's
75 mm bump at 20 km/h (tyres leave the road, the fork and the shock hit their stops).
The audit W_road + W_shock - E_mech - losses must be within ``RTOL`` of the books.

What broke this before: a mode far faster than the piece was booked by Simpson's rule
as if it lasted the piece. At c_tyre_rear = 1e6 N.s/m the rear tyre's deflection rate,
kicked by the road rate's step, decays in m_wheel / c = 19 us, and Simpson weighed its
c v^2 with h/6 of a 1 ms piece: the books lost 2.5 % of themselves (E_residual -9.8 J,
E_tyre 122 J where a 10 us substep books 66 J), with status OK. A piece is now at most
``model.RESOLVE`` / lambda_max (lambda_max a bound on the fastest mode of the elements
acting), so each fast mode is resolved; the default parameter set keeps h_max.
"""

import math

import numpy as np
import pytest

from fmu_src.vehicle.elements import build_elements, rate_bound
from fmu_src.vehicle.model import BASE, STOP_DEPTH, Motorcycle
from fmu_src.vehicle.params import BY_NAME, DEFAULTS
from harness.units import kmh_to_ms

from test_motorcycle import FMU, bump, road_samples, run_fmu, run_physics

#: the audit's tolerance, relative to the books (sum of |terms| and |E_mech|): Simpson's
#: relative error on a term varying as exp(mu t) over a piece is about (mu h)^4 / 2880, and
#: at a piece of RESOLVE / lambda_max = 0.5 / lambda_max the fastest quadratic term has
#: mu h <= 1: 3.5e-4 of the fastest mode's share of the books, which is the whole of
#: them at worst (measured: 4e-5 at most, c_tyre_front = 1e6 N.s/m over the bump); at h_max
#: the defaults close to 1e-8 (bump) .. 2e-6 (white-noise slope)
RTOL = 3.5e-4

#: the tyre and suspension parameters whose range ends are driven
CORNER_PARAMS = ("k_tyre_front", "k_tyre_rear", "c_tyre_front", "c_tyre_rear", "k_fork", "c_fork_comp",
                 "c_fork_ext", "k_rear", "c_oil_comp", "c_oil_ext", "leverage_ratio", "k_stop_front",
                 "c_stop_front", "k_stop_rear", "c_stop_rear")
CORNERS = [(name, end) for name in CORNER_PARAMS for end in ("lo", "hi")]
#: the corners the bump drives too: the tyres (flight) and the stops (contact)
BUMP_PARAMS = ("k_tyre_front", "k_tyre_rear", "c_tyre_front", "c_tyre_rear", "k_stop_front", "c_stop_front",
               "k_stop_rear", "c_stop_rear")
H = 1e-3


def sine_road(n, h=H, amplitude=0.03, f=3.0):
    """Both wheels on a sine road (the same phase): (zf, zr) at t_k = k h, k = 0..n."""
    z = amplitude * np.sin(2.0 * np.pi * f * np.arange(n + 1) * h)
    return z, z


def bump_road(n, h=H):
    """The paper's 75 mm bump at 20 km/h, the front wheel 0.5 m before it."""
    return road_samples(bump(), kmh_to_ms(20.0), h, n, x0_front=0.5)


ROADS = {"sine": lambda: sine_road(150), "bump": lambda: bump_road(450)}
CASES = [(name, end, "sine") for name, end in CORNERS] + [(name, end, "bump") for name, end in CORNERS
                                                         if name in BUMP_PARAMS]


def corner_value(name, end):
    """The parameter's range end (just inside an open end)."""
    p = BY_NAME[name]
    v = getattr(p, end)
    if end == "lo" and p.lo_open:
        v = v * (1.0 + 1e-3) if v != 0.0 else 1e-3 * p.value
    return v


def books(m):
    """(residual, scale) of the vehicle's energy audit [J]."""
    return m.energy_residual(), sum(abs(v) for v in m.E.values()) + abs(m.mechanical_energy())


@pytest.mark.parametrize("name, end, road", CASES)
def test_the_books_close_at_a_range_end(name, end, road):
    p = dict(DEFAULTS, rear_damper=1, rear_stops=1)
    p[name] = corner_value(name, end)
    zf, zr = ROADS[road]()
    m, _ = run_physics(p, zf, zr, H)
    residual, scale = books(m)
    assert scale > 1.0
    assert abs(residual) <= RTOL * scale, (name, p[name], residual, scale, m.E)


def test_the_bump_hits_the_stops_and_leaves_the_road():
    """The bump road drives the stop corners: both stops take energy, a tyre flies."""
    zf, zr = bump_road(450)
    m, rec = run_physics(dict(DEFAULTS, rear_damper=1, rear_stops=1), zf, zr, H, record=("F_tyre_front",))
    assert m.E["stop"] > 1.0 and np.min(rec["F_tyre_front"]) == 0.0


@pytest.mark.parametrize("name", ["c_tyre_rear", "c_tyre_front", "k_tyre_front"])
def test_the_fmu_books_close_with_the_stiffest_tyre(name):
    """The built FMU at the tyre's range end, rear_damper 0 without F_shock (no rear
    damper but the tyre): 1 s of the sine road with 1 ms steps closes to RTOL (-9.8 J
    of 390 J at c_tyre_rear = 1e6 before), and the tyre's loss agrees with a run whose
    h_max is a tenth of the substep the model chose, to RTOL (the fast mode's share of
    E_tyre is booked to Simpson's error at the chosen piece: 2.8e-4 at c_tyre_rear = 1e6
    N.s/m; 122 J against 66 J before)."""
    hi = BY_NAME[name].hi
    zf, zr = sine_road(1000)
    res = run_fmu(zf, zr, H, params={name: hi}, outputs=("E_residual", "E_tyre", "E_front", "W_road", "E_mech"))
    scale = abs(res["W_road"][-1]) + res["E_tyre"][-1] + res["E_front"][-1] + abs(res["E_mech"][-1])
    assert np.max(np.abs(res["E_residual"])) <= RTOL * scale
    p = dict(DEFAULTS, **{name: hi})
    h_sub = Motorcycle(p).h_max
    assert h_sub < 0.1 * p["h_max"]                         # the corner needs a shorter piece
    ref, _ = run_physics(dict(p, h_max=0.1 * h_sub), zf[:301], zr[:301], H)
    m, _ = run_physics(p, zf[:301], zr[:301], H)
    assert m.E["tyre"] == pytest.approx(ref.E["tyre"], rel=RTOL)


@pytest.mark.parametrize("mode", [0, 1])
def test_the_default_parameters_keep_h_max(mode):
    """The cap leaves the default parameter set (the harness's, either rear damper) at its
    h_max, and a piece with a stop in contact at the quarter it always took: its results
    are unchanged bit for bit."""
    p = dict(DEFAULTS, rear_damper=mode, rear_stops=1)
    m = Motorcycle(p)
    assert m.h_max == p["h_max"]
    assert min(m.h_stop.values()) >= p["h_max"] / 2 ** STOP_DEPTH


def test_the_rate_bound_bounds_the_fastest_mode():
    """elements.rate_bound is at least |lambda| of every eigenvalue of the contact regime
    (numpy, both tyres on, both dampers in either direction) at the defaults and at
    every range end of the corners, and within a factor of 3 of it at the defaults."""
    from test_motorcycle import Reference
    for name, end in [(None, None)] + CORNERS:
        p = dict(DEFAULTS, rear_damper=1)
        if name:
            p[name] = corner_value(name, end)
        bound = rate_bound(p, build_elements(p), BASE)
        ref = Reference(p)
        for c_fork in (p["c_fork_comp"], p["c_fork_ext"]):
            for c_rear in (p["c_oil_comp"], p["c_oil_ext"]):
                lam = np.max(np.abs(np.linalg.eigvals(ref.state_matrix(c_fork, c_rear))))
                assert lam <= bound * (1.0 + 1e-12), (name, end, lam, bound)
                if name is None:
                    assert bound < 3.0 * lam
    assert math.isfinite(bound)


def test_a_step_needing_more_than_max_substeps_of_the_resolved_piece_is_refused():
    """The cost bound follows the resolved piece: at c_stop_front = 1e7 N.s/m a piece in
    stop contact is cut to h_sub (0.4 us), so a 0.1 s step (2.8e5 of them) is refused with
    the count and the piece named, and the FMU goes on with a 1 ms step."""
    from fmu_src.fmi.slave import MAX_SUBSTEPS
    from harness.fmi_host import FmiError, Slave
    p = dict(DEFAULTS, c_stop_front=1e7)
    h_sub = Motorcycle(p).h_sub
    assert 0.1 > MAX_SUBSTEPS * h_sub and 1e-3 < MAX_SUBSTEPS * h_sub
    s = Slave(FMU, "long", params={"c_stop_front": 1e7})
    try:
        with pytest.raises(FmiError) as e:
            s.step(0.1)
        assert f"substeps of {h_sub:g} s" in str(e.value), str(e.value)
        s.step(1e-3)
        assert s.get("E_residual") == 0.0
    finally:
        s.free()

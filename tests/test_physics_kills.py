"""Physics facts that the mutation catalogue (mutation/catalogue.py) found unguarded or
guarded only indirectly: each test states a hand value, an analytic limit, an energy
balance or an independent reference that one of the catalogue's bugs violates.

The friction law: a viscous term forgotten inside the regularisation band was caught
only by a convergence-order test against the reference (the law's jump at omega_eps
costs the order); its continuity and its oddness are checked here directly.

The matrix exponential: scaling to Higham's theta_13 = 5.4 with the (6,6) Pade
approximant survived all 296 tests of the sp_ehsa and vehicle selections (its error
stays below their tolerances at the norms the FMUs meet); one squaring too few was seen
only through the vehicle's eigenvalues. expm is checked here against a damped
oscillator's update written out by hand, at norms where the scaling matters."""

import math

import pytest

from fmu_src.sp_ehsa.friction import friction_affine

# ------------------------------------------------------------------ friction law
#: a point where viscous and Coulomb parts are both visible: f_vi eps = 2 % of T_cu
T_CU, F_VI, OMEGA_EPS = 0.0327, 8e-4, 0.8


def _tau(omega):
    """Friction torque [N.m] through the regime's affine law, as the absorber books it."""
    band = 1 if omega > OMEGA_EPS else (-1 if omega < -OMEGA_EPS else 0)
    c, t0 = friction_affine(band, T_CU, F_VI, OMEGA_EPS)
    return c * omega + t0


@pytest.mark.parametrize("omega", [0.3, 0.8, 1.0, 5.0, 120.0])
def test_friction_is_odd_in_the_shaft_speed(omega):
    """Friction opposes the motion either way: tau(-omega) = -tau(omega), by hand
    T_cu + f_vi omega above the band."""
    assert _tau(-omega) == pytest.approx(-_tau(omega), rel=1e-12)
    if omega > OMEGA_EPS:
        assert _tau(omega) == pytest.approx(T_CU + F_VI * omega, rel=1e-12)


def test_friction_is_continuous_at_the_band_edges():
    """The regularised law is continuous where the linear band meets the Coulomb law:
    (T_cu/omega_eps + f_vi) omega_eps = T_cu + f_vi omega_eps, from either side."""
    edge = T_CU + F_VI * OMEGA_EPS
    for sign in (1.0, -1.0):
        inside = _tau(sign * OMEGA_EPS * (1.0 - 1e-12))
        outside = _tau(sign * OMEGA_EPS * (1.0 + 1e-12))
        assert inside == pytest.approx(sign * edge, rel=1e-9)
        assert outside == pytest.approx(sign * edge, rel=1e-9)


# ------------------------------------------------------------------ matrix exponential
@pytest.mark.parametrize("wt", [0.05, 0.7, 3.0, 12.0, 40.0])
def test_expm_of_an_oscillator_is_the_rotation_and_decay_by_hand(wt):
    """The exact update of every regime is expm of its generator: for a damped oscillator
    x'' + 2 zeta w x' + w^2 x = 0 over t the answer is written out by hand
    (e^(-zeta w t) times cos/sin of w_d t), to 1e-12 at norms from 0.05 to 40, where the
    scaling and squaring matter."""
    from fmu_src.numerics.linalg import expm
    zeta, w = 0.3, 1.0
    t = wt / w
    wd = w * math.sqrt(1.0 - zeta * zeta)
    a = [[0.0, t], [-w * w * t, -2.0 * zeta * w * t]]
    e = expm(a)
    decay = math.exp(-zeta * w * t)
    c, s = math.cos(wd * t), math.sin(wd * t)
    exact = [[decay * (c + zeta * w / wd * s), decay * s / wd],
             [-decay * w * w / wd * s, decay * (c - zeta * w / wd * s)]]
    scale = max(abs(v) for row in exact for v in row)
    for r in range(2):
        for k in range(2):
            assert abs(e[r][k] - exact[r][k]) <= 1e-12 * max(scale, 1.0), (r, k, e, exact)

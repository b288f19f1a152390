"""SpEhsa coupled to a quarter car in plain fixed-step hosts (Jacobi and Gauss-Seidel),
against a monolithic model of car and absorber: the independent reference of
tests/reference_spehsa.py (the README's equations, not the model's code) with the car's
equations in one state vector, solved by scipy with every regime switch located.

Quarter car: sprung 100 kg, unsprung 15 kg, tyre 170 kN/m, spring 25 kN/m, the absorber
between the masses at a static stroke of 13 mm; ISO 8608 class B road at 40 km/h. All
states are deviations from static equilibrium. Mean electrical power over 6 s (and over
the first 1.5 s for the fine step).
"""

import numpy as np
import pytest

from harness.fmi_host import Slave
from harness.units import kmh_to_ms
from reference_spehsa import D, EEL, N_BLOCK, U, Reference

M_S, M_U, K_T, K_S = 100.0, 15.0, 170e3, 25e3
X_STATIC = 0.013
SPEED = kmh_to_ms(40.0)
T_END = 6.0


class Road:
    """ISO 8608 class B as a sum of cosines (random phases, seeded); exact derivative."""

    def __init__(self, gd0=64e-6, n_lo=0.011, n_hi=2.83, count=400, seed=8608):
        rng = np.random.default_rng(seed)
        edges = np.geomspace(n_lo, n_hi, count + 1)
        n = np.sqrt(edges[1:] * edges[:-1])
        gd = gd0 * (n / 0.1) ** -2.0
        self.amp = np.sqrt(2.0 * gd * np.diff(edges))
        self.w = 2.0 * np.pi * n * SPEED
        self.phi = rng.uniform(0.0, 2.0 * np.pi, count)

    def __call__(self, t):
        arg = self.w * t + self.phi
        return float(self.amp @ np.cos(arg)), float(-(self.amp * self.w) @ np.sin(arg))


ROAD = Road()


def car_rhs(t, y, F):
    zs, vs, zu, vu = y
    zr, _ = ROAD(t)
    fs = K_S * (zu - zs) + F
    return [vs, fs / M_S, vu, (K_T * (zr - zu) - fs) / M_U]


def car_step(y, t, h, F):
    """RK4 over [t, t+h] with the absorber force held; substeps <= 0.25 ms."""
    n = max(1, int(round(h / 2.5e-4)))
    dt = h / n
    y = list(y)
    for j in range(n):
        tj = t + j * dt
        k1 = car_rhs(tj, y, F)
        k2 = car_rhs(tj + dt / 2, [a + dt / 2 * b for a, b in zip(y, k1)], F)
        k3 = car_rhs(tj + dt / 2, [a + dt / 2 * b for a, b in zip(y, k2)], F)
        k4 = car_rhs(tj + dt, [a + dt * b for a, b in zip(y, k3)], F)
        y = [a + dt / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(y, k1, k2, k3, k4)]
    return y


def stroke(y):
    return X_STATIC + y[2] - y[0], y[3] - y[1]


def cosim(fmu, h, scheme, t_end=T_END, hold="reconstructed"):
    """Mean electrical power [W] of a fixed-step co-simulation. The host sends the
    car's stroke and its instantaneous velocity at t_k; ``hold="plain"`` sends instead
    the end of its previous first-order hold as x (no gap, so the FMU's clamp moves at
    v_k: the plain hold, lagging h/2)."""
    output_mode = 2 if scheme == "jacobi" else 1
    y = [0.0, 0.0, 0.0, 0.0]
    s = Slave(fmu, f"qc_{scheme}_{h:g}", params={"output_mode": output_mode},
              start_values={"x": X_STATIC, "v": 0.0})
    try:
        inp, out = s.port(["x", "v"]), s.port(["F", "E_elec"])
        F = 0.0
        x_end = X_STATIC
        n = int(round(t_end / h))
        for k in range(n):
            t = k * h
            x, v = stroke(y)
            if hold == "plain":
                x = x_end
            x_end = x + v * h
            inp.set((x, v))
            s.step(h)
            F_new, e = out.get()
            if scheme == "jacobi":
                y = car_step(y, t, h, F)       # the car used F from t_k, in parallel
            else:
                y = car_step(y, t, h, F_new)   # absorber first, then the car
            F = F_new
        return e / t_end
    finally:
        s.free()


T_FINE = 1.5


def monolithic(t_end=T_END, marks=(T_FINE,)):
    """Car and the reference absorber as one system (LSODA, rtol 1e-8, exact Jacobian),
    the clamp speed v = vu - vs a state. Mean electrical power [W] over [0, t] for
    each t in ``marks`` and t_end."""
    ref = Reference()
    car = np.array([[0, 1, 0, 0], [-K_S / M_S, 0, K_S / M_S, 0],
                    [0, 0, 0, 1], [K_S / M_U, 0, -(K_S + K_T) / M_U, 0]], float)
    o = 4

    def vel(t, y):
        return y[3] - y[1]

    def make_block(z):
        blk = ref.block(z, vel, {3: 1.0, 1: -1.0}, o, 5.0, 0.0)

        def rhs(t, y):
            return car_rhs(t, y[:4], blk.belt_force(t, y)) + blk.deriv(t, y)

        def jac(t, y):
            J = np.zeros((o + N_BLOCK, o + N_BLOCK))
            J[:4, :4] = car
            blk.jac_into(J, t, y)
            # the belt force k (d - delta) + c (v - u), v = vu - vs, acts on both masses
            dF = np.zeros(o + N_BLOCK)
            dF[o + D], dF[o + U], dF[3], dF[1] = blk.k, -blk.c, blk.c, -blk.c
            J[1] += dF / M_S
            J[3] -= dF / M_U
            return J
        return blk, rhs, jac

    ab, z = ref.start_block(0.0, 5.0, 0.0)
    strokes, power = [], {}

    def record(t, y, zz):
        strokes.append(X_STATIC + y[2] - y[0])
        if t in marks:
            power[t] = y[o + EEL] / t
    times = sorted(set(np.arange(1, int(round(t_end / 0.005)) + 1) * 0.005) | set(marks))
    y, z = ref.integrate(np.r_[np.zeros(4), ab], z, 0.0, t_end, make_block, vel, t_out=times, record=record,
                         rtol=1e-8, atol=1e-12)
    power[t_end] = y[o + EEL] / t_end
    strokes = np.array(strokes)
    assert strokes.min() > 0.0 and strokes.max() < ref.p["stroke"]   # the stops never act
    return power


@pytest.fixture(scope="module")
def reference():
    return monolithic()


@pytest.fixture(scope="module")
def gs_1ms(spehsa_fmu):
    return cosim(spehsa_fmu, 1e-3, "gauss-seidel")


def test_jacobi_1ms_matches_the_monolithic_reference(spehsa_fmu, reference):
    """Jacobi at 1 ms, F extrapolated one step (output_mode 2): measured -0.78 %."""
    p = cosim(spehsa_fmu, 1e-3, "jacobi")
    assert reference[T_END] > 1.0  # a few watts on class B at 40 km/h
    assert abs(p / reference[T_END] - 1.0) < 0.012


def test_gauss_seidel_converges_at_first_order(spehsa_fmu, reference, gs_1ms):
    """Gauss-Seidel at 2 and 1 ms (F the step mean): measured +0.45 % and +0.19 %, the
    error halving with the step (the car sees each step's mean force one step late)."""
    p2 = cosim(spehsa_fmu, 2e-3, "gauss-seidel")
    e2, e1 = p2 / reference[T_END] - 1.0, gs_1ms / reference[T_END] - 1.0
    assert abs(e2) < 0.008 and abs(e1) < 0.004
    assert 1.5 < e2 / e1 < 3.5


def test_plain_hold_loses_2_3_percent_and_the_reconstruction_does_not(spehsa_fmu, reference, gs_1ms):
    """README: a host sending instantaneous velocities gets the step-mean clamp speed to
    second order, where the plain hold lags h/2: -2.3 % harvested power at 1 ms on a
    class B road. The same Gauss-Seidel host at 1 ms, once with the FMU's reconstruction,
    once sending the end of its own previous hold as x (so the clamp moves at v_k)."""
    plain = cosim(spehsa_fmu, 1e-3, "gauss-seidel", hold="plain")
    assert plain / reference[T_END] - 1.0 == pytest.approx(-0.023, abs=0.003)
    assert abs(gs_1ms / reference[T_END] - 1.0) < 0.1 * abs(plain / reference[T_END] - 1.0)


def test_fine_step_converges_to_the_monolithic_reference(spehsa_fmu, reference):
    """Gauss-Seidel at 0.1 ms over the first 1.5 s: within 1e-4 (measured 1.9e-5)."""
    fine = cosim(spehsa_fmu, 1e-4, "gauss-seidel", t_end=T_FINE)
    assert fine == pytest.approx(reference[T_FINE], rel=1e-4)

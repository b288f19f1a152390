"""Motorcycle4Dof: physics (statics, eigenvalues, energy, contact, kinematics, convergence,
oil damper) against independent numpy/scipy models, and FMI behaviour of the built FMU."""

import math
import zipfile

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fmu_src.vehicle.model import Motorcycle
from fmu_src.vehicle.params import DEFAULTS
from harness.build import FMUS, package_name
from harness.fmi_host import FmiError, Slave
from harness.units import kmh_to_ms

FMU = FMUS / "Motorcycle4Dof.fmu"
INPUTS = ("z_road_front", "z_road_rear", "dz_road_front", "dz_road_rear", "F_shock")
OUTPUTS = ("x_shock", "v_shock", "a_body", "z_body", "dz_body", "pitch", "z_wheel_front", "z_wheel_rear",
           "F_tyre_front", "F_tyre_rear", "x_fork", "W_road", "W_shock", "E_mech", "E_front",
           "E_tyre", "E_rear", "E_stop", "E_residual", "F_oil")


def params(**kw):
    p = dict(DEFAULTS)
    p.update(kw)
    return p


# ------------------------------------------------------------------ independent model
class Reference:
    """The same vehicle written independently (numpy): statics, linear matrices and
    the nonlinear right-hand side for scipy."""

    def __init__(self, p):
        self.p = p
        L, b = p["wheelbase"], p["cg_from_rear"]
        a = L - b
        self.a, self.b = a, b
        g = p["g"]
        W = p["m_body"] * g
        Pf, Pr = W * b / L, W * a / L
        self.ce = math.cos(p["fork_angle"])
        R = p["leverage_ratio"]
        self.R = R
        self.M = np.diag([p["m_body"], p["J_body"], p["m_wheel_front"], p["m_wheel_rear"]])
        self.Ftf0, self.Ftr0 = Pf + p["m_wheel_front"] * g, Pr + p["m_wheel_rear"] * g
        self.dtf0, self.dtr0 = self.Ftf0 / p["k_tyre_front"], self.Ftr0 / p["k_tyre_rear"]
        self.pre_f = Pf * self.ce / p["k_fork"] - p["sag_front"]
        self.pre_r = Pr * R / p["k_rear"] - p["sag_rear"]
        self.gf = np.array([-1.0, a, 1.0, 0.0]) / self.ce     # fork stroke per q
        self.gr = np.array([-1.0, -b, 0.0, 1.0]) / R           # shock stroke per q

    def linear(self, c_fork, c_rear):
        """(M, K, C, K_road) of the contact regime with dampers c_fork, c_rear."""
        p = self.p
        tf, tr = np.array([0, 0, -1.0, 0]), np.array([0, 0, 0, -1.0])
        K = (p["k_tyre_front"] * np.outer(tf, tf) + p["k_tyre_rear"] * np.outer(tr, tr)
             + p["k_fork"] * np.outer(self.gf, self.gf) + p["k_rear"] * np.outer(self.gr, self.gr))
        C = (p["c_tyre_front"] * np.outer(tf, tf) + p["c_tyre_rear"] * np.outer(tr, tr)
             + c_fork * np.outer(self.gf, self.gf) + c_rear * np.outer(self.gr, self.gr))
        Kr = np.zeros((4, 2))
        Kr[2, 0], Kr[3, 1] = p["k_tyre_front"], p["k_tyre_rear"]
        return self.M, K, C, Kr

    def state_matrix(self, c_fork, c_rear):
        M, K, C, _ = self.linear(c_fork, c_rear)
        Mi = np.linalg.inv(M)
        return np.block([[np.zeros((4, 4)), np.eye(4)], [-Mi @ K, -Mi @ C]])

    def rhs(self, road, F_shock=None):
        """Nonlinear right-hand side y' = f(t, y); road(t) -> (zf, zr, dzf, dzr)."""
        p = self.p
        m = np.diag(self.M)
        g = p["g"]
        internal = p["rear_damper"] == 1

        def stop(s, ds, lim, k, c):
            if s > lim:
                f = k * (s - lim) + c * ds
                return f if f > 0 else 0.0
            if s < 0:
                f = k * s + c * ds
                return f if f < 0 else 0.0
            return 0.0

        def f(t, y):
            q, v = y[:4], y[4:]
            zf, zr, dzf, dzr = road(t)
            dtf, vtf = self.dtf0 + zf - q[2], dzf - v[2]
            dtr, vtr = self.dtr0 + zr - q[3], dzr - v[3]
            Ftf = max(0.0, p["k_tyre_front"] * dtf + p["c_tyre_front"] * vtf) if dtf > 0 else 0.0
            Ftr = max(0.0, p["k_tyre_rear"] * dtr + p["c_tyre_rear"] * vtr) if dtr > 0 else 0.0
            s = p["sag_front"] + self.gf @ q
            ds = self.gf @ v
            x = p["sag_rear"] + self.gr @ q
            dx = self.gr @ v
            Ff = (p["k_fork"] * (s + self.pre_f) + (p["c_fork_comp"] if ds > 0 else p["c_fork_ext"]) * ds
                  + stop(s, ds, p["fork_travel"], p["k_stop_front"], p["c_stop_front"]))
            Fr = p["k_rear"] * (x + self.pre_r)
            if internal:
                Fr += (p["c_oil_comp"] if dx > 0 else p["c_oil_ext"]) * dx
                Fr += stop(x, dx, p["stroke_rear"], p["k_stop_rear"], p["c_stop_rear"])
            elif F_shock is not None:
                Fr += F_shock(t)
            Q = -self.gf * Ff - self.gr * Fr
            Q[2] += Ftf
            Q[3] += Ftr
            Q += np.array([-m[0] * g, 0.0, -m[2] * g, -m[3] * g])
            return np.concatenate([v, Q / m])
        return f


# ------------------------------------------------------------------ drivers
def bump(height=0.075, width=0.300):
    """The paper's circular speed-bump profile (Section V: 300 mm wide, 75 mm high) as z(x)."""
    r = (width * width / 4.0 + height * height) / (2.0 * height)

    def z(x):
        x = np.asarray(x, dtype=float)
        u = x - width / 2.0
        inside = np.abs(u) < width / 2.0
        return np.where(inside, np.sqrt(np.maximum(r * r - u * u, 0.0)) - (r - height), 0.0)
    return z


def road_samples(profile, speed, h, n, x0_front=1.0, wheelbase=None):
    """Road heights at the contact points at t_k = k h: (zf, zr) arrays of length n + 1
    (the front wheel starts x0_front before the profile's origin)."""
    L = wheelbase or DEFAULTS["wheelbase"]
    t = np.arange(n + 1) * h
    return profile(speed * t - x0_front), profile(speed * t - x0_front - L)


def run_physics(p, zf, zr, h, shock=None, record=()):
    """Drive the physics directly with chord-slope road inputs; F_shock from
    ``shock(model)`` (explicit, from the last step's outputs). Returns the model and
    records of the attributes in ``record`` after each step."""
    m = Motorcycle(p)
    rec = {k: [] for k in record}
    for k in range(len(zf) - 1):
        F = shock(m) if shock else 0.0
        m.step(zf[k], zr[k], (zf[k + 1] - zf[k]) / h, (zr[k + 1] - zr[k]) / h, F, h)
        for name in record:
            rec[name].append(record_value(m, name))
    return m, {k: np.array(v) for k, v in rec.items()}


def record_value(m, name):
    if name == "q":
        return m.s[:4]
    if name == "x":
        return m._kin[6]
    if name == "v":
        return m._kin[7]
    return getattr(m, name)


def run_fmu(zf, zr, h, params=None, shock=None, name="moto", outputs=OUTPUTS, F=None, integers=()):
    """Drive the FMU; F_shock from ``shock(prev_outputs)`` or the array ``F``; also
    records the Integer outputs ``integers``."""
    s = Slave(FMU, name, params=params, start_values={"z_road_front": float(zf[0]),
                                                       "z_road_rear": float(zr[0])})
    try:
        inp = s.port(INPUTS)
        out = s.port(outputs)
        n = len(zf) - 1
        rec = np.empty((n, len(outputs)))
        used = np.empty(n)
        ints = {i_: [] for i_ in integers}
        prev = dict(zip(outputs, out.get()))
        for k in range(n):
            f = shock(prev) if shock else (F[k] if F is not None else 0.0)
            used[k] = f
            inp.set((zf[k], zr[k], (zf[k + 1] - zf[k]) / h, (zr[k + 1] - zr[k]) / h, f))
            s.step(h)
            vals = out.get()
            rec[k] = vals
            prev = dict(zip(outputs, vals))
            for i_ in integers:
                ints[i_].append(s.get(i_))
        msgs = list(s.messages)
    finally:
        s.free()
    res = {n_: rec[:, j] for j, n_ in enumerate(outputs)}
    res.update({i_: np.array(v) for i_, v in ints.items()})
    res["messages"] = msgs
    res["F_in"] = used
    return res


def ehsa_like(prev):
    """A host-side stand-in for SpEhsa: 782/1733 N.s/m by direction, plus end stops."""
    v, x = prev["v_shock"], prev["x_shock"]
    F = (782.0 if v > 0 else 1733.0) * v
    if x > 0.040:
        F += 5e5 * (x - 0.040)
    elif x < 0.0:
        F += 5e5 * x
    return F


# ------------------------------------------------------------------ tests
def test_fmu_is_built_from_these_sources():
    names = zipfile.ZipFile(FMU).namelist()
    assert any(f"/{package_name('Motorcycle4Dof')}/vehicle/model.py" in n for n in names), \
        "fmus/Motorcycle4Dof.fmu is stale: python -m harness build --model Motorcycle4Dof"


@pytest.mark.parametrize("mode", [0, 1])
def test_static_equilibrium_flat_road(mode):
    """Flat road, no force: nothing moves for 5 s, at the chosen sag and static loads."""
    n, h = 5000, 1e-3
    z = np.zeros(n + 1)
    res = run_fmu(z, z, h, params={"rear_damper": mode})
    for name in ("z_body", "pitch", "z_wheel_front", "z_wheel_rear", "v_shock", "a_body", "E_mech"):
        assert np.max(np.abs(res[name])) == 0.0, name
    p = DEFAULTS
    assert np.all(res["x_shock"] == p["sag_rear"])
    assert np.allclose(res["x_fork"], p["sag_front"], rtol=0, atol=1e-15)
    total = (p["m_body"] + p["m_wheel_front"] + p["m_wheel_rear"]) * p["g"]
    assert res["F_tyre_front"][-1] + res["F_tyre_rear"][-1] == pytest.approx(total, rel=1e-14)
    L, b = p["wheelbase"], p["cg_from_rear"]
    assert res["F_tyre_front"][-1] == pytest.approx(p["m_body"] * p["g"] * b / L + p["m_wheel_front"] * p["g"])


def test_static_start_on_uneven_road():
    """Starting with the front 10 mm up and the rear 5 mm down: at rest from t = 0, at the
    static solution of the independent linear model."""
    n, h = 2000, 1e-3
    zf, zr = np.full(n + 1, 0.010), np.full(n + 1, -0.005)
    res = run_fmu(zf, zr, h)
    ref = Reference(dict(DEFAULTS))
    _, K, _, Kr = ref.linear(0.0, 0.0)
    q = np.linalg.solve(K, Kr @ [0.010, -0.005])
    for name, i in (("z_body", 0), ("pitch", 1), ("z_wheel_front", 2), ("z_wheel_rear", 3)):
        assert np.max(np.abs(res[name] - q[i])) < 1e-12, name
    assert np.max(np.abs(res["a_body"])) < 1e-9


def identify_eigenvalues(q, h):
    """Continuous eigenvalues from a free response of positions q_k (n x 4): least squares
    q_{k+1} = A1 q_k + A2 q_{k-1} + c is exact for a linear system sampled at h."""
    X = np.hstack([q[1:-1], q[:-2], np.ones((len(q) - 2, 1))])
    coef, *_ = np.linalg.lstsq(X, q[2:], rcond=None)
    A1, A2 = coef[:4].T, coef[4:8].T
    comp = np.block([[A1, A2], [np.eye(4), np.zeros((4, 4))]])
    return np.log(np.linalg.eigvals(comp).astype(complex)) / h


@pytest.mark.parametrize("damped", [False, True])
def test_natural_frequencies_match_linear_eigenvalues(damped):
    """Bounce, pitch and both wheel-hop modes of the stepped model equal the eigenvalues of
    the independently assembled linear model (symmetric dampers keep it linear)."""
    c_f, c_r = (550.0, 1250.0) if damped else (0.0, 0.0)
    ct = 100.0 if damped else 0.0
    p = params(rear_damper=1, c_fork_comp=c_f, c_fork_ext=c_f, c_oil_comp=c_r, c_oil_ext=c_r,
               c_tyre_front=ct, c_tyre_rear=ct)
    h, n_exc, n = 1e-3, 300, 3000
    rng = np.random.default_rng(3)
    zf = np.concatenate([np.cumsum(rng.normal(0, 2e-4, n_exc + 1)), np.zeros(n - n_exc)])
    zr = np.concatenate([np.cumsum(rng.normal(0, 2e-4, n_exc + 1)), np.zeros(n - n_exc)])
    zf[n_exc:], zr[n_exc:] = zf[n_exc], zr[n_exc]
    m, rec = run_physics(p, zf, zr, h, record=("q", "key"))
    assert all(tuple(k) == (1, 1, 1, 0, 1, 0) for k in rec["key"])   # linear all along
    lam = identify_eigenvalues(rec["q"][n_exc:n_exc + 1500], h)
    lam_ref = np.linalg.eigvals(Reference(p).state_matrix(c_f, c_r))
    for L in lam_ref:
        assert np.min(np.abs(lam - L)) / abs(L) < 1e-6, (L, lam)
    f = np.sort(np.abs(lam_ref[lam_ref.imag > 0])) / (2 * np.pi)
    # bounce ~1.9 Hz, pitch ~2.9 Hz, rear and front wheel hop ~15 and ~19 Hz
    assert 1.5 < f[0] < 2.5 and 2.5 < f[1] < 3.5 and 12 < f[2] < 20 and 14 < f[3] < 22, f


def test_energy_balance_bump_with_contact_loss_and_stops():
    """75 mm bump at 20 km/h: tyres leave the road, the fork and shock hit their stops;
    the road's work and F_shock's work equal the stored energy change plus losses."""
    h, n = 1e-3, 2500
    zf, zr = road_samples(bump(), kmh_to_ms(20.0), h, n)
    res = run_fmu(zf, zr, h, shock=ehsa_like)
    scale = np.max(np.abs(res["W_road"]))
    assert scale > 100.0
    assert np.max(np.abs(res["E_residual"])) < 1e-7 * scale
    loss = res["E_front"] + res["E_tyre"] + res["E_rear"] + res["E_stop"]
    resid = res["W_road"] + res["W_shock"] - res["E_mech"] - loss
    assert np.max(np.abs(resid)) < 1e-7 * scale
    assert np.min(res["F_tyre_front"]) == 0.0 and res["E_stop"][-1] > 0.0   # it did leave and hit
    # the host's own tally of F_shock's work agrees with the FMU's
    x = np.concatenate([[DEFAULTS["sag_rear"]], res["x_shock"]])
    assert -np.sum(res["F_in"] * np.diff(x)) == pytest.approx(res["W_shock"][-1], rel=1e-12, abs=1e-9)
    # at the end (t = 2.5 s) it is at rest again and the bump's energy has been dissipated
    assert abs(res["E_mech"][-1]) < 0.5


def test_energy_balance_oil_damper_random_road():
    """Random-walk road (white-noise slope, the ISO 8608 shape): the audit closes to
    Simpson's error, the worst case of a road whose rate jumps every step (7e-7 at 1 ms)."""
    h, n = 1e-3, 3000
    rng = np.random.default_rng(7)
    zf = np.cumsum(rng.normal(0, 4e-4, n + 1))
    zr = np.cumsum(rng.normal(0, 4e-4, n + 1))
    p = params(rear_damper=1)
    m, _ = run_physics(p, zf, zr, h)
    assert m.E["rear"] > 1.0 and m.E["front"] > 1.0
    assert abs(m.energy_residual()) < 2e-6 * m.E["road"]


def test_contact_loss():
    """A 100 mm step down at 30 km/h: the front wheel flies; the tyre force never goes
    negative, is exactly zero while the flag is 0, and the flight ends where the undamped
    tyre's deflection returns to zero."""
    h, n = 5e-4, 1600
    step_down = lambda x: np.where(x > 0.0, -0.100, 0.0) * np.clip(x / 0.05, 0, 1)
    zf, zr = road_samples(step_down, kmh_to_ms(30.0), h, n)
    p = params(c_tyre_front=0.0, c_tyre_rear=0.0)
    res = run_fmu(zf, zr, h, params=p, integers=("contact_front", "contact_rear"))
    for end in ("front", "rear"):
        F, c = res[f"F_tyre_{end}"], res[f"contact_{end}"]
        assert np.min(F) >= 0.0
        assert np.all(F[c == 0] == 0.0) and np.all(F[c == 1] > 0.0)
        assert np.sum(c == 0) > 20, f"{end} wheel never left the road"
    ref = Reference(p)
    d = ref.dtf0 + zf[1:] - res["z_wheel_front"]         # geometric tyre deflection
    air = res["contact_front"] == 0
    assert np.all(d[air] <= 1e-9) and np.all(d[~air] > -1e-9)
    assert abs(res["E_residual"][-1]) < 1e-7 * np.max(np.abs(res["W_road"]))


@pytest.mark.parametrize("ratio", [1.2, 1.4, 2.5])
def test_leverage_ratio_kinematics(ratio):
    """x_shock changes by the rear wheel travel / leverage_ratio, at every step; and a
    slow rear road rise settles at the independent static solution."""
    p = params(leverage_ratio=ratio, k_rear=DEFAULTS["k_rear"] * (ratio / 1.4) ** 2, rear_damper=1)
    h, n = 1e-3, 8000
    t = np.arange(n + 1) * h
    zr = 0.010 * np.clip(t / 2.0, 0, 1)
    zf = np.zeros(n + 1)
    res = run_fmu(zf, zr, h, params=p)
    b = p["cg_from_rear"]
    travel = res["z_wheel_rear"] - (res["z_body"] + b * res["pitch"])
    assert np.max(np.abs(res["x_shock"] - p["sag_rear"] - travel / ratio)) < 1e-14
    _, K, _, Kr = Reference(p).linear(0.0, 0.0)
    q = np.linalg.solve(K, Kr @ [0.0, 0.010])
    dx = (q[3] - q[0] - b * q[1]) / ratio
    assert res["x_shock"][-1] - p["sag_rear"] == pytest.approx(dx, abs=1e-9)


def test_step_size_convergence_and_reference():
    """Bump crossing with the oil damper: the stepped solution converges with the step
    (second order, from the first-order hold of the road), and at 1 ms equals a scipy
    reference of the independent model on the same held road to 1e-7 m."""
    speed, T = kmh_to_ms(15.0), 1.2
    p = params(rear_damper=1)
    hs = (4e-3, 2e-3, 1e-3, 5e-4, 1.25e-4)
    xs = {}
    for h in hs:
        n = int(round(T / h))
        zf, zr = road_samples(bump(), speed, h, n)
        _, rec = run_physics(p, zf, zr, h, record=("x",))
        xs[h] = rec["x"][int(round(4e-3 / h)) - 1::int(round(4e-3 / h))]    # every 4 ms
    ref = xs[hs[-1]]
    err = [np.max(np.abs(xs[h] - ref)) for h in hs[:-1]]
    assert all(e1 < e0 for e0, e1 in zip(err, err[1:])), err
    order = math.log2(err[1] / err[2])
    assert order > 1.5, err
    # scipy on the same piecewise-linear road
    h = 1e-3
    n = int(round(T / h))
    zf, zr = road_samples(bump(), speed, h, n)
    tk = np.arange(n + 1) * h

    def road(t):
        k = min(int(t / h), n - 1)
        dzf, dzr = (zf[k + 1] - zf[k]) / h, (zr[k + 1] - zr[k]) / h
        return zf[k] + dzf * (t - tk[k]), zr[k] + dzr * (t - tk[k]), dzf, dzr

    R = Reference(p)
    y0 = np.zeros(8)    # the static state: all deviations zero
    sol = solve_ivp(lambda t, y: R.rhs(road)(t, y), (0, 0.6), y0, method="DOP853",
                    rtol=1e-11, atol=1e-12, max_step=h / 8, t_eval=tk[1:601])
    assert sol.success
    x_ref = p["sag_rear"] + sol.y[:4].T @ R.gr
    _, rec = run_physics(p, zf[:601], zr[:601], h, record=("x",))
    assert np.max(np.abs(rec["x"] - x_ref)) < 1e-7
    assert np.ptp(x_ref) > 0.01


def test_oil_damper_mode():
    """rear_damper 1: F_shock is ignored, the oil force is c_comp v or c_ext v, and the
    result matches the F_shock mode driven by the same damper from the host (explicit
    coupling, converging as h falls)."""
    speed, T, h = kmh_to_ms(15.0), 1.0, 2.5e-4
    n = int(round(T / h))
    zf, zr = road_samples(bump(), speed, h, n)
    oil = run_fmu(zf, zr, h, params={"rear_damper": 1})
    junk = run_fmu(zf, zr, h, params={"rear_damper": 1}, F=np.full(n, 5000.0))
    for name in OUTPUTS:
        assert np.array_equal(oil[name], junk[name]), name
    v, F = oil["v_shock"], oil["F_oil"]
    assert np.allclose(F[v > 0], 782.0 * v[v > 0], rtol=1e-12, atol=1e-9)
    assert np.allclose(F[v < 0], 1733.0 * v[v < 0], rtol=1e-12, atol=1e-9)
    host = run_fmu(zf, zr, h, params={"rear_damper": 0, "rear_stops": 1},
                   shock=lambda prev: (782.0 if prev["v_shock"] > 0 else 1733.0) * prev["v_shock"])
    span = np.ptp(oil["x_shock"])
    assert np.max(np.abs(host["x_shock"] - oil["x_shock"])) < 0.02 * span
    # (a_body is instantaneous: the host's F_shock lags the stroke by one step)
    assert np.max(np.abs(host["dz_body"] - oil["dz_body"])) < 0.02 * np.max(np.abs(oil["dz_body"]))
    # the oil damper's dissipation equals the host's tally of the work it absorbed
    assert oil["E_rear"][-1] == pytest.approx(-host["W_shock"][-1], rel=0.02)


def test_interface_causalities():
    """The names and causalities hosts connect to (validator, units and descriptions:
    tests/test_fmu_contract.py, for every FMU)."""
    from fmpy import read_model_description
    md = read_model_description(str(FMU))
    names = {v.name: v for v in md.modelVariables}
    for n_ in INPUTS:
        assert names[n_].causality == "input"
    for n_ in ("x_shock", "v_shock", "a_body", "z_body", "pitch", "F_tyre_front", "F_tyre_rear",
               "contact_front", "contact_rear", "P_front", "E_front", "P_tyre", "E_tyre"):
        assert names[n_].causality == "output", n_
    for n_ in ("k_tyre_front", "k_tyre_rear", "c_tyre_front", "c_tyre_rear", "wheelbase",
               "leverage_ratio", "rear_damper"):
        assert names[n_].causality == "parameter", n_


@pytest.mark.parametrize("bad, words", [
    ({"k_tyre_front": -1.0}, ["k_tyre_front", "-1.0"]),
    ({"leverage_ratio": 0.0}, ["leverage_ratio", "0.0"]),
    ({"cg_from_rear": 1.5}, ["cg_from_rear", "1.5", "wheelbase"]),
    ({"sag_rear": 0.05}, ["sag_rear", "0.05", "stroke_rear"]),
    ({"k_rear": 2e5}, ["k_rear", "200000.0", "too stiff"]),
    ({"k_fork": 1e5}, ["k_fork", "100000.0", "too stiff"]),
    ({"m_body": float("nan")}, ["m_body", "nan"]),
    ({"rear_damper": 3}, ["rear_damper", "3"]),
])
def test_bad_parameters_refused(bad, words):
    with pytest.raises(FmiError) as e:
        Slave(FMU, "bad", params=bad)
    for w in words:
        assert w in str(e.value), str(e.value)


@pytest.mark.parametrize("name", INPUTS)
def test_bad_inputs_refused(name):
    s = Slave(FMU, "nan")
    try:
        s.step(1e-3)
        s.set({name: float("nan")})
        with pytest.raises(FmiError) as e:
            s.step(1e-3)
        assert f"{name} = nan" in str(e.value) and "t = 0.001" in str(e.value)
    finally:
        s.free()


def test_docs_list_every_variable():
    from pathlib import Path
    from fmu_src.Motorcycle4Dof import VARIABLES
    from fmu_src.vehicle.params import TABLE
    doc = (Path(__file__).resolve().parent.parent / "docs" / "motorcycle.md").read_text()
    for name in [v.name for v in VARIABLES] + [p.name for p in TABLE]:
        assert f"| `{name}` |" in doc, f"docs/motorcycle.md lacks {name}"


# ------------------------------------------------------------------ stepping cost work
@pytest.mark.parametrize("mode", [0, 1])
def test_one_step_is_the_exact_solution_of_the_linear_model(mode):
    """Each step in the contact regime is the exact solution of the independent linear
    model over that step (scipy's expm on q, q', the held road and F_shock) from the
    state the step starts in, to rounding: the model steps in deflection coordinates, a
    change of variables only. a_body is the independent model's body acceleration."""
    from scipy.linalg import expm
    c_f, c_r = 550.0, (1250.0 if mode == 1 else 0.0)
    p = params(rear_damper=mode, c_fork_comp=c_f, c_fork_ext=c_f, c_oil_comp=c_r, c_oil_ext=c_r)
    h, n = 1e-3, 400
    rng = np.random.default_rng(11)
    zf, zr = np.cumsum(rng.normal(0, 2e-4, n + 1)), np.cumsum(rng.normal(0, 2e-4, n + 1))
    F = rng.normal(0, 50.0, n) if mode == 0 else np.zeros(n)
    R = Reference(p)
    M, K, C, Kr = R.linear(c_f, c_r)
    Cr = np.zeros((4, 2))
    Cr[2, 0], Cr[3, 1] = p["c_tyre_front"], p["c_tyre_rear"]
    Mi = np.linalg.inv(M)
    A = np.zeros((13, 13))    # (q, q', z_road, dz_road, F_shock)
    A[0:4, 4:8] = np.eye(4)
    A[4:8, 0:4], A[4:8, 4:8], A[4:8, 8:10], A[4:8, 10:12] = -Mi @ K, -Mi @ C, Mi @ Kr, Mi @ Cr
    A[4:8, 12] = -Mi @ R.gr if mode == 0 else 0.0
    A[8:10, 10:12] = np.eye(2)
    Eh = expm(A * h)
    m = Motorcycle(p)
    err, scale = np.zeros(3), np.zeros(3)
    for k in range(n):
        dz = np.array([zf[k + 1] - zf[k], zr[k + 1] - zr[k]]) / h
        x0 = np.concatenate([m.s[:8], [zf[k], zr[k]], dz, [F[k]]])
        m.step(zf[k], zr[k], dz[0], dz[1], F[k], h)
        assert m.key == (1, 1, 1, 0, 1, 0)
        x1 = Eh @ x0
        acc = Mi @ (-K @ x1[:4] - C @ x1[4:8] + Kr @ x1[8:10] + Cr @ dz - (R.gr * F[k] if mode == 0 else 0.0))
        for j, (got, ref) in enumerate(((m.s[:4], x1[:4]), (m.s[4:8], x1[4:8]), ([m.a_body], acc[:1]))):
            err[j] = max(err[j], np.max(np.abs(np.array(got) - ref)))
            scale[j] = max(scale[j], np.max(np.abs(ref)))
    assert np.all(err <= 1e-12 * scale), (err, scale)


def test_outputs_read_late_equal_outputs_read_every_step():
    """s, a_body and P are worked out from the state on first read after a step: reading
    them every step or only now and then gives the same values, bit for bit."""
    h, n = 1e-3, 1500
    zf, zr = road_samples(bump(), kmh_to_ms(20.0), h, n)
    every, late = Motorcycle(params()), Motorcycle(params())
    for k in range(n):
        args = (zf[k], zr[k], (zf[k + 1] - zf[k]) / h, (zr[k + 1] - zr[k]) / h)
        every.step(*args, 300.0 * every._kin[7], h)
        seen = (every.s, every.a_body, dict(every.P), every.mechanical_energy())
        late.step(*args, 300.0 * late._kin[7], h)
        if k % 7 == 3:
            assert (late.s, late.a_body, late.P, late.mechanical_energy()) == seen, k


def test_compiled_rows_are_the_dot_products():
    """compile_rows gives row . (y, F, 1) for each row, also with zero entries and with or
    without the constant column, and takes a list as well as a tuple."""
    from fmu_src.vehicle.model import compile_rows
    rng = np.random.default_rng(5)
    rows = rng.normal(size=(5, 10)) * rng.integers(0, 2, size=(5, 10))
    rows[0, 9] = 0.0
    rows[1] = 0.0
    y = list(rng.normal(size=10))
    F = 123.4
    z = np.array(y[:8] + [F, 1.0])
    got = compile_rows([tuple(float(v) for v in r) for r in rows])(y, F)
    assert len(got) == 5 and got[1] == 0.0
    for g, r in zip(got, rows):
        assert abs(g - r @ z) <= 1e-15 * (np.abs(r) @ np.abs(z)), (g, r @ z)

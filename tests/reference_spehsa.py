"""An independent reference of SpEhsa, written from README.md ("SpEhsa.fmu": Model, the
parameter table) and the paper's eq. (4)-(5). It imports nothing of fmu_src.

Model (README), all at the belt clamp, omega_gen = G u, G = k_ec k_mul / r_pp:

    d' = v_c - u
    M u' = F_b - B (K_i i + tau_f(G u))
    L_i i' = K_gen G u - R i - V_off
    F_b = k_c (d - delta) + c_c (v_c - u)     (zero inside the backlash, delta = +-backlash/2)
    F = F_b + F_stop(x, v)

solved by scipy (LSODA, rtol 1e-11) between regime switches, every switch located by a
terminal event and the discrete state set by the crossing:

- friction band: |G u| = omega_eps (Coulomb T_cu sign(w) + f_vi w outside, linear inside);
- load polarity (load_mode 0): R = R_i + R_comp while the generator turns positive
  (compressing), R_i + R_ext while it turns negative;
- power-flow direction (efficiency_model 1): the belt drives the train when F_b u >= 0;
  M and B then carry 1/eta per stage (eq. (4); B = G/(eta_pp eta_ec eta_mul) as in
  eq. (5)), otherwise eta per stage (README: "returns eta of it when the rotor
  back-drives the belt"); efficiency_model 0 uses 1/eta always;
- backlash: d = +-backlash/2;
- bridge (load_mode 2): it conducts (V_off = +-(v_bus + 2 V_f), R = R_i) from the moment
  the emf exceeds v_bus + 2 V_f until the current returns to zero; blocked, i = 0.

Readings where the README is silent (each stated, none copied from the code):
- eq. (4) nests the stages: (J_gen + J_mul) k_mul^2 behind all three, J_ec behind belt
  and bevel, J_pp behind the belt; "plus idler pulley" is read as J_pl / r_pl^2 behind
  the belt stage like J_pp (it is 1.2e-3 of m_eq; whether it carries eta_pp is 2.5e-5);
- the kinetic energy stored is (1/2) M_0 u^2, M_0 the inertia without efficiencies;
- inside the backlash no force is transmitted; the README's rule (F_b u >= 0) books
  that as forward;
- the machine loss (K_i - K_gen) G u i is counted apart from the gear loss;
- the start ("the drivetrain starts moving at that speed"): d = 0, u = v, the current
  at its steady value for that speed;
- the end stops (bump rubbers at 0 and stroke) push with max(0, k_stop p + c_stop p')
  while the penetration p > 0, on the first-order hold of x; they act between the
  mounts, in parallel with the belt, and never touch the drivetrain.

``Reference.run(knots, T_seg, h)`` drives it with a stroke that is piecewise linear
between ``knots`` (one every T_seg, a multiple of h) and returns, for every
communication step, what the FMU reports: F_mean, F_end, F_stop, omega_gen, i_gen,
d_belt, u_gen, i_dc and the energies. ``Reference.block`` gives the right-hand side,
Jacobian and events of one regime for a clamp speed read from any state vector (a
monolithic model of absorber plus vehicle, tests/test_coupling.py).
"""

import math

import numpy as np
from scipy.integrate import quad

from reference_events import march

#: README parameter table (motorcycle set), written out by hand
DEFAULTS = {
    "r_pp": 0.020, "r_pl": 0.020, "k_ec": 1.0, "k_mul": 13.5,
    "eta_pp": 0.98, "eta_ec": 0.95, "eta_mul": 0.87,
    "J_pl": 6e-6, "J_pp": 8e-6, "J_ec": 3e-6, "J_mul": 1.5e-6, "J_gen": 2e-5,
    "K_gen": 0.098, "K_i": 0.098, "R_i": 0.108, "L_i": 5e-5,
    "R_comp": 6.80, "R_ext": 3.01, "V_f": 0.7,
    "T_cu": 0.0327, "f_vi": 0.0, "omega_eps": 0.5,
    "k_c": 2e6, "c_c": 500.0, "backlash": 0.0,
    "stroke": 0.040, "k_stop": 5e5, "c_stop": 2000.0,
    "load_mode": 0, "efficiency_model": 1, "output_mode": 1, "h_max": 1e-3, "h_warn": 2e-3,
}

METHOD, RTOL, ATOL = "LSODA", 1e-11, 1e-14
#: a conducting bridge blocks when its current has crossed zero by this much [A]
I_BLOCK = 1e-13
#: the signs of u and F_b switch once they are past zero by this much [m/s, N] (a rotor at
#: rest inside the backlash would otherwise flip them on round-off)
U_HYST, F_HYST = 1e-12, 1e-9
#: this many regime switches within 1 us is an error (chatter)
MAX_SWITCHES = 200

#: the absorber's block of the state vector: d, u, i, then the integrals
#: IMP = int F_b, WB = int F_b v_c, EEL = int P_elec, EFR = int tau_f w, ECU = int R_i i^2,
#: EDI = int 2 V_f |i|, EBE = int c_c (v_c - u)^2, EMA = int (K_i - K_gen) w i
D, U, I, IMP, WB, EEL, EFR, ECU, EDI, EBE, EMA = range(11)
N_BLOCK = 11


def eq4_mass(p, f_pp, f_ec, f_mul):
    """Drivetrain inertia at the belt clamp [kg] with stage factors f (1/eta forward):
    eq. (4) nested, plus the idler pulley behind the belt stage."""
    r = p["r_pp"]
    return (f_pp * f_ec * f_mul * p["k_ec"] ** 2 * p["k_mul"] ** 2 * (p["J_gen"] + p["J_mul"]) / r ** 2
            + f_pp * f_ec * p["k_ec"] ** 2 * p["J_ec"] / r ** 2
            + f_pp * p["J_pp"] / r ** 2 + f_pp * p["J_pl"] / p["r_pl"] ** 2)


def eq5_damping(p, R_c, omega=0.0):
    """Paper eq. (5) [N.s/m]."""
    G2 = (p["k_ec"] * p["k_mul"] / p["r_pp"]) ** 2
    R = p["R_i"] + R_c
    return (G2 * p["K_i"] * p["K_gen"] * R
            / (p["eta_pp"] * p["eta_ec"] * p["eta_mul"] * (R * R + (p["L_i"] * omega) ** 2)))


def _march(rhs, jac, events, t0, y0, t1, outs, record, rtol=RTOL, atol=ATOL):
    """Integrate one regime from t0 towards t1 until its first event
    (``reference_events.march``: same arguments and result). Should LSODA stall (it
    can, at rtol 1e-11, on the stiff current), the regime is integrated again with
    Radau."""
    return march(rhs, events, t0, y0, t1, outs, record, rtol, atol, jac=jac, method=METHOD, event_rtol=1e-15,
                 max_evals=20000 if METHOD == "LSODA" else None, fallback="Radau")


def _sign(*values):
    """Sign of the first non-zero value (+1 if all are zero)."""
    for x in values:
        if x > 0.0:
            return 1
        if x < 0.0:
            return -1
    return 1


class Block:
    """One regime of the absorber: right-hand side, Jacobian and events of its block
    of the state vector (at ``off``), the clamp speed ``vel(t, y)`` with gradient
    ``dvel`` (a dict index -> dv/dy_index, empty for a prescribed speed)."""

    def __init__(self, ref, z, vel, dvel, off, R_load, v_bus):
        p = ref.p
        self.ref, self.z, self.vel, self.dvel, self.off = ref, z, vel, dvel, off
        self.G, self.mode = ref.G, ref.mode
        side, band, cond = z["side"], z["band"], z["cond"]
        fwd = ref.fwd(z)
        self.M, self.B = ref.M[fwd], ref.B[fwd]
        self.R = ref.resistance(ref.pol(z), R_load)
        self.R_el = self.R - p["R_i"]          # the load's share (modes 0, 1)
        self.v_bus = v_bus
        self.Vd = 2.0 * p["V_f"]
        self.V_off = cond * (v_bus + self.Vd) if self.mode == 2 else 0.0
        self.blocked = self.mode == 2 and cond == 0
        self.k = p["k_c"] if side else 0.0
        self.c = p["c_c"] if side else 0.0
        self.delta = side * ref.hb
        self.cf = (p["T_cu"] / p["omega_eps"] + p["f_vi"]) if band == 0 else p["f_vi"]
        self.t0 = 0.0 if band == 0 else band * p["T_cu"]
        self.p = p

    def belt_force(self, t, y):
        o = self.off
        return self.k * (y[o + D] - self.delta) + self.c * (self.vel(t, y) - y[o + U])

    def deriv(self, t, y):
        """Derivatives of the block (a list of N_BLOCK)."""
        p, o, G = self.p, self.off, self.G
        d, u, i = y[o + D], y[o + U], y[o + I]
        v = self.vel(t, y)
        Fb = self.k * (d - self.delta) + self.c * (v - u)
        w = G * u
        tau = self.cf * w + self.t0
        du = (Fb - self.B * (p["K_i"] * i + tau)) / self.M
        di = 0.0 if self.blocked else (p["K_gen"] * w - self.R * i - self.V_off) / p["L_i"]
        if self.mode == 2:
            pel, pdi = self.v_bus * abs(i), self.Vd * abs(i)
        else:
            pel, pdi = self.R_el * i * i, 0.0
        return [v - u, du, di, Fb, Fb * v, pel, tau * w, p["R_i"] * i * i, pdi, self.c * (v - u) ** 2,
                (p["K_i"] - p["K_gen"]) * w * i]

    def jac_into(self, J, t, y):
        """Add the block's partial derivatives into J (rows off .. off + N_BLOCK)."""
        p, o, G = self.p, self.off, self.G
        d, u, i = y[o + D], y[o + U], y[o + I]
        v = self.vel(t, y)
        k, c, M, B = self.k, self.c, self.M, self.B
        Fb = k * (d - self.delta) + c * (v - u)
        sgn = 1.0 if i >= 0.0 else -1.0
        rows = {  # row -> {column (within block, or "v"): value}
            D: {U: -1.0, "v": 1.0},
            U: {D: k / M, U: -(c + B * self.cf * G) / M, I: -B * p["K_i"] / M, "v": c / M},
            I: {} if self.blocked else {U: p["K_gen"] * G / p["L_i"], I: -self.R / p["L_i"]},
            IMP: {D: k, U: -c, "v": c},
            WB: {D: k * v, U: -c * v, "v": Fb + c * v},
            EEL: {I: self.v_bus * sgn} if self.mode == 2 else {I: 2.0 * self.R_el * i},
            EFR: {U: 2.0 * self.cf * G * G * u + self.t0 * G},
            ECU: {I: 2.0 * p["R_i"] * i},
            EDI: {I: self.Vd * sgn} if self.mode == 2 else {},
            EBE: {U: -2.0 * c * (v - u), "v": 2.0 * c * (v - u)},
            EMA: {U: (p["K_i"] - p["K_gen"]) * G * i, I: (p["K_i"] - p["K_gen"]) * G * u},
        }
        for r, cols in rows.items():
            for col, val in cols.items():
                if col == "v":
                    for j, g in self.dvel.items():
                        J[o + r, j] += val * g
                else:
                    J[o + r, o + col] += val

    def events(self):
        """[(function, direction, (key, new value))]: each surface of the regime, only in
        the direction that leaves the present side of it."""
        ref, z, o, G = self.ref, self.z, self.off, self.G
        p = self.p
        eps = p["omega_eps"]
        ev = []
        band = z["band"]
        if band == 0:
            ev.append((lambda t, y: G * y[o + U] - eps, 1, ("band", 1)))
            ev.append((lambda t, y: G * y[o + U] + eps, -1, ("band", -1)))
        elif band == 1:
            ev.append((lambda t, y: G * y[o + U] - eps, -1, ("band", 0)))
        else:
            ev.append((lambda t, y: G * y[o + U] + eps, 1, ("band", 0)))
        su, sF = z["su"], z["sF"]
        ev.append((lambda t, y: y[o + U] + su * U_HYST, -su, ("su", -su)))
        if ref.by_direction and z["side"] != 0:
            ev.append((lambda t, y: self.belt_force(t, y) + sF * F_HYST, -sF, ("sF", -sF)))
        if ref.hb > 0.0:
            hb = ref.hb
            if z["side"] == 0:
                ev.append((lambda t, y: y[o + D] - hb, 1, ("side", 1)))
                ev.append((lambda t, y: y[o + D] + hb, -1, ("side", -1)))
            elif z["side"] == 1:
                ev.append((lambda t, y: y[o + D] - hb, -1, ("side", 0)))
            else:
                ev.append((lambda t, y: y[o + D] + hb, 1, ("side", 0)))
        if self.mode == 2:
            th = self.v_bus + self.Vd
            KgG = p["K_gen"] * G
            if z["cond"] == 0:
                ev.append((lambda t, y: KgG * y[o + U] - th, 1, ("cond", 1)))
                ev.append((lambda t, y: KgG * y[o + U] + th, -1, ("cond", -1)))
            elif z["cond"] == 1:
                ev.append((lambda t, y: y[o + I] + I_BLOCK, -1, ("cond", 0)))
            else:
                ev.append((lambda t, y: y[o + I] - I_BLOCK, 1, ("cond", 0)))
        return ev


class Reference:
    def __init__(self, **over):
        p = dict(DEFAULTS)
        unknown = set(over) - set(p)
        assert not unknown, unknown
        p.update(over)
        self.p = p
        self.G = p["k_ec"] * p["k_mul"] / p["r_pp"]
        e = (p["eta_pp"], p["eta_ec"], p["eta_mul"])
        fwd = tuple(1.0 / x for x in e)
        bwd = fwd if int(p["efficiency_model"]) == 0 else e
        self.M = {True: eq4_mass(p, *fwd), False: eq4_mass(p, *bwd)}
        self.B = {True: self.G * fwd[0] * fwd[1] * fwd[2], False: self.G * bwd[0] * bwd[1] * bwd[2]}
        self.M0 = eq4_mass(p, 1.0, 1.0, 1.0)
        self.mode = int(p["load_mode"])
        self.hb = 0.5 * p["backlash"]
        self.by_direction = int(p["efficiency_model"]) == 1

    # ------------------------------------------------------------ pieces of the model
    def belt(self, d, u, vc, side):
        p = self.p
        if side == 0:
            return 0.0
        return p["k_c"] * (d - side * self.hb) + p["c_c"] * (vc - u)

    def friction(self, w, band):
        p = self.p
        if band == 0:
            return (p["T_cu"] / p["omega_eps"] + p["f_vi"]) * w
        return band * p["T_cu"] + p["f_vi"] * w

    def resistance(self, pol, R_load):
        p = self.p
        if self.mode == 0:
            return p["R_i"] + (p["R_comp"] if pol > 0 else p["R_ext"])
        if self.mode == 1:
            return p["R_i"] + R_load
        return p["R_i"]

    def fwd(self, z):
        """Power flows from the belt into the train (F_b u >= 0), or efficiency_model 0."""
        return not self.by_direction or z["side"] == 0 or z["sF"] * z["su"] > 0

    def pol(self, z):
        return z["su"] if self.mode == 0 else 1

    def sign_of_belt_force(self, d, u, vc, z):
        """Sign of F_b; where it is zero, the sign it takes next (F_b' = k (v_c - u) - c u')."""
        p = self.p
        Fb = self.belt(d, u, vc, z["side"])
        if Fb != 0.0 or z["side"] == 0:
            return _sign(Fb)
        du = -self.B[True] * self.friction(self.G * u, z["band"]) / self.M[True]
        return _sign(p["k_c"] * (vc - u) - p["c_c"] * du)

    def classify(self, d, u, i, vc, v_bus):
        """Discrete state of a continuous one (at the start)."""
        p = self.p
        w = self.G * u
        eps = p["omega_eps"]
        z = {"band": 1 if w > eps else (-1 if w < -eps else 0), "su": _sign(u, vc)}
        if self.hb == 0.0:
            z["side"] = 1
        else:
            z["side"] = 1 if d > self.hb else (-1 if d < -self.hb else 0)
        z["sF"] = self.sign_of_belt_force(d, u, vc, z)
        z["cond"] = 1
        if self.mode == 2:
            emf, th = p["K_gen"] * w, v_bus + 2.0 * p["V_f"]
            z["cond"] = 1 if (i > 0.0 or (i == 0.0 and emf > th)) else (-1 if (i < 0.0 or emf < -th) else 0)
        return z

    def start_block(self, v0, R_load, v_bus):
        """(block state, discrete state) at the start: d = 0, u = v0, steady current."""
        p = self.p
        z = self.classify(0.0, v0, 0.0, v0, v_bus)
        emf = p["K_gen"] * self.G * v0
        if self.mode == 2:
            i0 = z["cond"] * max(0.0, abs(emf) - (v_bus + 2.0 * p["V_f"])) / p["R_i"]
        else:
            i0 = emf / self.resistance(self.pol(z), R_load)
        return [0.0, v0, i0] + [0.0] * (N_BLOCK - 3), z

    def block(self, z, vel, dvel=None, off=0, R_load=5.0, v_bus=12.0):
        return Block(self, z, vel, dvel or {}, off, R_load, v_bus)

    def switch(self, z, what, y, off, vc):
        """Discrete state after the event ``what`` at state y (the block at ``off``)."""
        z = dict(z)
        key, value = what
        z[key] = value
        if key == "cond" and value == 0:
            y[off + I] = 0.0
        if key == "side" and value != 0:  # out of the play: F_b starts with its damping term
            z["sF"] = self.sign_of_belt_force(y[off + D], y[off + U], vc, z)
        return z

    # ------------------------------------------------------------ integration
    def integrate(self, y, z, t0, t1, make_block, vel_of, t_out=(), record=None, rtol=RTOL, atol=ATOL):
        """Integrate [t0, t1] through every regime switch. ``make_block(z)`` returns
        (Block, rhs, jac) of a regime, ``vel_of(t, y)`` the clamp speed; ``record(t, y, z)``
        is called at each time of ``t_out`` (ascending, within (t0, t1])."""
        t = t0
        y = np.array(y, float)
        outs = list(t_out)
        recent = []
        while True:
            blk, rhs, jac = make_block(z)
            ev = blk.events()
            y, t, hit = _march(rhs, jac, ev, t, y, t1, outs, lambda tt, yy, z=z: record(tt, yy, z),
                               rtol=rtol, atol=atol)
            if hit is None:
                return y, z
            z = self.switch(z, ev[hit][2], y, blk.off, vel_of(t, y))
            recent = (recent + [t])[-MAX_SWITCHES:]
            if len(recent) == MAX_SWITCHES and recent[-1] - recent[0] < 1e-6:
                raise RuntimeError(f"{MAX_SWITCHES} regime switches within 1 us before t = {t}: chatter")

    # ------------------------------------------------------------ end stops
    def stops(self, x0, v, h):
        """(impulse [N.s], work [J], force at the end [N]) of the end stops over a step
        with x = x0 + v t."""
        p = self.p
        k, c, s = p["k_stop"], p["c_stop"], p["stroke"]

        def force(t):
            x = x0 + v * t
            if x > s:
                return max(0.0, k * (x - s) + c * v)
            if x < 0.0:
                return -max(0.0, k * (-x) - c * v)
            return 0.0
        x1 = x0 + v * h
        if 0.0 <= min(x0, x1) and max(x0, x1) <= s:
            return 0.0, 0.0, 0.0
        pts = []
        if v != 0.0:   # contact edges and where the rubber stops pushing
            for xe in (0.0, s) + ((s - c * v / k, -c * v / k) if k > 0.0 else ()):
                te = (xe - x0) / v
                if 0.0 < te < h:
                    pts.append(te)
        imp = quad(force, 0.0, h, points=sorted(pts) or None, epsabs=0.0, epsrel=1e-13, limit=200)[0]
        return imp, v * imp, force(h)

    def stored(self, y, z, x):
        """Kinetic + belt + inductance + end-stop spring energy [J]."""
        p = self.p
        de = y[D] - z["side"] * self.hb if z["side"] else 0.0
        pen = max(0.0, x - p["stroke"]) + max(0.0, -x)
        return (0.5 * self.M0 * y[U] ** 2 + 0.5 * p["k_c"] * de * de + 0.5 * p["L_i"] * y[I] ** 2
                + 0.5 * p["k_stop"] * pen * pen)

    # ------------------------------------------------------------ a prescribed run
    def run(self, knots, T_seg, h, R_load=5.0, v_bus=12.0):
        """Drive with the stroke piecewise linear between ``knots``; per-step outputs.
        R_load and v_bus are constants or one value per step (held over it)."""
        knots = np.asarray(knots, float)
        m = int(round(T_seg / h))
        assert abs(m * h - T_seg) < 1e-9 * T_seg, "T_seg must be a multiple of h"
        slopes = np.diff(knots) / T_seg
        n = m * len(slopes)
        R_seq = np.broadcast_to(np.asarray(R_load, float), (n,))
        vb_seq = np.broadcast_to(np.asarray(v_bus, float), (n,))
        y, z = self.start_block(slopes[0], R_seq[0], vb_seq[0])
        y = np.asarray(y, float)
        p = self.p
        E0 = self.stored(y, z, knots[0])
        names = ("F_mean", "F_end", "F_stop", "omega_gen", "i_gen", "d_belt", "u_gen", "i_dc", "E_mech", "E_elec",
                 "E_fric", "E_copper", "E_belt", "E_diode", "E_machine", "E_stop", "E_stored", "E_gear", "E_loss",
                 "x", "v")
        out = {k: np.empty(n) for k in names}
        states = [None] * n          # (y, z) at the end of each step
        # pieces: runs of steps with the same clamp speed, R_load and v_bus
        k = 0
        while k < n:
            j = k // m
            vc, R, vb = slopes[j], float(R_seq[k]), float(vb_seq[k])
            k_end = k + 1
            while k_end < n and k_end // m == j and R_seq[k_end] == R and vb_seq[k_end] == vb:
                k_end += 1
            z["sF"] = self.sign_of_belt_force(y[D], y[U], vc, z)   # v_c may jump at a knot
            if self.mode == 2 and z["cond"] == 0:                  # and v_bus: a blocked bridge may conduct
                emf, th = p["K_gen"] * self.G * y[U], vb + 2.0 * p["V_f"]
                z["cond"] = 1 if emf > th else (-1 if emf < -th else 0)

            def make_block(zz, vc=vc, R=R, vb=vb):
                blk = self.block(zz, lambda t, yy: vc, None, 0, R, vb)

                def jac(t, yy):
                    J = np.zeros((N_BLOCK, N_BLOCK))
                    blk.jac_into(J, t, yy)
                    return J
                return blk, blk.deriv, jac

            def record(t, yy, zz, k0=k):
                states[int(round(t / h)) - 1] = (np.array(yy), dict(zz))
            y, z = self.integrate(y, z, k * h, k_end * h, make_block, lambda t, yy, vc=vc: vc,
                                  t_out=[(q + 1) * h for q in range(k, k_end)], record=record)
            states[k_end - 1] = (y.copy(), dict(z))
            k = k_end
        # outputs per step
        imp_prev, w_stop = 0.0, 0.0
        for k in range(n):
            j = k // m
            vc = slopes[j]
            R, vb = float(R_seq[k]), float(vb_seq[k])
            x0 = knots[j] + vc * (k - j * m) * h
            yk, zk = states[k]
            imp_b = yk[IMP] - imp_prev
            imp_prev = yk[IMP]
            imp_s, w_s, f_s = self.stops(x0, vc, h)
            w_stop += w_s
            x1 = x0 + vc * h
            out["x"][k], out["v"][k] = x1, vc
            out["F_mean"][k] = (imp_b + imp_s) / h
            out["F_end"][k] = self.belt(yk[D], yk[U], vc, zk["side"]) + f_s
            out["F_stop"][k] = f_s
            out["omega_gen"][k] = self.G * yk[U]
            out["i_gen"][k] = yk[I]
            out["d_belt"][k] = yk[D]
            if self.mode == 2:
                out["u_gen"][k] = (math.copysign(vb + 2 * p["V_f"], yk[I]) if yk[I] != 0.0
                                   else p["K_gen"] * self.G * yk[U])
                out["i_dc"][k] = abs(yk[I])
            else:
                out["u_gen"][k] = (self.resistance(self.pol(zk), R) - p["R_i"]) * yk[I]
                out["i_dc"][k] = 0.0
            out["E_mech"][k] = yk[WB] + w_stop
            out["E_elec"][k] = yk[EEL]
            out["E_fric"][k] = yk[EFR]
            out["E_copper"][k] = yk[ECU]
            out["E_diode"][k] = yk[EDI]
            out["E_belt"][k] = yk[EBE]
            out["E_machine"][k] = yk[EMA]
            pen = max(0.0, x1 - p["stroke"]) + max(0.0, -x1)
            out["E_stop"][k] = w_stop - 0.5 * p["k_stop"] * pen * pen    # work less what they hold
            out["E_stored"][k] = self.stored(yk, zk, x1) - E0
        out["E_loss"] = out["E_mech"] - out["E_elec"] - out["E_stored"]
        out["E_gear"] = (out["E_loss"] - out["E_fric"] - out["E_copper"] - out["E_diode"] - out["E_belt"]
                         - out["E_machine"] - out["E_stop"])
        return out

"""The SP-EHSA absorber: state, exact per-regime stepping and energy audit.

Model (all at the belt clamp, stroke metres; omega_gen = G u):

    d' = v - u                                              belt stretch (v: clamp speed v_c)
    M u' = F_b - B (K_i i + tau_f(G u))                     drivetrain, eq. (4) inertia
    L_i i' = K_gen G u - R i - V_off                        generator and load
    F_b = k_c (d - delta) + c_c (v - u)                     belt (zero inside the backlash)
    F   = F_b + F_stop(x, v)                                force on the mounts (stops on the clamp's path)

M and B carry the stage efficiencies by direction of the power entering the train at
the belt (F_b u), R and V_off the load (R_comp/R_ext by generator polarity, R_load, or
a bridge onto v_bus), tau_f the regularised friction. Within one combination of these
("regime") the system is linear with constant inputs (v is constant over a step under
the first-order hold of x), so it is advanced exactly by a matrix exponential, cached
per regime and step length. A step whose regime changes is halved until the change is
located to within h_max / 2**MAX_DEPTH; a new R_load is a change at the step's start,
located the same way. The substep is h_max, or shorter where the belt mode rings faster
than h_max resolves (``BELT_RESOLVE``): a regime change inside a substep is found only
where the substep's end lies in another regime. The current is a state of the exact update, so
the electrical time constant (tens of microseconds) never limits the step.
"""

import math

from .drivetrain import gear_ratio, reflected_mass, stage_factors, torque_gain
from .endstop import endstop_energy, endstop_step
from .friction import friction_affine
from ..numerics.linalg import expm

MAX_DEPTH = 7          # regime changes located to h/128
CACHE_LIMIT = 512      # step lengths (x R_load in mode 1) whose update matrices are kept
#: a piece longer than this many electrical time constants L_i/(R_i + R) may book its
#: resistive energy from the loop's power balance instead of the trapezoid of i^2 (see
#: ``_advance``): the trapezoid weighs a decaying current with h/2 where the decay
#: takes L_i/(R_i + R), so beyond one time constant it can over-count a transient
STIFF_PIECE = 1.0
#: ... and where its trapezoid books more than this many times the loop's power balance
#: (a transient shorter than the piece; a smooth current has the two within 1e-5)
STIFF_EXCESS = 2.0
#: the internal substep resolves the belt mode omega_b = sqrt(k_c / M) where it rings
#: (damping ratio c_c / (2 sqrt(k_c M)) below 1): at most BELT_RESOLVE / omega_b (a
#: third of its period), shorter than h_max where the belt is stiff or the reflected
#: mass small (see ``Absorber._derive``). Assumed numerics: a mode ringing several times
#: per substep hides the sign changes of the belt power F_b u inside it (the drivetrain
#: efficiency's direction), so the piece runs with the wrong direction's efficiency and
#: books negative gear losses, or more energy than it was given (k_c = 1e10 N/m, r_pp
#: = 0.28 m: omega_b h_max = 425; first seen at omega_b h_max = 5, none at 4 or below in
#: tests/test_energy_corners.py's drives); every parameter set of the paper is below 1.1
#: and keeps h_max
BELT_RESOLVE = 2.0

LOSS_TERMS = ("gear", "fric", "machine", "copper", "diode", "belt", "stop")
ENERGY_TERMS = ("mech", "elec") + LOSS_TERMS

#: The regime key's fields in key order, each with the values it takes (see
#: ``Absorber.regime``). The hot path's integer code is the key as a mixed-radix number
#: over these fields (pol the lowest digit): ``encode``, ``decode`` and the terms the
#: hot path adds (``REGIME_TERM``) all derive from this one table.
REGIME_FIELDS = (("pol", (-1, 1)), ("band", (-1, 0, 1)), ("fwd", (False, True)),
                 ("cond", (-1, 0, 1)), ("bz", (-1, 0, 1)))


def _regime_weights():
    weights, w = [], 1
    for _, values in REGIME_FIELDS:
        weights.append(w)
        w *= len(values)
    return tuple(weights), w


REGIME_WEIGHTS, N_REGIMES = _regime_weights()          # (1, 2, 6, 12, 36), 108
#: field -> {value: its term of the code}
REGIME_TERM = {name: {x: k * w for k, x in enumerate(values)}
               for (name, values), w in zip(REGIME_FIELDS, REGIME_WEIGHTS)}


class Update:
    """The exact update of one regime over one piece h (``Absorber._update``).

    ``d_row``, ``u_row``, ``i_row``: the next state's rows and ``imp_row`` the belt
    impulse's, each a 6-vector to dot with z = (d, u, i, v, 1, V_off); then the
    coefficients of the piece's energy booking, premultiplied as the booking would
    (same rounding): ``half_dM`` = (M - M0)/2, ``df_hh`` = (B/G - 1) h/2, the friction
    line ``cf``, ``t0``, the loop resistance ``R`` and ``R_ext`` = R - R_i, ``cc_hh`` =
    c_c h/2, ``hh`` = h/2; the bridge's conduction ``cond`` and the belt ``contact``;
    ``half_k`` = k_c/2 in contact (else 0) and ``delta`` the backlash offset of the
    spring, for the piece's stored energy.
    """

    __slots__ = ("d_row", "u_row", "i_row", "imp_row", "half_dM", "df_hh", "cf", "t0", "R", "cond",
                 "contact", "R_ext", "cc_hh", "hh", "half_k", "delta")

    def __init__(self, **fields):
        for name in self.__slots__:
            setattr(self, name, fields.pop(name))
        if fields:
            raise TypeError(f"Update has no fields {sorted(fields)}")


class Absorber:
    """One SP-EHSA instance. ``p`` is a validated parameter mapping (see params.TABLE)."""

    #: The full internal state: what FMU get/set state saves and restores onto a fresh
    #: object built from the same parameters (the rest is derived from them, or a cache,
    #: or scratch of one step). tests/test_state_declarations.py checks it against every
    #: attribute a step writes. The energies are the accumulators E_<term> themselves.
    STATE = (("t", "d", "u", "i", "x", "v", "steps", "F_mean", "F_mean_prev", "F_end", "F_belt", "F_stop",
              "F_out") + tuple("E_" + k for k in ENERGY_TERMS)
             + ("E_stored0", "P_mech", "P_elec", "P_elec_inst", "outside", "stop_hits", "R_load", "v_bus",
                "V_off"))

    def __init__(self, p):
        self.p = dict(p)
        self._derive()
        self.start(0.0, 0.0, 5.0, 0.0)

    # ------------------------------------------------------------------ set-up
    def _derive(self):
        p = self.p
        self.G = gear_ratio(p["r_pp"], p["k_ec"], p["k_mul"])
        self.M0 = reflected_mass(p)
        em = int(p["efficiency_model"])
        self.mode = int(p["load_mode"])
        self.M = {}
        self.B = {}
        for fwd in (True, False):
            f = stage_factors(p, fwd, em)
            self.M[fwd] = reflected_mass(p, f)
            self.B[fwd] = torque_gain(p, f)
        self.use_direction = em == 1
        self.hb = 0.5 * p["backlash"]
        self.eps = p["omega_eps"]
        self.Vd = 2.0 * p["V_f"]
        # hot-path copies of the table
        self.kc, self.cc = p["k_c"], p["c_c"]
        self.KgG = p["K_gen"] * self.G
        self.stroke = p["stroke"]
        # the belt mode at the lightest reflected mass (the fastest of the two directions)
        m_min = min(self.M[True], self.M[False])
        self.omega_b = math.sqrt(p["k_c"] / m_min)
        zeta_b = p["c_c"] / (2.0 * math.sqrt(p["k_c"] * m_min))
        self.h_max = min(p["h_max"], BELT_RESOLVE / self.omega_b) if zeta_b < 1.0 else p["h_max"]
        self.Ri = p["R_i"]
        self.Li = p["L_i"]
        self.stiff_hh = 0.5 * STIFF_PIECE * p["L_i"]
        self.half_M0 = 0.5 * self.M0
        self.half_Li = 0.5 * p["L_i"]
        self.dK = p["K_i"] - p["K_gen"]
        self.has_fric = p["T_cu"] != 0.0 or p["f_vi"] != 0.0
        self.output_mode = int(p["output_mode"])
        self.Ki = p["K_i"]
        self._code = self._make_code()
        self._cache = {}
        self._tab_key = self._tab = None

    def start(self, x, v, R_load, v_bus):
        """(Re)start at rest relative to the belt: d = 0, rotor at the stroke speed,
        current at its quasi-static value; energies zero."""
        self.t = 0.0
        self.d = 0.0
        self.u = v
        self.i = 0.0
        key = self.regime(0.0, v, 0.0, v, v_bus)
        self.i = self._quasi_static_current(key, v, R_load, v_bus)
        self.x = x
        self.v = v
        self.R_load = R_load        # R_load, v_bus held over the last step
        self.v_bus = v_bus
        self.V_off = v_bus + self.Vd
        self.steps = 0
        self.F_mean = 0.0
        self.F_mean_prev = None
        self.F_end = self.F_belt = self.F_stop = self.F_out = 0.0
        for k in ENERGY_TERMS:
            setattr(self, "E_" + k, 0.0)
        self.E_stored0 = self.stored_energy()
        self.P_mech = 0.0
        self.P_elec = 0.0
        self.P_elec_inst = 0.0
        self.outside = x < 0.0 or x > self.p["stroke"]
        self.stop_hits = 0

    def _quasi_static_current(self, key, u, R_load, v_bus):
        p = self.p
        emf = p["K_gen"] * self.G * u
        cond = key[3]
        R = self._resistance(key, R_load)
        if self.mode == 2:
            return cond * max(0.0, abs(emf) - (v_bus + self.Vd)) / R if cond else 0.0
        return emf / R

    # ---------------------------------------------------------------- regimes
    def regime(self, d, u, i, v, v_bus):
        """Regime key (polarity, friction band, forward, conduction, belt contact)."""
        w = self.G * u
        eps = self.eps
        band = 1 if w > eps else (-1 if w < -eps else 0)
        mode = self.mode
        pol = (1 if u >= 0.0 else -1) if mode == 0 else 1
        hb = self.hb
        if hb == 0.0:
            bz = 1
            fb = self.kc * d + self.cc * (v - u)
        else:
            bz = 1 if d > hb else (-1 if d < -hb else 0)
            fb = self.kc * (d - bz * hb) + self.cc * (v - u) if bz else 0.0
        fwd = (fb * u >= 0.0) if self.use_direction else True
        if mode == 2:
            if i > 0.0:
                cond = 1
            elif i < 0.0:
                cond = -1
            else:
                emf = self.KgG * u
                th = v_bus + self.Vd
                cond = 1 if emf > th else (-1 if emf < -th else 0)
        else:
            cond = 1
        return pol, band, fwd, cond, bz

    def _make_code(self):
        """``regime`` fused into one small integer for the hot path: ``encode`` of its
        key, summed term by term (``REGIME_TERM``) in the same branches as ``regime``
        (cheap to compare and hash). A closure over the constants it reads (built once
        in ``_derive``): no attribute loads, no bound-method call, no tuple. It pays:
        with ``encode(regime(...))`` in its place a 1 ms step of the physics costs
        about 51 000 instead of 31 700 instructions (benchmarks/bench_step.py --cg-physics;
        the whole FMU step is about 125 000). tests/test_sp_ehsa_regimes.py checks
        ``decode(code(s)) == regime(s)`` for states in every regime and about every
        boundary between two. (A NaN current, which the slave refuses, reads as
        cond -1 here and as the threshold test in ``regime``.)"""
        G, eps, mode, hb, kc, cc = self.G, self.eps, self.mode, self.hb, self.kc, self.cc
        use_direction, KgG, Vd = self.use_direction, self.KgG, self.Vd
        T = REGIME_TERM
        pol_p, pol_n = T["pol"][1], T["pol"][-1]
        band_p, band_0, band_n = T["band"][1], T["band"][0], T["band"][-1]
        fwd_t, fwd_f = T["fwd"][True], T["fwd"][False]
        cond_p, cond_0, cond_n = T["cond"][1], T["cond"][0], T["cond"][-1]
        bz_p, bz_0, bz_n = T["bz"][1], T["bz"][0], T["bz"][-1]

        def code(d, u, i, v, v_bus):
            w = G * u
            c = band_p if w > eps else (band_n if w < -eps else band_0)
            c += pol_p if (u >= 0.0 or mode != 0) else pol_n
            if hb == 0.0:
                c += bz_p
                fb = kc * d + cc * (v - u)
            elif d > hb:
                c += bz_p
                fb = kc * (d - hb) + cc * (v - u)
            elif d < -hb:
                c += bz_n
                fb = kc * (d + hb) + cc * (v - u)
            else:
                c += bz_0
                fb = 0.0
            c += fwd_t if (fb * u >= 0.0 or not use_direction) else fwd_f
            if mode == 2:
                if i > 0.0:
                    c += cond_p
                elif i == 0.0:
                    emf = KgG * u
                    th = v_bus + Vd
                    c += cond_p if emf > th else (cond_n if emf < -th else cond_0)
                else:
                    c += cond_n
            else:
                c += cond_p
            return c
        return code

    @staticmethod
    def encode(key):
        """The code integer of a regime key (inverse of ``decode``): the sum of its
        fields' ``REGIME_TERM``, 0 .. N_REGIMES - 1."""
        return sum(REGIME_TERM[name][x] for (name, _), x in zip(REGIME_FIELDS, key))

    @staticmethod
    def decode(code):
        """The regime key of a code integer (see ``encode``)."""
        return tuple(values[(code // w) % len(values)] for (_, values), w in zip(REGIME_FIELDS, REGIME_WEIGHTS))

    def _resistance(self, key, R_load):
        p = self.p
        if self.mode == 0:
            return p["R_i"] + (p["R_comp"] if key[0] > 0 else p["R_ext"])
        if self.mode == 1:
            return p["R_i"] + R_load
        return p["R_i"]

    def system(self, key, R_load):
        """Continuous-time (A, Bw) of a regime: s' = A s + Bw w, s = (d, u, i),
        w = (v, 1, V_off) with V_off = v_bus + 2 V_f."""
        p = self.p
        pol, band, fwd, cond, bz = key
        M, B, G = self.M[fwd], self.B[fwd], self.G
        k = p["k_c"] if bz else 0.0
        c = p["c_c"] if bz else 0.0
        delta = bz * self.hb
        cf, t0 = friction_affine(band, p["T_cu"], p["f_vi"], self.eps)
        L = p["L_i"]
        R = self._resistance(key, R_load)
        A = [[0.0, -1.0, 0.0],
             [k / M, -(c + B * cf * G) / M, -B * p["K_i"] / M],
             [0.0, p["K_gen"] * G / L, -R / L]]
        Bw = [[1.0, 0.0, 0.0],
              [c / M, (-k * delta - B * t0) / M, 0.0],
              [0.0, 0.0, 0.0]]
        if self.mode == 2:
            if cond == 0:
                A[2] = [0.0, 0.0, 0.0]   # the bridge blocks: i stays 0
            else:
                Bw[2][2] = -cond / L
        return A, Bw

    def _update(self, code, R_load, h):
        """Exact update of one regime over h: next-state rows and impulse row, each a
        6-vector to dot with z = (d, u, i, v, 1, V_off), plus the energy coefficients."""
        key = self.decode(code)
        A, Bw = self.system(key, R_load)
        n = 6
        big = [[0.0] * (2 * n) for _ in range(2 * n)]
        for r in range(3):
            for col in range(3):
                big[r][col] = A[r][col] * h
                big[r][3 + col] = Bw[r][col] * h
        for r in range(n):
            big[r][n + r] = h
        E = expm(big)
        rows = [E[r][:n] for r in range(3)]
        psi = [[E[r][n + col] for col in range(n)] for r in range(n)]
        k = self.p["k_c"] if key[4] else 0.0
        c = self.p["c_c"] if key[4] else 0.0
        delta = key[4] * self.hb
        imp = [k * (psi[0][j] - delta * psi[4][j]) + c * (psi[3][j] - psi[1][j]) for j in range(n)]
        cf, t0 = friction_affine(key[1], self.p["T_cu"], self.p["f_vi"], self.eps)
        hh = 0.5 * h
        R = self._resistance(key, R_load)
        return Update(d_row=rows[0], u_row=rows[1], i_row=rows[2], imp_row=imp,
                      half_dM=(self.M[key[2]] - self.M0) * 0.5, df_hh=(self.B[key[2]] / self.G - 1.0) * hh,
                      cf=cf, t0=t0, R=R, cond=key[3], contact=key[4] != 0, R_ext=R - self.Ri,
                      cc_hh=self.cc * hh, hh=hh, half_k=0.5 * k, delta=delta)

    def _table(self, h):
        """The cache of update matrices for step h (and the current R_load in mode 1)."""
        ck = (h, self.R_load) if self.mode == 1 else h
        tab = self._cache.get(ck)
        if tab is None:
            if len(self._cache) >= CACHE_LIMIT:
                self._cache.clear()
            tab = self._cache[ck] = {}
        self._tab_key, self._tab = ck, tab
        return tab

    # ------------------------------------------------------------------ stepping
    def step(self, x, v, R_load, v_bus, h):
        """Advance over one communication step [t_k, t_k + h]; R_load, v_bus held.

        The mounts follow the first-order hold x_k + v_k (t - t_k) without jumping: the
        gap between x_k and the previous hold's end point x_end = x_(k-1) + v_(k-1) h is
        spread over this step, so the stroke runs x_end + v_c (t - t_k) with
        v_c = v_k + (x_k - x_end)/h and ends at x_k + v_k h, as the hold does. Belt clamp
        and end stops both sit between the mounts, so both follow this one path: the
        work done on the absorber is then exactly v_c times the step's impulse, and the
        energy books close with any velocity the host sends. A host that sends chord
        velocities leaves no gap (v_c = v_k); one that sends instantaneous velocities
        gets the step-mean velocity to second order (the plain hold lags h/2: -2.3 %
        power at 1 ms on a class B road); one that connects only x still drives the belt.
        Returns a list of warning texts (empty normally).
        """
        x0 = self.x
        vc = v + (x - x0) / h
        self.v = vc
        # a new R_load (mode 1) switches the load at t_k: the current settles to it within
        # L_i/(R_i + R_load) (6-16 us), far inside a step, so the step's first piece is
        # located as a regime switch at t_k would be (halved down to h/2**MAX_DEPTH),
        # else the trapezoidal books of i^2 would span the jump
        switched = self.mode == 1 and R_load != self.R_load
        self.R_load = R_load
        self.v_bus = v_bus
        self.V_off = v_bus + self.Vd
        e_mech0 = self.E_mech
        e_elec0 = self.E_elec
        self._impulse = 0.0
        hm = self.h_max
        if h <= hm:
            self._advance(h, 0, switched)
        else:
            n = int(math.ceil(h / hm - 1e-9))
            hs = h / n
            self._advance(hs, 0, switched)
            for _ in range(n - 1):
                self._advance(hs, 0)
        x1 = x + v * h          # = x0 + vc h up to rounding; the hold's end is the contract
        stroke = self.stroke
        if 0.0 <= x0 <= stroke and 0.0 <= x1 <= stroke:
            imp_stop = f_stop_end = 0.0
        else:
            p = self.p
            imp_stop, loss_stop, f_stop_end = endstop_step(x0, vc, h, stroke, p["k_stop"], p["c_stop"])
            self.E_stop += loss_stop
        self.E_mech += vc * (self._impulse + imp_stop)
        prev = self.F_mean if self.steps else None
        self.F_mean_prev = prev
        f_mean = self.F_mean = (self._impulse + imp_stop) / h
        self.steps += 1
        fb = (self.kc * self.d + self.cc * (vc - self.u)) if self.hb == 0.0 else self.belt_force(self.d, self.u, vc)
        self.F_belt = fb
        self.F_end = fb + f_stop_end
        self.F_stop = f_stop_end
        self.F_out = output_force(self.output_mode, self.F_end, f_mean, prev)
        self.t += h
        self.x = x1
        self.P_mech = (self.E_mech - e_mech0) / h
        self.P_elec = (self.E_elec - e_elec0) / h
        if self.outside or not (0.0 <= x1 <= stroke and 0.0 <= x0 <= stroke):
            return self._stop_events(x0, x1)
        return ()

    def _stop_events(self, x0, x1):
        stroke = self.p["stroke"]
        out = x1 < 0.0 or x1 > stroke or x0 < 0.0 or x0 > stroke
        msgs = []
        if out and not self.outside:
            self.stop_hits += 1
            side = "full compression (x > stroke)" if max(x0, x1) > stroke else "full extension (x < 0)"
            msgs.append(f"stroke left at t = {self.t:.6g} s towards {side}: x = {x1:.6g} m, "
                        f"stroke = {stroke:g} m; the end stop takes the load")
        self.outside = x1 < 0.0 or x1 > stroke
        return msgs

    def _advance(self, h, depth, switched=False):
        """Advance the internal state over h, halving where the regime changes, and book
        the energy of the piece: kinetic terms exact, the rest trapezoidal. ``switched``:
        the regime changed at the start of h (a new R_load): the first half is halved
        again, down to MAX_DEPTH, as for a switch located at the start."""
        if switched and depth < MAX_DEPTH:
            self._advance(0.5 * h, depth + 1, True)
            self._advance(0.5 * h, depth + 1)
            return
        v = self.v
        d, u, i = self.d, self.u, self.i
        regime_code = self._code
        code = regime_code(d, u, i, v, self.v_bus)
        tab = self._tab
        if self._tab_key != ((h, self.R_load) if self.mode == 1 else h):
            tab = self._table(h)
        upd = tab.get(code)
        if upd is None:
            upd = tab[code] = self._update(code, self.R_load, h)
        P0, P1, P2, imp = upd.d_row, upd.u_row, upd.i_row, upd.imp_row
        mode2 = self.mode == 2
        if mode2:  # only the bridge has a voltage input (V_off)
            z5 = self.V_off
            k0, k1, k2, ki = P0[4] + P0[5] * z5, P1[4] + P1[5] * z5, P2[4] + P2[5] * z5, imp[4] + imp[5] * z5
        else:
            k0, k1, k2, ki = P0[4], P1[4], P2[4], imp[4]
        d1 = P0[0] * d + P0[1] * u + P0[2] * i + P0[3] * v + k0
        u1 = P1[0] * d + P1[1] * u + P1[2] * i + P1[3] * v + k1
        i1 = P2[0] * d + P2[1] * u + P2[2] * i + P2[3] * v + k2
        blocked = False
        if mode2:
            cond = upd.cond
            if cond and i1 * cond < 0.0:
                # the conducting diode pair blocks as its current reaches zero: a regime
                # change inside the piece, located by halving like any other, even where
                # the end state reads as conducting again (an EMF still above v_bus +
                # 2 V_f: a rotor-inductance mode ringing through zero). Not located, the
                # piece ran the pair backwards past the zero, the bus driving the rotor,
                # and booked that as delivered (61 % of the books from nothing at K_gen =
                # K_i = 0.3, R_i = 0.01 Ohm: tests/test_energy_corners.py)
                i1 = 0.0
                blocked = True
        if depth < MAX_DEPTH and (blocked or regime_code(d1, u1, i1, v, self.v_bus) != code):
            self._advance(0.5 * h, depth + 1)
            self._advance(0.5 * h, depth + 1)
            return
        dimp = imp[0] * d + imp[1] * u + imp[2] * i + imp[3] * v + ki
        self._impulse += dimp
        self.d, self.u, self.i = d1, u1, i1
        # --- energy of the piece
        G = self.G
        w0, w1 = G * u, G * u1
        cf, t0, hh = upd.cf, upd.t0, upd.hh
        tf0, tf1 = cf * w0 + t0, cf * w1 + t0
        e_fric = hh * (tf0 * w0 + tf1 * w1) if self.has_fric else 0.0
        Ki = self.Ki
        e_gear = upd.half_dM * (u1 * u1 - u * u) + upd.df_hh * ((Ki * i + tf0) * w0 + (Ki * i1 + tf1) * w1)
        e_machine = self.dK * hh * (w0 * i + w1 * i1) if self.dK != 0.0 else 0.0
        ii = hh * (i * i + i1 * i1)
        if mode2:
            ai = hh * (abs(i) + abs(i1))
            e_copper = upd.R * ii
            e_diode = self.Vd * ai
            e_elec = self.v_bus * ai
            self.P_elec_inst = self.v_bus * abs(i1)
        else:
            R, R_ext = upd.R, upd.R_ext
            if R * hh > self.stiff_hh:
                # more than STIFF_PIECE electrical time constants: a current far from its
                # quasi-static value (the load just switched: R_load, or R_comp/R_ext at
                # a polarity change; or a rotor that follows a jump of v within a sliver
                # of the piece) decays within a sliver of the piece, where the trapezoid
                # books R h/2 i0^2 for an energy of L i0^2/2 (R = 1e9 Ohm: kilojoules
                # from nothing). The loop's power balance L i i' = e i - R i^2,
                # e = K_gen G u, bounds what the resistors can have taken: the converted
                # energy (the trapezoid of e i) less the inductance's gain (exact). Where
                # the trapezoid books more than STIFF_EXCESS times that, the balance is
                # booked; a smooth current (every step of a ride: the two agree to
                # 1e-5) keeps the trapezoid
                eR = self.KgG * hh * (u * i + u1 * i1) + 0.5 * self.Li * (i * i - i1 * i1)
                if R * ii > STIFF_EXCESS * eR:
                    ii = eR / R if eR > 0.0 else 0.0
            e_copper = self.Ri * ii
            e_elec = R_ext * ii
            e_diode = 0.0
            self.P_elec_inst = R_ext * i1 * i1
        if upd.contact:
            s0, s1 = v - u, v - u1
            e_belt = upd.cc_hh * (s0 * s0 + s1 * s1)
            de0, de1 = d - upd.delta, d1 - upd.delta
            spring = upd.half_k * (de1 * de1 - de0 * de0)
        else:
            e_belt = spring = 0.0
        # the piece's dissipation, exact for the linear regime: the work at the clamp less
        # what the rotor, the belt spring and the inductance stored. No piece can deliver
        # more than that; trapezoids over a piece that a transient spans do (a rotor
        # started at the stroke speed and braked by a strong generator within a sliver
        # of the piece: 51 J delivered for 8 J released at K_gen = K_i = 1, r_pp = 1 mm).
        # There every book of the piece is scaled by one factor to the exact dissipation.
        # A smooth piece delivers 80-90 % of it (measured: never above it in modes 0-2 at
        # 1-4 ms steps) and keeps its trapezoids
        dissipated = v * dimp - (self.half_M0 * (u1 * u1 - u * u) + spring + self.half_Li * (i1 * i1 - i * i))
        if e_elec > dissipated and e_elec > 0.0:
            booked = e_fric + e_gear + e_machine + e_copper + e_elec + e_diode + e_belt
            if dissipated > 0.0:
                k = dissipated / booked if booked > dissipated else 1.0
            else:
                # nothing dissipated: with efficiency by power flow nothing is delivered;
                # the paper's 1/eta-always convention books gear gains here (its own
                # energy from nothing, kept as it is: tests/test_sp_ehsa_physics.py)
                k = 0.0 if self.use_direction else 1.0
            e_fric *= k
            e_gear *= k
            e_machine *= k
            e_copper *= k
            e_elec *= k
            e_diode *= k
            e_belt *= k
        if self.has_fric:
            self.E_fric += e_fric
        self.E_gear += e_gear
        if self.dK != 0.0:
            self.E_machine += e_machine
        self.E_copper += e_copper
        self.E_elec += e_elec
        if mode2:
            self.E_diode += e_diode
        if upd.contact:
            self.E_belt += e_belt

    # ------------------------------------------------------------------ outputs
    def stored_energy(self):
        """Kinetic + belt spring + inductance + end-stop spring energy [J]."""
        p = self.p
        d = self.d
        hb = self.hb
        de = d - hb if d > hb else (d + hb if d < -hb else 0.0)
        return (0.5 * self.M0 * self.u ** 2 + 0.5 * p["k_c"] * de * de
                + 0.5 * p["L_i"] * self.i ** 2 + endstop_energy(self.x, p["stroke"], p["k_stop"]))

    @property
    def E(self):
        """Energies [J] by term, as a new dict (the accumulators, and the state, are the
        attributes E_mech, E_elec, E_gear, ...: plain attributes cost half a dict entry
        per update, and the snapshot of a step reads them without building a dict)."""
        return {k: getattr(self, "E_" + k) for k in ENERGY_TERMS}

    def loss_energy(self):
        """All dissipated energy [J]: gears, friction, copper, diodes, machine, belt, stops."""
        return sum(getattr(self, "E_" + k) for k in LOSS_TERMS)

    def force_output(self, output_mode):
        """F [N] as the host should see it in ``output_mode`` (``output_force``; step
        writes the one of the parameter ``output_mode`` to F_out)."""
        return output_force(output_mode, self.F_end, self.F_mean, self.F_mean_prev)

    def terminal_voltage(self):
        """Generator terminal voltage [V] (emf less the internal drop)."""
        p = self.p
        emf = p["K_gen"] * self.G * self.u
        if self.mode == 2:
            if self.i == 0.0:
                return emf
            return math.copysign(self.v_bus + self.Vd, self.i)
        key = self.regime(self.d, self.u, self.i, self.v, 0.0)
        return (self._resistance(key, self.R_load) - p["R_i"]) * self.i

    # ------------------------------------------------------- continuous reference
    def belt_force(self, d, u, v):
        """Belt force [N] at stretch d, rim speed u and clamp speed v (zero in the play)."""
        p = self.p
        hb = self.hb
        if d > hb or hb == 0.0:
            return p["k_c"] * (d - hb) + p["c_c"] * (v - u)
        if d < -hb:
            return p["k_c"] * (d + hb) + p["c_c"] * (v - u)
        return 0.0

    def elec_power(self, s, v, R_load, v_bus):
        """Instantaneous electrical power [W] into the load or bus at state s."""
        d, u, i = s
        if self.mode == 2:
            return v_bus * abs(i)
        key = self.regime(d, u, i, v, v_bus)
        return (self._resistance(key, R_load) - self.p["R_i"]) * i * i

    def rhs(self, s, v, R_load, v_bus):
        """Continuous right-hand side (d', u', i') at state s, for reference solvers."""
        d, u, i = s
        key = self.regime(d, u, i, v, v_bus)
        A, Bw = self.system(key, R_load)
        w = (v, 1.0, v_bus + self.Vd)
        return [sum(a * x for a, x in zip(A[r], s)) + sum(b * y for b, y in zip(Bw[r], w))
                for r in range(3)]



def output_force(output_mode, F_end, F_mean, F_mean_prev):
    """F [N] on the mounts as the host sees it (params ``output_mode``): 0 the force at
    the step's end, 1 the step's mean, 2 the mean extrapolated one step,
    2 F_mean - F_mean_prev (the mean until there is a previous step)."""
    if output_mode == 0:
        return F_end
    if output_mode == 2 and F_mean_prev is not None:
        return 2.0 * F_mean - F_mean_prev
    return F_mean


"""The 4-DOF motorcycle: state, exact per-regime stepping, outputs and energy audit.

Between regime changes (tyre contact, fork and rear stops, damper direction) the model
is linear with constant inputs (road velocities and F_shock held, road heights a
first-order hold). The state is advanced in the deflection coordinates y of
elements.py (the four measures' deviations from the static state and their rates),
in which the road drops out: one piece of a step is y(t+h) = exp(G h) (y, F_shock, 1),
the matrix cached per regime and piece length, and the road heights follow their hold.
The tyre deflection rates step with the road rate at each communication point (the
wheel velocities are continuous). The positions and velocities q, q' (``s``) follow
from y and the road at the end of each step. A piece whose regime differs at its end
is halved until the change is located to h / 2**max_depth (h / 2**max_depth_dir for a
damper's change of direction, where the force is continuous). Any stiffness (tyres,
stops) is exact at any step; nothing is explicit.

Energy audit, per piece: work of the road on the tyres (dz_road times the Simpson
impulse of the tyre force), work of F_shock on the vehicle (-F_shock times the stroke
change, exact), dissipation of every damper (Simpson on c v^2, with the exact mid-piece
state), and the spring energy a one-sided element gives up while it no longer pushes
(relaxation, exact). Stored energy (kinetic, gravity, springs) is a function of the
state. So W_road + W_shock = E_mech + E_front + E_rear + E_tyre + E_stop to Simpson's
error, which falls as h**4: about 1e-8 relative at 1 ms on smooth roads (a bump), 1e-6
on an ISO 8608-like road whose slope is white noise (pieces with a stiff stop in contact
are quartered for the same accuracy). Simpson resolves a mode only if the piece does, so
a piece is also at most RESOLVE / lambda_max (the fastest mode of the elements acting):
near the ends of the tyre and suspension ranges the books then close to Simpson's error
at that piece, 3.5e-4 of the fastest mode's share at most (4e-5 measured,
tests/test_vehicle_corners.py).

Cost (sweeps take millions of steps, so the per-step code is lean): in y a piece is 8
rows of 9 entries (10 with a constant term), against 13-14 for the same update in q, q'
and the road; the mid-piece values the quadrature needs are 5-6 more rows, the
kinematics is the static values plus y. The rows are compiled once per regime and piece
length into straight-line Python (compile_rows). step() writes out the common case (one
piece, no regime change, no stop): _advance and its halving take over otherwise. ``s``,
``a_body`` and ``P`` are worked out on first read after a step (hosts read few outputs).

The written-out common case copies _kinematics, the tyre half of regime() and _outputs()
into step(): composed of those methods instead, the step costs 10 % more (callgrind,
benchmarks/bench_vehicle.py, class B road at 60 km/h: 81.4 k against 74.3 k Ir per step
with the oil damper, 72.4 k against 65.7 k with F_shock). tests/test_vehicle_fast_path.py
checks step() against that composition bit for bit, on a grid of start states that takes
every regime key (tyres off, pulling or pushing; strokes past either stop or inside,
moving either way or in the dead band) and over bumps with contact loss and stops, random
roads and long steps: a change to one of the three rules must be made in step() too, and
that test says where it was not.
"""

import math

from .elements import NY, accelerations, build_elements, generator_matrix, masses, rate_bound
from ..numerics.linalg import expm
from .statics import Statics

NOMINAL = (1, 1, 1, 0, 1, 0)     # both tyres on, dampers "compressing", no stop
ENERGY_TERMS = ("road", "shock", "front", "rear", "tyre", "stop")
CACHE_LIMIT = 4096
STOP_DEPTH = 2                     # pieces with a stop in contact are split at least this often
#: a piece is at most RESOLVE / lambda_max long, lambda_max a bound on the fastest mode of
#: the elements acting in it (elements.rate_bound): the update is exact at any piece, but
#: the books' Simpson rule weighs each quadratic term of the state, which varies as
#: exp(mu t) with |mu| <= 2 lambda_max, with a relative error of about (mu h)^4 / 2880:
#: at most (2 RESOLVE)^4 / 2880 = 3.5e-4 of the fastest mode's share of the books. A mode
#: much faster than the piece (a tyre damper's c / m_wheel of 5e4 1/s at c_tyre = 1e6
#: N.s/m, kicked at every communication point by the step of the road rate) was booked as
#: if it lasted the piece: the books lost 2.5 % of themselves, energy from nothing.
#: Assumed numerics: 0.5 leaves the default parameter set at h_max (lambda_max h_max =
#: 0.36 without stops; with stops in contact at most 0.23 for the quartered pieces), so
#: its results are unchanged bit for bit
RESOLVE = 0.5
#: the elements that act in every regime (tyres while in contact); the stops add theirs
BASE = ("tyre_front", "tyre_rear", "fork", "rear")
MID = (0, 1, 2, 3, 5, 7)           # the entries of y the quadrature needs at mid-piece
_SHARED = {}                       # parameter signature -> update caches (shared by instances)


def compile_rows(rows):
    """f(y, F) -> (row . (y[0..7], F, 1) for row in rows) for constant rows, as one
    straight-line Python function.

    Built once per regime and piece length and called every piece, so only the call
    cost matters: the entries are literals in the code (a float's repr reads back
    exactly), exact zeros are left out and the constant column is added as it is
    (times 1). For 8 rows this is about 3x faster than sum(map(mul, row, z)): no
    iterator steps or calls per entry. ``y`` is the 10 entries of the state (y and the
    two road heights, which no row uses), a tuple or a list (a deserialised FMU state).
    """
    names = [f"y{j}" for j in range(NY)] + ["F"]
    sums = []
    for r in rows:
        terms = [f"{v!r} * {n}" for v, n in zip(r, names) if v != 0.0]
        if r[NY + 1] != 0.0:
            terms.append(repr(r[NY + 1]))
        sums.append(" + ".join(terms) or "0.0")
    code = (f"def rows_dot(y, F):\n    {', '.join(names[:NY])}, _zf, _zr = y\n"
            f"    return ({', '.join(sums)},)\n")
    scope = {"inf": math.inf, "nan": math.nan}     # the reprs of non-finite entries
    exec(compile(code, "<compile_rows>", "exec"), scope)
    return scope["rows_dot"]


def _pos_sq(k, p):
    """Spring energy 0.5 k max(p, 0)^2 [J] of a one-sided element at penetration p [m]."""
    return 0.5 * k * p * p if p > 0.0 else 0.0


def _stop_state(s, ds, lim, k, c):
    """Stop regime at stroke s [m] and rate ds [m/s] between the limits 0 and lim: +1 the
    bottoming stop pushes, -1 the top-out stop pulls, 0 neither (stiffness k [N/m],
    damping c [N.s/m], force k p + c ds on the penetration p)."""
    if s > lim and k * (s - lim) + c * ds > 0.0:
        return 1
    if s < 0.0 and k * s + c * ds < 0.0:
        return -1
    return 0


class _Piece:
    """The exact update of one regime over one piece length h (cached, compiled rows).

    ``end(y, F)``: y at t + h; ``mid(y, F)``: the entries MID of y at t + h/2 (the
    tyre deflections and rates, the fork and shock stroke rates), what the quadrature
    of the energy audit needs; rows of exp(G h) and exp(G h/2) on (y, F_shock, 1).
    ``used[i]``: whether the regime's booking reads MID[i] (else it is 0.0, not worked
    out: a tyre off the road, the shock rate without oil damper or rear stops)."""

    __slots__ = ("end", "mid")

    def __init__(self, rows, half_rows, used):
        self.end = compile_rows(rows)
        zero = (0.0,) * len(rows[0])
        self.mid = compile_rows([half_rows[i] if u else zero for i, u in zip(MID, used)])


class Motorcycle:
    """One vehicle. ``p`` is a validated parameter mapping (see params.TABLE).

    State: ``y`` (the deflection coordinates of elements.py and the road heights z_rf,
    z_rr), ``u`` (dz_rf, dz_rr, F_shock, 1) held over the last step, ``key`` its end
    regime; ``_kin`` (kinematics()) and the outputs ``s`` = (q, q', z_rf, z_rr),
    ``a_body`` and ``P`` follow from them."""

    #: the attributes FMU get/set state saves and restores: what a step writes, the
    #: caches apart (tests/test_state_declarations.py holds it to that). ``s``,
    #: ``a_body`` and ``P`` are the properties, saved as worked out.
    STATE = ("y", "s", "u", "key", "_kin", "t", "steps", "E", "P", "E_stored0", "a_body", "jumps",
             "F_tyre_front", "F_tyre_rear")

    def __init__(self, p):
        self.p = dict(p)
        self.st = Statics(self.p)
        self.els = build_elements(self.p, self.st)
        self.m = masses(self.p)
        self._derive()
        sig = tuple(sorted(self.p.items()))
        if sig not in _SHARED:
            if len(_SHARED) > 64:
                _SHARED.clear()
            _SHARED[sig] = ({}, {}, {}, {})
        self._acc, self._upd, self._pieces, self._a_rows = _SHARED[sig]
        self.start(0.0, 0.0, 0.0, 0.0, 0.0)

    # ------------------------------------------------------------------ set-up
    def _derive(self):
        p, st = self.p, self.st
        self.mode = int(p["rear_damper"])
        rs = int(p["rear_stops"])
        self.rear_stops = rs == 1 or (rs == 0 and self.mode == 1)
        self.a, self.b = st.a, st.b
        self.ic = 1.0 / st.cos_fork
        self.iR = 1.0 / p["leverage_ratio"]
        self.f_asym = p["c_fork_comp"] != p["c_fork_ext"]
        self.r_asym = self.mode == 1 and p["c_oil_comp"] != p["c_oil_ext"]
        self.eps = p["v_eps"]
        # the substep resolves the fastest mode (RESOLVE); a piece with a stop in contact
        # is halved until it resolves the stop's too: h_stop[front stop, rear stop] (a
        # step needing more than MAX_SUBSTEPS of the shortest, h_sub, is refused)
        self.h_max = min(p["h_max"], RESOLVE / rate_bound(p, self.els, BASE))
        stops = {(f, r): BASE + ("fork_bottom",) * f + ("rear_bottom",) * r
                 for f in (False, True) for r in ((False, True) if self.rear_stops else (False,))}
        self.h_stop = {fr: RESOLVE / rate_bound(p, self.els, names) for fr, names in stops.items()}
        #: the shortest piece a step is cut into for resolution: what bounds its cost
        self.h_sub = min(self.h_max, min(self.h_stop.values()))
        self.max_depth = int(p["max_depth"])
        self.max_depth_dir = int(p["max_depth_dir"])
        self.kf, self.cf = p["k_tyre_front"], p["c_tyre_front"]
        self.kr, self.cr = p["k_tyre_rear"], p["c_tyre_rear"]
        self.ksf, self.csf, self.T = p["k_stop_front"], p["c_stop_front"], p["fork_travel"]
        self.ksr, self.csr, self.S = p["k_stop_rear"], p["c_stop_rear"], p["stroke_rear"]
        # the constants of the per-piece functions, unpacked into locals there (one
        # attribute read instead of one per constant)
        self._kin_c = (st.d_tyre_front0, st.d_tyre_rear0, p["sag_front"], p["sag_rear"])
        self._reg_c = (self.kf, self.cf, self.kr, self.cr, self.T, self.S, self.eps,
                       self.f_asym, self.r_asym, self.rear_stops)
        self._tyre_c = (self.kf, self.cf, self.kr, self.cr)
        self._acc_c = (p["c_fork_comp"], p["c_fork_ext"], p["c_oil_comp"], p["c_oil_ext"])
        self._abs_c = (self.a, self.b, self.a + self.b, st.cos_fork, p["leverage_ratio"])

    def start(self, zf, zr, dzf, dzr, F):
        """(Re)start at rest in the static equilibrium for road heights zf, zr [m].

        On a flat road all deviations are zero. Other road heights only move the
        vehicle as a rigid body (two road heights, two rigid-body coordinates), so the
        static forces and strokes are those of the flat road: wheels at zf, zr, body
        at z = (b zf + a zr) / L, theta = (zr - zf) / L. At rest the tyre deflection
        rates are the road rates."""
        self.u = (dzf, dzr, F if self.mode == 0 else 0.0, 1.0)
        self.y = (0.0, dzf, 0.0, dzr, 0.0, 0.0, 0.0, 0.0, zf, zr)
        self._s = self._a_body = None
        kn = self._kin = self._kinematics(self.y)
        self.key = self.regime(kn, NOMINAL)
        self.t = 0.0
        self.steps = 0
        self.E = dict.fromkeys(ENERGY_TERMS, 0.0)
        self._P = dict.fromkeys(ENERGY_TERMS, 0.0)
        self.E_stored0 = self.stored_energy()
        self.jumps = 0
        self._outputs()

    # ---------------------------------------------------------------- regimes
    def _kinematics(self, y):
        """Kinematics (see kinematics()) from the deflection coordinates y: the static
        deflections and strokes plus their deviations, and the rates."""
        d_f0, d_r0, sag_f, sag_r = self._kin_c
        e_f, v_f, e_r, v_r, e_s, v_s, e_x, v_x, _, _ = y
        return (d_f0 + e_f, v_f, d_r0 + e_r, v_r, sag_f + e_s, v_s, sag_r + e_x, v_x)

    def kinematics(self, w):
        """(d_f, d_f', d_r, d_r', s, s', x, x') from an augmented vector
        w = (q, q', z_road, dz_road, ...): tyre deflections [m] and rates [m/s], fork
        stroke [m] and rate, shock stroke [m] and rate (compression positive, from full
        extension)."""
        st, a, b, ic, iR = self.st, self.a, self.b, self.ic, self.iR
        return (st.d_tyre_front0 + w[8] - w[2], w[10] - w[6],
                st.d_tyre_rear0 + w[9] - w[3], w[11] - w[7],
                self.p["sag_front"] + (w[2] - w[0] + a * w[1]) * ic, (w[6] - w[4] + a * w[5]) * ic,
                self.p["sag_rear"] + (w[3] - w[0] - b * w[1]) * iR, (w[7] - w[4] - b * w[5]) * iR)

    def absolute_state(self, y, u):
        """s = (z, theta, z_wf, z_wr, z', theta', z_wf', z_wr', z_rf, z_rr) from the
        deflection coordinates y (with the road heights) and the road rates in u.

        Each wheel sits its tyre deflection below the road; the fork and shock strokes
        then fix the body points above the axles, z - a theta and z + b theta."""
        a, b, L, cos_f, R = self._abs_c
        e_f, v_f, e_r, v_r, e_s, v_s, e_x, v_x, zf, zr = y
        dzf, dzr = u[0], u[1]
        zwf, zwr = zf - e_f, zr - e_r
        pf, pr = zwf - e_s * cos_f, zwr - e_x * R          # body points: front, rear
        vwf, vwr = dzf - v_f, dzr - v_r
        qf, qr = vwf - v_s * cos_f, vwr - v_x * R
        return ((b * pf + a * pr) / L, (pr - pf) / L, zwf, zwr,
                (b * qf + a * qr) / L, (qr - qf) / L, vwf, vwr, zf, zr)

    def regime(self, kn, old):
        """Regime key from kinematics ``kn``; ``old`` supplies the damper directions
        kept inside the dead band v_eps."""
        df, ddf, dr, ddr, s, ds, x, dx = kn
        kf, cf, kr, cr, T, S, eps, f_asym, r_asym, rear_stops = self._reg_c
        tf = 1 if (df > 0.0 and kf * df + cf * ddf > 0.0) else 0
        tr = 1 if (dr > 0.0 and kr * dr + cr * ddr > 0.0) else 0
        fdir = (1 if ds > eps else (-1 if ds < -eps else old[2])) if f_asym else 1
        fstop = 0 if 0.0 <= s <= T else _stop_state(s, ds, T, self.ksf, self.csf)
        rdir = (1 if dx > eps else (-1 if dx < -eps else old[4])) if r_asym else 1
        rstop = _stop_state(x, dx, S, self.ksr, self.csr) if rear_stops and not 0.0 <= x <= S else 0
        return tf, tr, fdir, fstop, rdir, rstop

    def accel_rows(self, key):
        """Cached rows of q'' = A (y, F_shock, 1) for a regime (4 x 10)."""
        rows = self._acc.get(key)
        if rows is None:
            rows = tuple(tuple(r) for r in accelerations(self.p, self.els, key, self.mode == 0))
            self._acc[key] = rows
        return rows

    def _a_body_row(self, key):
        """Cached compiled row 0 of A (the body's vertical acceleration)."""
        f = self._a_rows.get(key)
        if f is None:
            f = self._a_rows[key] = compile_rows(self.accel_rows(key)[:1])
        return f

    def _rows(self, key, h):
        """Cached exact update of a regime over h: the 8 rows of exp(G h) that give y."""
        ck = (key, h)
        rows = self._upd.get(ck)
        if rows is None:
            G = generator_matrix(self.accel_rows(key), self.els)
            E = expm([[v * h for v in r] for r in G])
            rows = tuple(tuple(E[i]) for i in range(NY))
            if len(self._upd) >= CACHE_LIMIT:
                self._upd.clear()
            self._upd[ck] = rows
        return rows

    def _piece(self, key, h):
        """Cached compiled update of a regime over a piece h (see _Piece)."""
        ck = (key, h)
        pc = self._pieces.get(ck)
        if pc is None:
            used = (key[0], key[0], key[1], key[1], True, self.mode == 1 or self.rear_stops)
            pc = _Piece(self._rows(key, h), self._rows(key, 0.5 * h), used)
            if len(self._pieces) >= CACHE_LIMIT:
                self._pieces.clear()
            self._pieces[ck] = pc
        return pc

    # ------------------------------------------------------------------ stepping
    def step(self, zf, zr, dzf, dzr, F, h):
        """Advance over [t, t+h] with road heights zf + dzf (t' - t), zr + dzr (t' - t)
        and F_shock held. Returns a list of warning texts."""
        e_f, v_f, e_r, v_r, e_s, v_s, e_x, v_x, zf0, zr0 = self.y
        dzf0, dzr0, _, _ = self.u
        if zf != zf0 or zr != zr0:
            # (most steps of a host that sends exact slopes; with chord slopes a rounding
            # difference now and then)
            msgs = self._road_jump(zf - zf0, zr - zr0)
            e_f += zf - zf0
            e_r += zr - zr0
        else:
            msgs = []
        # the wheels do not move at the communication point: the tyre deflections take
        # the road's jump, the tyre deflection rates the step of the road rates
        v_f += dzf - dzf0
        v_r += dzr - dzr0
        y = self.y = (e_f, v_f, e_r, v_r, e_s, v_s, e_x, v_x, zf, zr)
        if self.mode != 0:
            F = 0.0
        self.u = (dzf, dzr, F, 1.0)
        d_f0, d_r0, sag_f, sag_r = self._kin_c
        d_f, d_r = d_f0 + e_f, d_r0 + e_r
        kn = self._kin = (d_f, v_f, d_r, v_r, sag_f + e_s, v_s, sag_r + e_x, v_x)  # = _kinematics(y)
        # so only the tyres can change regime here: the strokes and their rates, from
        # which regime() takes the rest, are those the last step ended with
        kf, cf, kr, cr = self._tyre_c
        tf = 1 if (d_f > 0.0 and kf * d_f + cf * v_f > 0.0) else 0     # as regime()
        tr = 1 if (d_r > 0.0 and kr * d_r + cr * v_r > 0.0) else 0
        key = self.key
        if tf != key[0] or tr != key[1]:
            key = self.key = (tf, tr) + key[2:]
        E = self.E
        E0 = dict(E)
        if h <= self.h_max and not (key[3] or key[5]):
            # the common case, one piece and no stop in contact: _advance written out
            # up to the halving, which it takes over if the regime changes in the piece
            piece = self._pieces.get((key, h)) or self._piece(key, h)
            end = piece.end(y, F) + (zf + dzf * h, zr + dzr * h)
            e_f, v_f, e_r, v_r, e_s, v_s, e_x, v_x, _, _ = end
            kn1 = (d_f0 + e_f, v_f, d_r0 + e_r, v_r, sag_f + e_s, v_s, sag_r + e_x, v_x)  # _kinematics
            if self.regime(kn1, key) == key:
                self._account(h, key, kn, piece.mid(y, F), kn1)
                self.y = end
                self._kin = kn1
            else:
                self._advance(h, 0, end)
        elif h <= self.h_max:      # one piece (the same n and piece as below)
            self._advance(h, 0, None)
        else:
            n = max(1, int(math.ceil(h / self.h_max - 1e-9)))
            hs = h / n
            for _ in range(n):
                self._advance(hs, 0, None)
        self.t += h
        self.steps += 1
        self._E0, self._h = E0, h
        self._s = self._a_body = self._P = None     # outputs of the new state, on first use
        kn, key = self._kin, self.key               # _outputs()
        self.F_tyre_front = kf * kn[0] + cf * kn[1] if key[0] else 0.0
        self.F_tyre_rear = kr * kn[2] + cr * kn[3] if key[1] else 0.0
        return msgs

    def _road_jump(self, gf, gr):
        """The road heights jump by gf, gr [m] from the hold of the last step: the tyre
        springs change their energy at once; that is work of the road. Returns the
        warning of the first real jump."""
        kn = self._kin
        kf, kr = self.kf, self.kr
        d_f, d_r = kn[0], kn[2]
        p_f, p_r = d_f + gf, d_r + gr
        if d_f > 0.0 and p_f > 0.0 and d_r > 0.0 and p_r > 0.0:
            # both tyres stay deflected (most steps of a host that sends exact slopes):
            # 0.5 k (p^2 - d^2) = 0.5 k g (d + p), without the cancellation
            self.E["road"] += 0.5 * kf * gf * (d_f + p_f) + 0.5 * kr * gr * (d_r + p_r)
        else:
            self.E["road"] += _pos_sq(kf, p_f) - _pos_sq(kf, d_f) + _pos_sq(kr, p_r) - _pos_sq(kr, d_r)
        if -1e-9 <= gf <= 1e-9 and -1e-9 <= gr <= 1e-9:      # rounding of z + dz h is not a jump
            return []
        self.jumps += 1
        if self.jumps == 1:
            return [f"at t = {self.t:.6g} s z_road jumps by {max(abs(gf), abs(gr)):.3g} m from z_road"
                    " + dz_road h of the last step; the tyre-spring energy change is booked as road work"
                    " (send dz_road as the chord slope to avoid it)"]
        return []

    def _advance(self, h, depth, end):
        """Advance over one piece h in the current regime, halving where it changes.
        ``end``: the end state if already known (the first half of a halved piece)."""
        key = self.key
        y, u = self.y, self.u
        F = u[2]
        piece = self._pieces.get((key, h)) or self._piece(key, h)
        if end is None:
            end = piece.end(y, F) + (y[8] + u[0] * h, y[9] + u[1] * h)
        kn1 = self._kinematics(end)
        key1 = self.regime(kn1, key)
        if key1 != key:
            # contact and stop changes are located finely; a damper's change of direction
            # (its force is continuous there) coarsely
            deep = (key1[0] != key[0] or key1[1] != key[1] or key1[3] != key[3] or key1[5] != key[5])
            split = depth < (self.max_depth if deep else self.max_depth_dir)
        else:
            split = False
        if split or ((key[3] or key[5])
                     and (depth < STOP_DEPTH
                          or h > self.h_stop[key[3] != 0, key[5] != 0])):
            hh = 0.5 * h
            mid = self._piece(key, hh).end(y, F) + (y[8] + u[0] * hh, y[9] + u[1] * hh)
            self._advance(hh, depth + 1, mid)
            self._advance(hh, depth + 1, None)
            return
        self._account(h, key, self._kin, piece.mid(y, F), kn1)
        self.y = end
        self.key = key1
        self._kin = kn1

    def _account(self, h, key, k0, m, k1):
        """Energy of one accepted piece (see module doc).

        ``k0``, ``k1``: kinematics at its start and end; ``m``: the entries MID of y at
        its middle (tyre deflection deviations and rates [m, m/s], fork and shock stroke
        rates [m/s]); the quadrature needs no mid-piece stroke."""
        E = self.E
        dzf, dzr, F, _ = self.u
        d_f0, d_r0, _, _ = self._kin_c
        kf, cf, kr, cr = self._tyre_c
        df0, vf0, dr0, vr0, s0, vs0, x0, vx0 = k0
        df1, vf1, dr1, vr1, s1, vs1, x1, vx1 = k1
        e_f, vmf, e_r, vmr, vms, vmx = m
        h6 = h / 6.0
        # fork damper: Simpson on c v^2
        c = self._acc_c[0] if key[2] > 0 else self._acc_c[1]
        E["front"] += c * h6 * (vs0 * vs0 + 4.0 * vms * vms + vs1 * vs1)
        # rear: oil damper or the F_shock input (exact work: F is held)
        if self.mode == 1:
            c = self._acc_c[2] if key[4] > 0 else self._acc_c[3]
            E["rear"] += c * h6 * (vx0 * vx0 + 4.0 * vmx * vmx + vx1 * vx1)
        else:
            E["shock"] -= F * (x1 - x0)
        # tyres, front then rear: road work (dz times the Simpson impulse) and damping
        # while pushing, else the spring energy the tyre gives up
        road, tyre = E["road"], E["tyre"]
        if key[0]:
            dm = d_f0 + e_f
            road += dzf * h6 * (kf * (df0 + 4.0 * dm + df1) + cf * (vf0 + 4.0 * vmf + vf1))
            tyre += cf * h6 * (vf0 * vf0 + 4.0 * vmf * vmf + vf1 * vf1)
            if df1 < 0.0:
                tyre += 0.5 * kf * df1 * df1
        else:
            tyre += _pos_sq(kf, df0) - _pos_sq(kf, df1)
        if key[1]:
            dm = d_r0 + e_r
            road += dzr * h6 * (kr * (dr0 + 4.0 * dm + dr1) + cr * (vr0 + 4.0 * vmr + vr1))
            tyre += cr * h6 * (vr0 * vr0 + 4.0 * vmr * vmr + vr1 * vr1)
            if dr1 < 0.0:
                tyre += 0.5 * kr * dr1 * dr1
        else:
            tyre += _pos_sq(kr, dr0) - _pos_sq(kr, dr1)
        E["road"] = road
        E["tyre"] = tyre
        # stops: nothing to book while free and inside the travel at both ends
        T = self.T
        if key[3] or not (0.0 <= s0 <= T and 0.0 <= s1 <= T):
            self._account_stop(h6, key[3], self.ksf, self.csf, s0, s1, T, vs0, vms, vs1)
        if self.rear_stops:
            S = self.S
            if key[5] or not (0.0 <= x0 <= S and 0.0 <= x1 <= S):
                self._account_stop(h6, key[5], self.ksr, self.csr, x0, x1, S, vx0, vmx, vx1)

    def _account_stop(self, h6, state, k, c, s0, s1, lim, v0, vm, v1):
        """Stop energy of one piece: stroke s0 -> s1 [m] against the limits 0 and lim,
        stroke rates v0, vm, v1 [m/s]; ``state`` +1 bottom / -1 top in contact, 0 free."""
        E = self.E
        for side, p0, p1 in ((1, s0 - lim, s1 - lim), (-1, -s0, -s1)):
            if state == side:
                E["stop"] += c * h6 * (v0 * v0 + 4.0 * vm * vm + v1 * v1)
                if p1 < 0.0:
                    E["stop"] += 0.5 * k * p1 * p1
            elif p0 > 0.0 or p1 > 0.0:
                E["stop"] += _pos_sq(k, p0) - _pos_sq(k, p1)

    # ------------------------------------------------------------------ outputs
    def _outputs(self):
        """End-of-step tyre forces [N] from the state and its regime."""
        kn, key = self._kin, self.key
        self.F_tyre_front = self.kf * kn[0] + self.cf * kn[1] if key[0] else 0.0
        self.F_tyre_rear = self.kr * kn[2] + self.cr * kn[3] if key[1] else 0.0

    # s, a_body and P: most hosts read few outputs, so these are worked out from the
    # state on first use after a step and kept until the next (set: a state restore)
    @property
    def s(self):
        """(z, theta, z_wf, z_wr, z', theta', z_wf', z_wr', z_rf, z_rr) [m, rad, m/s,
        rad/s]: positions and velocities from the static equilibrium, road heights."""
        s = self._s
        if s is None:
            s = self._s = self.absolute_state(self.y, self.u)
        return s

    @s.setter
    def s(self, value):
        self._s = value

    @property
    def a_body(self):
        """Vertical acceleration of the sprung mass at its centre of gravity [m/s2]."""
        a = self._a_body
        if a is None:
            a = self._a_body = self._a_body_row(self.key)(self.y, self.u[2])[0]
        return a

    @a_body.setter
    def a_body(self, value):
        self._a_body = value

    @property
    def P(self):
        """Mean power of each energy term over the last step [W] (ENERGY_TERMS)."""
        P = self._P
        if P is None:
            E, E0, h = self.E, self._E0, self._h
            P = self._P = {"road": (E["road"] - E0["road"]) / h, "shock": (E["shock"] - E0["shock"]) / h,
                           "front": (E["front"] - E0["front"]) / h, "rear": (E["rear"] - E0["rear"]) / h,
                           "tyre": (E["tyre"] - E0["tyre"]) / h, "stop": (E["stop"] - E0["stop"]) / h}
        return P

    @P.setter
    def P(self, value):
        self._P = value

    def stored_energy(self):
        """Kinetic + gravitational + spring energy [J] of the state (absolute)."""
        p, s, m, st = self.p, self.s, self.m, self.st
        kn = self.kinematics(s + self.u)
        df, _, dr, _, fs, _, x, _ = kn
        g = p["g"]
        e = 0.5 * (m[0] * s[4] ** 2 + m[1] * s[5] ** 2 + m[2] * s[6] ** 2 + m[3] * s[7] ** 2)
        e += g * (m[0] * s[0] + m[2] * s[2] + m[3] * s[3])
        e += _pos_sq(self.kf, df) + _pos_sq(self.kr, dr)
        e += 0.5 * p["k_fork"] * (fs + st.preload_front) ** 2
        e += 0.5 * p["k_rear"] * (x + st.preload_rear) ** 2
        e += _pos_sq(self.ksf, fs - self.T) + _pos_sq(self.ksf, -fs)
        if self.rear_stops:
            e += _pos_sq(self.ksr, x - self.S) + _pos_sq(self.ksr, -x)
        return e

    def mechanical_energy(self):
        """Stored energy now less at the start [J]."""
        return self.stored_energy() - self.E_stored0

    def dissipated_energy(self):
        """All energy dissipated since the start [J]."""
        E = self.E
        return E["front"] + E["rear"] + E["tyre"] + E["stop"]

    def energy_residual(self):
        """W_road + W_shock - E_mech - dissipation [J]: zero up to the audit's error."""
        return self.E["road"] + self.E["shock"] - self.mechanical_energy() - self.dissipated_energy()

    def oil_force(self):
        """Internal oil damper force at the shock [N] (rear_damper 1, else 0)."""
        if self.mode != 1:
            return 0.0
        c = self.p["c_oil_comp"] if self.key[4] > 0 else self.p["c_oil_ext"]
        return c * self._kin[7]

"""The battery circuit of Fig. 18 behind the bridge: state, stepping and energy audit.

    i_in -> [C_bus] --+-- charge path R_s (BMS switch) -- battery (U_oc, R_0, R_1||C_1) -- aux load
                      +-- dump chopper (charge path open only)

States: bus voltage v (across C_bus), polarisation v_1, soc. Within one regime --
(charge path closed, aux load on, chopper mode) -- the circuit is linear in
(v, v_1) with the inputs w = (U_oc, i_in, V_set) held over a piece, and is advanced
by the implicit midpoint rule (the trapezoidal rule for a linear system): A-stable,
so the capacitor takes any step with the input held, and its discrete energy balance
is exact -- every branch power is evaluated at the midpoint state, and

    h v_m i_in = d(C v^2/2) + d(C_1 v_1^2/2) + h (R_s i_c^2 + R_0 i_b^2 + v_1^2/R_1)
                 + h U_oc i_b + h G_aux v_t^2 + h v_m i_dump            (all at midpoint)

holds to round-off. U_oc is frozen over a piece (soc moves by i h / Q, below 1e-6 per
piece), and E_batt = sum U_oc dq is the energy taken into the chemical store. A piece
whose regime changes, or in which the controller would switch, is halved until the
change is located to h / 2**MAX_DEPTH; the switch then happens at the piece's end.
"""

import math

from . import cell, controller, ocv
from .params import V_AUX_NOM

MAX_DEPTH = 8
LOSS_TERMS = ("R_s", "R_0", "R_1")
ENERGY_TERMS = ("in", "batt", "dump", "aux") + LOSS_TERMS
CACHE_LIMIT = 256


class Circuit:
    """One battery circuit. ``p`` is a validated parameter mapping (see params.TABLE)."""

    #: the attributes FMU get/set state saves and restores: what a step writes, the
    #: caches and the scratch of one step apart (tests/test_state_declarations.py holds
    #: it to that; native/battery's state mirrors it, tests/test_native_battery.py)
    STATE = ("t", "v", "v1", "soc", "i_in", "closed", "aux_on", "V_set", "cutoffs", "steps", "soc_out",
             "E", "E_stored0", "P", "U", "v_t", "i_c", "i_b", "i_aux", "i_dump", "dump_mode")

    def __init__(self, p):
        self.p = dict(p)
        self._derive()
        self.start(0.0)

    # ------------------------------------------------------------------ set-up
    def _derive(self):
        p = self.p
        self.Q = 3600.0 * p["Q_nom"]                      # A.s
        self.G_aux_on = cell.G_aux(p["P_aux_nom"], V_AUX_NOM)
        self.latch = int(p["dump_latch"]) == 1
        tau_bus = p["C_bus"] * min(p["R_s"] + p["R_0"], p["R_slope"])
        tau_rc = p["C_1"] * p["R_1"] * p["R_0"] / (p["R_1"] + p["R_0"]) if p["R_0"] > 0 else math.inf
        #: internal substep: h_int, and never above the fastest time constant
        self.h_sub = min(p["h_int"], tau_bus, tau_rc)
        self._cache = {}
        self._rows_cache = {}

    def start(self, i_in):
        """(Re)start at rest: v_1 = 0, soc = soc0, bus at the battery's terminal voltage,
        the BMS and the load switch set from that voltage; energies zero."""
        p = self.p
        self.t = 0.0
        self.soc = p["soc0"]
        self.v1 = 0.0
        self.i_in = i_in
        U = ocv.U_oc(self.soc)
        self.aux_on = self.G_aux_on > 0.0 and U >= p["V_lvd"]
        G = self.G_aux_on if self.aux_on else 0.0
        v_t = U / (1.0 + p["R_0"] * G)
        self.closed = v_t < p["V_max"]
        self.V_set = controller.setpoint(self.latch, v_t, p["V_dump"])
        self.v = v_t
        self.cutoffs = 0
        self.steps = 0
        self.soc_out = not (0.0 <= self.soc <= 1.0)
        self.E = dict.fromkeys(ENERGY_TERMS, 0.0)
        self.E_stored0 = self.stored_energy()
        self.P = dict.fromkeys(ENERGY_TERMS, 0.0)
        self._observe()

    # ---------------------------------------------------------------- regimes
    def regime(self, v):
        """(charge path closed, aux on, chopper mode) at bus voltage v [V]."""
        p = self.p
        mode = controller.dump_mode(v, not self.closed, self.V_set, p["R_slope"], p["R_dump"])
        return self.closed, self.aux_on, mode

    def rows(self, key):
        """Affine rows over (v, v_1, U_oc) of v_t, i_c, i_aux, i_b; (g, k) of the chopper
        (i_dump = g v + k V_set); the charge-path conductance."""
        r = self._rows_cache.get(key)
        if r is not None:
            return r
        p = self.p
        closed, aux_on, mode = key
        g_s = 1.0 / p["R_s"] if closed else 0.0
        G = self.G_aux_on if aux_on else 0.0
        r = dict(cell.terminal_rows(g_s, G, p["R_0"]))
        r["i_dump"] = controller.dump_affine(mode, p["R_slope"], p["R_dump"])
        r["g_s"] = g_s
        self._rows_cache[key] = r
        return r

    def system(self, key):
        """(A, Bw) of s' = A s + Bw w, s = (v, v_1), w = (U_oc, i_in, V_set)."""
        p = self.p
        r = self.rows(key)
        C, C1, R1 = p["C_bus"], p["C_1"], p["R_1"]
        ic, ib = r["i_c"], r["i_b"]
        g_d, k_d = r["i_dump"]
        A = [[-(ic[0] + g_d) / C, -ic[1] / C],
             [ib[0] / C1, (ib[1] - 1.0 / R1) / C1]]
        Bw = [[-ic[2] / C, 1.0 / C, -k_d / C],
              [ib[2] / C1, 0.0, 0.0]]
        return A, Bw

    def _update(self, key, h):
        """Cached implicit-midpoint update over h: s1 = Phi s0 + Gam w."""
        ck = (key, h)
        upd = self._cache.get(ck)
        if upd is not None:
            return upd
        A, Bw = self.system(key)
        hh = 0.5 * h
        m00, m01 = 1.0 - hh * A[0][0], -hh * A[0][1]
        m10, m11 = -hh * A[1][0], 1.0 - hh * A[1][1]
        det = m00 * m11 - m01 * m10
        inv = ((m11 / det, -m01 / det), (-m10 / det, m00 / det))
        n00, n01 = 1.0 + hh * A[0][0], hh * A[0][1]
        n10, n11 = hh * A[1][0], 1.0 + hh * A[1][1]
        phi = ((inv[0][0] * n00 + inv[0][1] * n10, inv[0][0] * n01 + inv[0][1] * n11),
               (inv[1][0] * n00 + inv[1][1] * n10, inv[1][0] * n01 + inv[1][1] * n11))
        gam = tuple(tuple(h * (inv[rr][0] * Bw[0][c] + inv[rr][1] * Bw[1][c]) for c in range(3))
                    for rr in range(2))
        upd = (phi, gam)
        if len(self._cache) >= CACHE_LIMIT:
            self._cache.clear()
        self._cache[ck] = upd
        return upd

    # ------------------------------------------------------------------ stepping
    def step(self, i_in, h):
        """Advance over one communication step [t, t+h] with i_in [A] held.
        Returns a list of event texts (empty normally)."""
        self.i_in = i_in
        self._msgs = []
        self._tau = 0.0
        E0 = dict(self.E)
        n = max(1, int(math.ceil(h / self.h_sub - 1e-9)))
        hs = h / n
        for _ in range(n):
            self._advance(hs, 0)
        self.t += h
        self.steps += 1
        for k in ENERGY_TERMS:
            self.P[k] = (self.E[k] - E0[k]) / h
        self._observe()
        out = not (0.0 <= self.soc <= 1.0)
        if out and not self.soc_out:
            self._msgs.append(f"soc = {self.soc:.6g} left [0, 1] at t = {self.t:.6g} s: the OCV table"
                              " is extrapolated (check V_max and the BMS, or Q_nom)")
        self.soc_out = out
        return self._msgs

    def _advance(self, h, depth):
        """Advance the state over h, halving where the regime changes or the
        controller switches."""
        p = self.p
        v0, w0 = self.v, self.v1
        key = self.regime(v0)
        phi, gam = self._update(key, h)
        (f00, f01), (f10, f11) = phi
        g0, g1 = gam
        U = ocv.U_oc(self.soc)
        i_in, Vs = self.i_in, self.V_set
        v1 = f00 * v0 + f01 * w0 + g0[0] * U + g0[1] * i_in + g0[2] * Vs
        w1 = f10 * v0 + f11 * w0 + g1[0] * U + g1[1] * i_in + g1[2] * Vs
        r = self.rows(key)
        ib = r["i_b"]
        vm, wm = 0.5 * (v0 + v1), 0.5 * (w0 + w1)
        soc1 = self.soc + h * (ib[0] * vm + ib[1] * wm + ib[2] * U) / self.Q
        # switching conditions at the end of the piece
        vt = r["v_t"]
        U1 = ocv.U_oc(soc1)
        vt1 = vt[0] * v1 + vt[1] * w1 + vt[2] * U1
        aux1 = self.aux_on
        if self.G_aux_on > 0.0:
            aux1 = controller.aux_next(self.aux_on, vt1, p["V_lvd"], p["V_lvd_on"])
        if self.closed:
            vtc1 = vt1
        else:   # the terminal voltage with the path closed (and the aux switch as it will be)
            vc = self.rows((True, aux1, controller.DUMP_OFF))["v_t"]
            vtc1 = vc[0] * v1 + vc[1] * w1 + vc[2] * U1
        closed1 = controller.charge_path_next(self.closed, vt1, vtc1, p["V_max"], p["V_rec"])
        mode1 = controller.dump_mode(v1, not self.closed, Vs, p["R_slope"], p["R_dump"])
        changed = closed1 != self.closed or aux1 != self.aux_on or mode1 != key[2]
        if changed and depth < MAX_DEPTH:
            self._advance(0.5 * h, depth + 1)
            self._advance(0.5 * h, depth + 1)
            return
        self._account(h, r, vm, wm, U, i_in)
        self.v, self.v1, self.soc = v1, w1, soc1
        self._tau += h
        t_event = self.t + self._tau
        if aux1 != self.aux_on:
            self.aux_on = aux1
            self._msgs.append(f"auxiliary load {'reconnected' if aux1 else 'disconnected'} at t = "
                              f"{t_event:.6g} s, battery terminal voltage {vt1:.4g} V")
        if closed1 != self.closed:
            self.closed = closed1
            if not closed1:
                self.cutoffs += 1
                G = self.G_aux_on if self.aux_on else 0.0
                vt_open = (U1 + w1) / (1.0 + p["R_0"] * G)
                self.V_set = controller.setpoint(self.latch, vt_open, p["V_dump"])
                self._msgs.append(f"charge path opened at t = {t_event:.6g} s: battery terminal voltage"
                                  f" {vt1:.4g} V reached V_max = {p['V_max']:g} V (soc {soc1:.4g}); the dump"
                                  f" chopper takes over at {self.V_set:.4g} V")
            else:
                self._msgs.append(f"charge path closed at t = {t_event:.6g} s: terminal voltage"
                                  f" {vt1:.4g} V fell to V_rec = {p['V_rec']:g} V, and closed it is"
                                  f" {vtc1:.4g} V, below V_max = {p['V_max']:g} V")

    def _account(self, h, r, vm, wm, U, i_in):
        """Energy of one accepted piece, every power at the midpoint state."""
        p = self.p
        E = self.E
        z = (vm, wm, U)
        vt = _dot(r["v_t"], z)
        ic = _dot(r["i_c"], z)
        ib = _dot(r["i_b"], z)
        ia = _dot(r["i_aux"], z)
        g_d, k_d = r["i_dump"]
        idp = g_d * vm + k_d * self.V_set
        E["in"] += h * vm * i_in
        if r["g_s"] > 0.0:
            E["R_s"] += h * p["R_s"] * ic * ic
        E["R_0"] += h * p["R_0"] * ib * ib
        E["R_1"] += h * wm * wm / p["R_1"]
        E["batt"] += h * U * ib
        E["aux"] += h * vt * ia
        E["dump"] += h * vm * idp

    # ------------------------------------------------------------------ outputs
    def _observe(self):
        """Branch values at the end of the step (current regime)."""
        key = self.regime(self.v)
        r = self.rows(key)
        U = ocv.U_oc(self.soc)
        z = (self.v, self.v1, U)
        self.U = U
        self.v_t = _dot(r["v_t"], z)
        self.i_c = _dot(r["i_c"], z)
        self.i_b = _dot(r["i_b"], z)
        self.i_aux = _dot(r["i_aux"], z)
        g_d, k_d = r["i_dump"]
        self.i_dump = g_d * self.v + k_d * self.V_set
        self.dump_mode = key[2]

    def stored_energy(self):
        """Energy in C_bus and C_1 [J]."""
        p = self.p
        return 0.5 * p["C_bus"] * self.v ** 2 + 0.5 * p["C_1"] * self.v1 ** 2

    def loss_energy(self):
        """Resistive losses since start [J]: charge path, R_0, R_1."""
        return sum(self.E[k] for k in LOSS_TERMS)

    def balance_residual(self):
        """E_in - (E_batt + E_dump + E_aux + stored change + losses) [J]; round-off only."""
        E = self.E
        return E["in"] - (E["batt"] + E["dump"] + E["aux"] + self.loss_energy()
                          + self.stored_energy() - self.E_stored0)


def _dot(row, z):
    return row[0] * z[0] + row[1] * z[1] + row[2] * z[2]


def circuit_state_names():
    """``Circuit.STATE``, the attributes FMU get/set state saves (by the name the C
    mirror's tests read it)."""
    return Circuit.STATE

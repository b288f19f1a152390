"""An independent reference of BatteryCircuit, written from docs/battery.md ("Physics and
numerics", the parameter and OCV tables); it imports nothing of fmu_src.

    v_t = U_oc(soc) + v_1 + R_0 i_b            i_c = (v - v_t)/R_s (0 while the path is open)
    i_aux = v_t P_aux_nom / 12.8^2 (while on)  i_b = i_c - i_aux
    C_bus v' = i_in - i_c - i_dump             C_1 v_1' = i_b - v_1/R_1
    soc' = i_b / (3600 Q_nom)

U_oc: 4 cells of the docs' table, linear between its points, the end segments extended.
Charge controller: the path opens when v_t reaches V_max, closes when v_t has fallen to
V_rec and the terminal voltage of the same state with the path closed is below V_max.
Auxiliary load: off when v_t falls to V_lvd, on again when it reaches V_lvd_on. Dump
chopper (path open only): off below V_set, (v - V_set)/R_slope regulating, v/R_dump at
full duty (from V_sat = V_set R_dump/(R_dump - R_slope)); V_set is the terminal voltage
the moment the path opens (dump_latch 1) or V_dump (0).

Solved by scipy (LSODA, rtol 1e-12) between events located by terminal events: the
controller, the aux switch, the chopper's modes and the OCV table's corners.

Readings where the docs are silent (stated, not copied): the start is at rest (v_1 = 0,
no current in the charge path: v = v_t = U_oc/(1 + R_0 G_aux)); the controller and the
aux switch start from that v_t (closed below V_max, aux on above V_lvd); i_in is held
over each communication step.
"""

import numpy as np

from reference_events import march

#: docs/battery.md parameter table, by hand
DEFAULTS = {"C_bus": 0.1, "Q_nom": 5.0, "soc0": 0.5, "R_0": 0.02, "R_1": 0.01, "C_1": 2000.0, "R_s": 0.01,
            "V_max": 14.4, "V_rec": 13.4, "dump_latch": 1, "V_dump": 14.2, "R_slope": 0.03, "R_dump": 0.25,
            "P_aux_nom": 0.0, "V_lvd": 11.2, "V_lvd_on": 12.8, "h_int": 5e-4, "R_src": 0.108}
#: docs/battery.md OCV table: soc -> cell voltage [V]; pack of 4 cells
OCV = ((0.00, 2.50), (0.05, 2.95), (0.10, 3.10), (0.20, 3.20), (0.30, 3.24), (0.40, 3.26), (0.50, 3.27),
       (0.60, 3.28), (0.70, 3.30), (0.80, 3.32), (0.90, 3.34), (0.95, 3.36), (0.98, 3.40), (0.99, 3.45),
       (1.00, 3.60))
V_AUX = 12.8
RTOL, ATOL = 1e-12, 1e-15
#: the controller closes only once the closed-path terminal voltage is this far below
#: V_max [V]: it equals V_max at the instant the path opens, and an event located there
#: (brentq, 1e-15 s) may land either side of it
V_CLOSE_MARGIN = 1e-9


class ZenoError(RuntimeError):
    pass


def U_oc(soc):
    """Pack open-circuit voltage [V], linear in the table, the end segments extended."""
    s = [a for a, _ in OCV]
    k = min(max(np.searchsorted(s, soc, side="right") - 1, 0), len(OCV) - 2)
    (s0, u0), (s1, u1) = OCV[k], OCV[k + 1]
    return 4.0 * (u0 + (u1 - u0) * (soc - s0) / (s1 - s0))


def segment(soc):
    s = [a for a, _ in OCV]
    return min(max(int(np.searchsorted(s, soc, side="right")) - 1, 0), len(OCV) - 2)


class BatteryReference:
    def __init__(self, **over):
        p = dict(DEFAULTS)
        assert not set(over) - set(p), set(over) - set(p)
        p.update(over)
        self.p = p
        self.G_on = p["P_aux_nom"] / V_AUX ** 2
        self.Q = 3600.0 * p["Q_nom"]

    def closed_terminal_voltage(self, y, z):
        """v_t [V] the state y would have with the charge path closed (aux as in z)."""
        return self.branches(y, dict(z, closed=True, dump=0))[0]

    def branches(self, y, z):
        """(v_t, i_c, i_aux, i_b, i_dump) at state y = (v, v_1, soc) in discrete state z."""
        p = self.p
        v, v1, soc = y[0], y[1], y[2]
        g = 1.0 / p["R_s"] if z["closed"] else 0.0
        G = self.G_on if z["aux"] else 0.0
        U = U_oc(soc) if z["seg"] is None else self._U_seg(soc, z["seg"])
        vt = (U + v1 + p["R_0"] * g * v) / (1.0 + p["R_0"] * g + p["R_0"] * G)
        ic = g * (v - vt)
        ia = G * vt
        ib = ic - ia
        mode = z["dump"]
        idump = (v - z["V_set"]) / p["R_slope"] if mode == 1 else (v / p["R_dump"] if mode == 2 else 0.0)
        return vt, ic, ia, ib, idump

    @staticmethod
    def _U_seg(soc, k):
        (s0, u0), (s1, u1) = OCV[k], OCV[k + 1]
        return 4.0 * (u0 + (u1 - u0) * (soc - s0) / (s1 - s0))

    def V_sat(self, z):
        p = self.p
        return z["V_set"] * p["R_dump"] / (p["R_dump"] - p["R_slope"])

    def rhs(self, z, i_in):
        p = self.p

        def f(t, y):
            vt, ic, ia, ib, idump = self.branches(y, z)
            pb = (U_oc(y[2]) if z["seg"] is None else self._U_seg(y[2], z["seg"])) * ib
            return [(i_in - ic - idump) / p["C_bus"], (ib - y[1] / p["R_1"]) / p["C_1"], ib / self.Q,
                    y[0] * i_in, pb, y[0] * idump, vt * ia, p["R_s"] * ic * ic + p["R_0"] * ib * ib
                    + y[1] * y[1] / p["R_1"]]
        return f

    def events(self, z):
        """[(g, direction, what)] of a discrete state, each only in the direction that
        leaves it."""
        p = self.p
        ev = []

        def vt(t, y):
            return self.branches(y, z)[0]
        if z["closed"]:
            ev.append((lambda t, y: vt(t, y) - p["V_max"], 1, "open"))
        else:   # both conditions hold: v_t down to V_rec, the closed path below V_max
            ev.append((lambda t, y: max(vt(t, y) - p["V_rec"],
                                        self.closed_terminal_voltage(y, z) - (p["V_max"] - V_CLOSE_MARGIN)),
                       -1, "close"))
        if self.G_on > 0.0:
            if z["aux"]:
                ev.append((lambda t, y: vt(t, y) - p["V_lvd"], -1, "aux off"))
            else:
                ev.append((lambda t, y: vt(t, y) - p["V_lvd_on"], 1, "aux on"))
        if not z["closed"]:
            if z["dump"] == 0:
                ev.append((lambda t, y: y[0] - z["V_set"], 1, "dump 1"))
            elif z["dump"] == 1:
                ev.append((lambda t, y: y[0] - z["V_set"], -1, "dump 0"))
                ev.append((lambda t, y: y[0] - self.V_sat(z), 1, "dump 2"))
            else:
                ev.append((lambda t, y: y[0] - self.V_sat(z), -1, "dump 1"))
        k = z["seg"]
        if 0 < k:
            ev.append((lambda t, y: y[2] - OCV[k][0], -1, "seg down"))
        if k < len(OCV) - 2:
            ev.append((lambda t, y: y[2] - OCV[k + 1][0], 1, "seg up"))
        return ev

    def switch(self, z, what, y):
        p = self.p
        z = dict(z)
        if what == "open":
            z["closed"] = False
            vt = self.branches(y, z)[0]      # the terminal voltage the moment the path opens
            z["V_set"] = vt if int(p["dump_latch"]) == 1 else p["V_dump"]
            z["dump"] = self.dump_mode(y[0], z)
        elif what == "close":
            z["closed"] = True
            z["dump"] = 0
        elif what == "aux off":
            z["aux"] = False
        elif what == "aux on":
            z["aux"] = True
        elif what.startswith("dump"):
            z["dump"] = int(what[-1])
        elif what == "seg down":
            z["seg"] -= 1
        elif what == "seg up":
            z["seg"] += 1
        return z

    def check_consistent(self, y, z, t):
        """A switch of the charge path moves v_t at once (R_0 i_b); should it land beyond
        the other threshold, the controller would switch back at once, for ever (a Zeno
        chatter): refuse rather than pick an answer. The docs' law rules it out (it
        closes only where the closed path stays below V_max); this checks it."""
        p = self.p
        vt = self.branches(y, z)[0]
        reclose = (vt <= p["V_rec"] and self.closed_terminal_voltage(y, z) < p["V_max"] - V_CLOSE_MARGIN)
        if (z["closed"] and vt >= p["V_max"]) or (not z["closed"] and reclose):
            raise ZenoError(f"t = {t:.6g} s: the charge path {'closed' if z['closed'] else 'opened'} and moved"
                            f" v_t to {vt:.4g} V, beyond the other threshold: the controller chatters")

    def dump_mode(self, v, z):
        if z["closed"] or v <= z["V_set"]:
            return 0
        return 2 if v >= self.V_sat(z) else 1

    def start(self):
        p = self.p
        soc = p["soc0"]
        U = U_oc(soc)
        z = {"closed": True, "aux": self.G_on > 0.0, "seg": segment(soc), "V_set": p["V_dump"], "dump": 0}
        G = self.G_on if z["aux"] else 0.0
        vt = U / (1.0 + p["R_0"] * G)
        z["aux"] = self.G_on > 0.0 and vt > p["V_lvd"]
        vt = U / (1.0 + p["R_0"] * (self.G_on if z["aux"] else 0.0))
        z["closed"] = vt < p["V_max"]
        if not z["closed"]:
            z["V_set"] = vt if int(p["dump_latch"]) == 1 else p["V_dump"]
        return np.array([vt, 0.0, soc, 0.0, 0.0, 0.0, 0.0, 0.0]), z

    def _piece(self, y, z, t0, t1, i_in, outs, record):
        """Integrate [t0, t1] with i_in held, through every event."""
        for _ in range(1000):
            f = self.rhs(z, i_in)
            ev = self.events(z)
            y, t0, hit = march(f, ev, t0, y, t1, outs, lambda tk, yk, z=z: record(tk, yk, z), RTOL, ATOL)
            if hit is None:
                return y, z
            z = self.switch(z, ev[hit][2], y)
            self.check_consistent(y, z, t0)
            if t0 >= t1:
                return y, z
        raise RuntimeError("more than 1000 events in one step")

    def run(self, currents, h):
        """Per step outputs for i_in held at currents[k] over step k."""
        currents = np.asarray(currents, float)
        n = len(currents)
        y, z = self.start()
        p = self.p
        stored0 = 0.5 * p["C_bus"] * y[0] ** 2
        names = ("v_bus", "v_batt", "u_oc", "v_1", "soc", "i_batt", "i_dump", "i_aux", "v_set", "E_in", "E_batt",
                 "E_dump", "E_aux", "E_loss", "E_stored", "charge_open", "aux_on")
        out = {k: np.empty(n) for k in names}

        def record(t, yy, zz):
            k = int(round(t / h)) - 1
            vt, ic, ia, ib, idump = self.branches(yy, zz)
            vals = {"v_bus": yy[0], "v_batt": vt, "u_oc": U_oc(yy[2]), "v_1": yy[1], "soc": yy[2], "i_batt": ib,
                    "i_dump": idump, "i_aux": ia, "v_set": zz["V_set"], "E_in": yy[3], "E_batt": yy[4],
                    "E_dump": yy[5], "E_aux": yy[6], "E_loss": yy[7],
                    "E_stored": 0.5 * p["C_bus"] * yy[0] ** 2 + 0.5 * p["C_1"] * yy[1] ** 2 - stored0,
                    "charge_open": 0.0 if zz["closed"] else 1.0, "aux_on": 1.0 if zz["aux"] else 0.0}
            for key, val in vals.items():
                out[key][k] = val
        k = 0
        while k < n:
            k_end = k + 1
            while k_end < n and currents[k_end] == currents[k]:
                k_end += 1
            outs = [(q + 1) * h for q in range(k, k_end)]
            y, z = self._piece(y, z, k * h, k_end * h, currents[k], outs, record)
            if outs:   # the last point, reached exactly
                record(outs.pop(0), y, z)
            k = k_end
        return out

"""A fixed-step co-simulation master for the pair SpEhsa (load_mode 2) + BatteryCircuit.

Connections: SpEhsa.i_dc -> BatteryCircuit.i_in, BatteryCircuit.v_bus -> SpEhsa.v_bus;
the stroke x(t) is prescribed (x(t_k) and the chord slope as v, as in ``drive``). The
stepping is ``harness.cosim.System``'s.

Jacobi (default, ``order="jacobi"``): both FMUs step [t_k, t_k+1] on the values the
other had at t_k -- the plain explicit exchange a parallel host does. Gauss-Seidel
(``order="gauss-seidel"``): SpEhsa first, then BatteryCircuit with SpEhsa's i_dc at
t_k+1. BatteryCircuit is designed so that Jacobi at 1 ms is stable in every state
(h < R_i C_bus, see fmu_src/battery/coupling.py).
"""

import numpy as np

from harness import fmus
from harness.cosim import System
from harness.motion import chord_hold

ORDERS = ("jacobi", "gauss-seidel")


def run_pair(motion, t_end, h, spehsa_params, battery_params=None, s_outputs=("F_mean",),
             b_outputs=("v_batt", "soc"), order="jacobi", every=1, name="pair",
             spehsa_fmu=None, battery_fmu=None):
    """Co-simulate over [0, t_end] with communication step h (a ``harness.cosim.System``
    of the two FMUs, the stroke prescribed).

    ``motion(t)``: the stroke [m] at times t [s] (an array). ``spehsa_params`` must set
    load_mode 2. Records every ``every``-th step: "t", "x", "v" and the requested outputs
    of each FMU (plus "i_dc" and "v_bus" always). Also returns "messages": the
    (status, text) both FMUs logged, the battery's first. The FMU files default to
    ``fmus.path``'s.
    """
    if order not in ORDERS:
        raise ValueError(f"order = {order!r}: choose one of {ORDERS}")
    if int(spehsa_params.get("load_mode", 0)) != 2:
        raise ValueError("spehsa_params must set load_mode = 2 (bridge onto the DC bus)")
    t, x, v = chord_hold(motion, t_end, h)
    s_out = ["i_dc"] + [o for o in s_outputs if o != "i_dc"]
    b_out = ["v_bus"] + [o for o in b_outputs if o != "v_bus"]
    clash = set(s_out) & set(b_out)
    if clash:
        raise ValueError(f"outputs {sorted(clash)} requested from both FMUs")
    with System() as pair:
        # the battery first: its initial v_bus is the absorber's start value; the
        # absorber then starts quasi-static, with its bridge current at t = 0
        sb, ss = "battery", "spehsa"
        bat = pair.add(sb, battery_fmu or fmus.path(fmus.BATTERY), params=battery_params or {},
                       start_values={"i_in": 0.0},
                       instance_name=f"{name}_battery")
        ehsa = pair.add(ss, spehsa_fmu or fmus.path(fmus.SPEHSA), params=spehsa_params, instance_name=f"{name}_spehsa",
                        start_values={"x": float(x[0]), "v": float(v[0]), "v_bus": bat.get("v_bus")})
        pair.set_order([ss, sb])
        pair.connect(f"{ss}.i_dc", f"{sb}.i_in")
        pair.connect(f"{sb}.v_bus", f"{ss}.v_bus")
        try:
            out = pair.run(t_end, h, record=[f"{ss}.{o}" for o in s_out] + [f"{sb}.{o}" for o in b_out],
                           scheme=order, inputs={f"{ss}.x": x[:-1], f"{ss}.v": v}, every=every)
        finally:
            msgs = list(bat.messages) + list(ehsa.messages)
    m = len(out["t"])
    idx = np.arange(1, m + 1) * every
    res = {"t": t[idx], "x": x[idx], "v": v[idx - 1], "messages": msgs}
    for o in s_out:
        res[o] = out[f"{ss}.{o}"]
    for o in b_out:
        res[o] = out[f"{sb}.{o}"]
    return res

"""The BatteryCircuit parameter table: every value, its unit, its range and where it
comes from.

The paper (Section VI, Fig. 18) names the circuit -- bridge rectifier, capacitor,
battery -- and gives no value for any of it. Everything here is therefore assumed,
with the datasheet class it comes from and a plausible range; the chemistry is a
12.8 V LiFePO4 pack of four cells in series (``ocv.py``), the usual lithium
replacement of a 12 V motorcycle battery. Pack-level values (R_0, R_1, C_1, the
voltage limits) are four times the cell's where the cell has one.
"""

from ..params_table import Param, defaults

TABLE = [
    # --- DC link (Fig. 18: "a capacitor is then inserted to stabilize the input voltage") ---
    Param("C_bus", 0.1, "F", "DC-link capacitance across the rectifier output",
          "assumed: paper VI names the capacitor, no value; 25 V aluminium electrolytic bank"
          " (2 x 47 mF screw-terminal class) or a 1 F car-audio capacitor class; sized by the"
          " coupling condition h < R_src*C_bus (1 ms needs > 9.3 mF, 0.1 F gives x10.8)"
          "; range 0.01..2 F; bound: 1 mF, so that the bus time constant C_bus (R_s + R_0) keeps the substep above 1e-7 s", 0.001, 100.0),
    # --- battery: LiFePO4 4S, Thevenin model with one RC pair ---
    Param("Q_nom", 5.0, "A.h", "battery capacity",
          "assumed: 12.8 V LiFePO4 motorcycle starter battery class (4..8 A.h, sold as"
          " 'PbEq 12..24 A.h'); range 1..20 A.h; the long fig19 run scales it (stated there); bound: 0.1 mA.h (0.36 C), the smallest capacity the soc update resolves",
          0.0001, 1.0e4),
    Param("soc0", 0.5, "1", "initial state of charge",
          "assumed: mid charge, an initial condition (range 0..1); fig19 sets the paper's points 1-3", 0.0, 1.0),
    Param("R_0", 0.020, "Ohm", "battery series (ohmic) resistance, pack",
          "assumed: LiFePO4 cells of the 2.5..5 A.h class have 4..8 mOhm (1 kHz AC, datasheet)"
          ", x4 cells plus straps; range 0.01..0.06 Ohm; taken independent of soc", 0.0, 10.0),
    Param("R_1", 0.010, "Ohm", "battery polarisation resistance of the RC pair, pack",
          "assumed: first-order Thevenin fits of LiFePO4 cells give R_1 about 0.5 R_0;"
          " range 0.003..0.03 Ohm; bound: 0.1 mOhm, so that the RC pair has a time constant", 0.0001, 10.0),
    Param("C_1", 2000.0, "F", "battery polarisation capacitance of the RC pair, pack",
          "assumed: tau_1 = R_1*C_1 = 20 s, inside the 10..60 s of LiFePO4 Thevenin fits"
          "; range 300..6000 F; bound: 1 F, so that the RC pair's time constant is not a substep of nanoseconds", 1.0, 1.0e7),
    # --- charge path, controller (BMS) ---
    Param("R_s", 0.010, "Ohm", "charge path resistance: wiring, fuse and the BMS charge switch",
          "assumed: two 2..4 mOhm MOSFETs back to back plus 0.5 m of 4 mm2 cable; range 0.005..0.03; bound: 0.1 mOhm, no charge path has less",
          0.0001, 10.0),
    Param("V_max", 14.4, "V", "charge controller cut-off: the charge path opens at this terminal voltage",
          "assumed: LiFePO4 charge termination 3.60 V/cell x 4 (datasheet class 3.60..3.65 V/cell,"
          " the BMS hard limit 3.65 V = 14.6 V); range 14.2..14.6 V", 0.0, 100.0, lo_open=True),
    Param("V_rec", 13.4, "V", "the charge path closes again when the terminal voltage falls to this",
          "assumed: 3.35 V/cell x 4, below the rest voltage of a full cell (about 3.40 V) so"
          " that a full battery is not topped up again and again; range 13.0..13.8 V",
          0.0, 100.0, lo_open=True),
    # --- dump path (chopper onto a dump resistor) ---
    Param("dump_latch", 1, "1",
          "dump chopper setpoint: 1 the battery terminal voltage sampled at the cut-off, 0 the fixed V_dump",
          "design: 1 makes the chopper continue the full battery's characteristic, so the"
          " damping does not step at the cut-off (the aim of the energy-management design, docs/battery.md)", 0, 1, kind="integer",
          items=(("fixed", "the fixed setpoint V_dump"),
                 ("latched", "the battery terminal voltage sampled at the cut-off"))),
    Param("V_dump", 14.2, "V", "fixed dump setpoint (dump_latch 0): the chopper conducts above it",
          "assumed: the battery's internal voltage at cut-off (V_max less the ohmic drop at the"
          " pulse current); range 13.6..14.6 V", 0.0, 100.0, lo_open=True),
    Param("R_slope", 0.030, "Ohm", "slope resistance of the dump regulator: i_dump = (v_bus - V_set)/R_slope",
          "assumed: equal to R_0 + R_s, so that the dump presents the full battery's"
          " characteristic (the chopper's duty law); range 0.01..0.3 Ohm; bound: 1 mOhm, so that the chopper's law is not a step", 0.001, 100.0),
    Param("R_dump", 0.25, "Ohm", "dump resistor: the chopper fully on draws v_bus/R_dump",
          "assumed: aluminium-housed wirewound braking resistor 100 W class; must take the"
          " rectifier's peak (about 30 A at 15 V) at full duty; range 0.1..0.5 Ohm; bound: 1 mOhm, as R_slope",
          0.001, 1.0e3),
    # --- auxiliary load on the battery terminals (optional) ---
    Param("P_aux_nom", 0.0, "W", "auxiliary load on the battery terminals, power at 12.8 V (0: none)",
          "assumed: off by default (the paper has none); a resistive load, e.g. 20 W of lamps"
          "; range 0..200 W", 0.0, 1.0e4),
    Param("V_lvd", 11.2, "V", "low-voltage disconnect of the auxiliary load",
          "assumed: 2.8 V/cell x 4 (LiFePO4 discharge cut-off class 2.5..2.8 V/cell); range 10.0..11.2 V",
          0.0, 100.0, lo_open=True),
    Param("V_lvd_on", 12.8, "V", "the auxiliary load reconnects above this terminal voltage",
          "assumed: 3.2 V/cell x 4 (nominal voltage, about 20 % charged); range 12.0..13.2 V", 0.0, 100.0, lo_open=True),
    # --- numerics, coupling ---
    Param("h_int", 5.0e-4, "s", "largest internal substep (implicit midpoint rule)",
          "numerics: the rule is A-stable and closes the energy balance exactly at any step;"
          " the substep is further limited to the fastest bus time constant; bound: 1 us, at most 1e5 substeps per step then allow 0.1 s steps", 1e-06, 1.0),
    Param("R_src", 0.108, "Ohm", "smallest source resistance expected at i_in (the generator's R_i)",
          "paper V: R_i = 0.108 Ohm; only sets the coupling warning (h > R_src*C_bus/2); bound: 1 mOhm, only sets a warning",
          0.001, 1.0e3),
]

BY_NAME = {p.name: p for p in TABLE}
DEFAULTS = defaults(TABLE)

#: nominal voltage at which P_aux_nom is stated [V] (4 x 3.2 V)
V_AUX_NOM = 12.8


def cross_check(p):
    """Checks between parameters beyond each range; list of one-line reasons."""
    problems = []
    if not p["V_rec"] < p["V_max"]:
        problems.append(f"V_rec = {p['V_rec']!r} V must be below V_max = {p['V_max']!r} V"
                        " (the charge controller needs hysteresis)")
    if not p["V_lvd"] < p["V_lvd_on"]:
        problems.append(f"V_lvd = {p['V_lvd']!r} V must be below V_lvd_on = {p['V_lvd_on']!r} V"
                        " (the low-voltage disconnect needs hysteresis)")
    if not p["R_slope"] < p["R_dump"]:
        problems.append(f"R_slope = {p['R_slope']!r} Ohm must be below R_dump = {p['R_dump']!r} Ohm"
                        " (the chopper's law must reach full duty)")
    return problems

"""The SP-EHSA parameter table: every value, its unit, its range and where it comes from.

Defaults are the motorcycle configuration of Section V of the paper. The prototype
of Sections III-IV differs only in its generator and load: ``PROTOTYPE`` holds those
overrides. Stroke-side quantities (x, v, F, belt, backlash) are in stroke metres; the
drivetrain maps them to the generator shaft with G = k_ec*k_mul/r_pp.
"""

from ..params_table import Param, defaults

INF = float("inf")

TABLE = [
    # --- transmission (Section III, eq. (4)-(6)) ---
    Param("r_pp", 0.020, "m", "radius of the power (generating) pulley",
          "paper III: r_pp = 20 mm; bound: a pulley below 1 mm carries no belt (and G = k_ec k_mul / r_pp"
          " stays below 1e8 rad/m)", 1.0e-3, 1.0),
    Param("r_pl", 0.020, "m", "radius of the idler pulley (freewheel)",
          "assumed: equal to r_pp, the two 5M pulleys of Fig. 6 look alike; range 10-30 mm; only scales J_pl;"
          " bound: as r_pp", 1.0e-3, 1.0),
    Param("k_ec", 1.0, "1", "bevel-gear ratio (output/input speed)",
          "paper III: two identical bevel gears, 1:1; bounds: below 1:10 the generator is decoupled;"
          " above 10:1 the electromechanical mode is so stiff that the per-step energy books fail", 0.1, 10.0),
    Param("k_mul", 13.5, "1", "planetary multiplier ratio (generator/bevel speed)",
          "paper III: 2-stage planetary 1:13.5; bounds: below 1:10 the generator is decoupled;"
          " above 1:100 the electromechanical mode is so stiff that the per-step energy books fail", 0.1, 100.0),
    Param("eta_pp", 0.98, "1", "efficiency of belt and power pulley",
          "paper III: 5M timing belt 98 % (datasheet); bound: a stage below 50 % is self-locking, which the"
          " model does not represent (and 1/eta^3 would make the reflected mass and friction unbounded)", 0.5, 1.0),
    Param("eta_ec", 0.95, "1", "efficiency of the bevel gears",
          "paper III: bevel gears 95 % (datasheet); bound: a stage below 50 % is self-locking, which the"
          " model does not represent (and 1/eta^3 would make the reflected mass and friction unbounded)", 0.5, 1.0),
    Param("eta_mul", 0.87, "1", "efficiency of the planetary multiplier",
          "paper III: 2-stage planetary 87 % (datasheet); bound: a stage below 50 % is self-locking, which the"
          " model does not represent (and 1/eta^3 would make the reflected mass and friction unbounded)", 0.5, 1.0),
    # --- inertias: the paper names them (eq. (4)) but gives no value ---
    Param("J_pl", 6.0e-6, "kg.m2", "inertia of the idler pulley and its shaft",
          "assumed: aluminium 5M pulley, 25 teeth, 15 mm wide (about 30 g), 1/2 m r^2; range 2e-6..2e-5",
          0.0, 1.0),
    Param("J_pp", 8.0e-6, "kg.m2", "inertia of the power pulley and its shaft",
          "assumed: as J_pl plus the bevel-pinion shaft; range 3e-6..3e-5", 0.0, 1.0),
    Param("J_ec", 3.0e-6, "kg.m2", "inertia of the bevel-gear pair, at the bevel output shaft",
          "assumed: two steel bevel gears module 1, z = 20 (about 25 g each); range 1e-6..1e-5",
          0.0, 1.0),
    Param("J_mul", 1.5e-6, "kg.m2", "inertia of the planetary gearbox, at its fast (generator) side",
          "assumed: 2-stage 42 mm planetary gearhead datasheet class (0.9..2 gcm^2 x 10)"
          "; range 5e-7..5e-6", 0.0, 1.0),
    Param("J_gen", 2.0e-5, "kg.m2", "rotor inertia of the generator",
          "assumed: 40-50 mm DC machine with K = 0.098 V.s/rad and 0.108 ohm (datasheet class"
          " 1e-5..1.5e-4); dominates m_eq (12.1 kg at 2e-5, eq. (4)); bound: a rotor of at least a gram"
          " (1e-7 kg.m2): the drivetrain needs a mass, at 0 the rim speed has no dynamics", 1.0e-7, 1.0),
    # --- generator (Section V) ---
    Param("K_gen", 0.098, "V.s/rad", "generator voltage constant (emf per shaft speed)",
          "paper V: 0.098 V/(rad/s); bound: 1 V.s/rad, a machine ten times the paper's (beyond it the"
          " electromechanical mode is so stiff that the per-step energy books fail)", 0.0, 1.0, lo_open=True),
    Param("K_i", 0.098, "N.m/A", "generator torque constant",
          "assumed: equal to K_gen, as for any ideal DC machine in SI units; bound: as K_gen", 0.0, 1.0,
          lo_open=True),
    Param("R_i", 0.108, "Ohm", "generator internal (armature) resistance",
          "paper V: 0.108 ohm; bound: 10 mOhm, below it a shorted generator rings (an underdamped"
          " electromechanical mode) faster than the per-step energy books resolve", 1.0e-2, 1.0e4),
    Param("L_i", 5.0e-5, "H", "generator internal inductance",
          "assumed: low-resistance 40-50 mm DC machine class 20..200 uH; L_i/(R_i+R) is tens of"
          " microseconds, so it changes nothing below 1 kHz; bound: 10 uH, so that the electrical pole"
          " (R_i + R)/L_i stays within what the exact per-step update resolves (energy audit to 1e9 Ohm)",
          1.0e-5, 1.0),
    # --- load ---
    Param("R_comp", 6.80, "Ohm", "load resistance while compressing (load_mode 0)",
          "paper V: R_c = 6.80 ohm in compression", 0.0, 1.0e9, lo_open=True),
    Param("R_ext", 3.01, "Ohm", "load resistance while extending (load_mode 0)",
          "paper V: R_c = 3.01 ohm in extension", 0.0, 1.0e9, lo_open=True),
    Param("V_f", 0.7, "V", "forward drop of one bridge diode (load_mode 2)",
          "assumed: silicon rectifier diode, 0.3 (Schottky) .. 1.0 V", 0.0, 10.0),
    # --- friction (Section IV) ---
    Param("T_cu", 0.0327, "N.m", "Coulomb friction torque, lumped on the generator shaft",
          "paper IV: SQP fit 0.0327 N.m; the shaft is assumed (generator shaft: T_cu G / eta = 27 N"
          " at the stroke while driven, on the pulley shaft it would be only 1.6 N)", 0.0, 100.0),
    Param("f_vi", 0.0, "N.m.s/rad", "viscous friction coefficient on the generator shaft",
          "paper IV: fitted, found without influence and dropped; bound: 0.01 (1e5 N.s/m at the stroke),"
          " beyond it the friction pole is too stiff for the per-step energy books", 0.0, 0.01),
    Param("omega_eps", 0.5, "rad/s", "generator speed below which friction is regularised (linear)",
          "assumed numerics: 0.5 rad/s = 0.74 mm/s at the stroke, well below any test speed; bound: 1e-3"
          " rad/s, below it the regularised friction slope T_cu/omega_eps is too stiff to step", 1.0e-3, 1.0e3),
    # --- belt, backlash, end stops ---
    Param("k_c", 2.0e6, "N/m", "belt stiffness between clamp block and pulley rim (both spans)",
          "assumed: 5M polyurethane steel-cord belt, 15 mm wide, spans about 0.1 m (specific"
          " stiffness class 1e5 N per 10 mm width); range 5e5..5e6; bound: a belt below 1 kN/m drives"
          " nothing", 1.0e3, 1.0e10),
    Param("c_c", 500.0, "N.s/m", "belt and tensioner damping in the same path",
          "assumed: damping ratio about 0.05 of the belt mode (m_eq 12.1 kg, k_c); range 100..2000;"
          " bound: 2e5 N.s/m (a rigid belt); the belt's damping pole stiffens the per-step energy books"
          " (audit 0.4 % at 1e5, 3..14 % at 1e6)", 0.0, 2.0e5),
    Param("backlash", 0.0, "m", "total free play of the drivetrain, as stroke displacement",
          "paper IV names it but does not model it; 0 by default (the bench scenarios fig9/fig12 set it)", 0.0, 0.01,
          display_unit="mm"),
    Param("stroke", 0.040, "m", "usable stroke between the end stops",
          "paper III: 40 mm; bound: at least 1 mm", 1.0e-3, 1.0, display_unit="mm"),
    Param("k_stop", 5.0e5, "N/m", "end-stop (bump rubber) stiffness",
          "assumed: stiff polyurethane bump stop, 2e5..2e6 N/m", 0.0, 1.0e9),
    Param("c_stop", 2.0e3, "N.s/m", "end-stop damping (only while in contact)",
          "assumed: 1e3..5e3 N.s/m", 0.0, 1.0e7),
    # --- modes ---
    Param("load_mode", 0, "1", "0: R_comp/R_ext by direction, 1: R_load input, 2: bridge onto v_bus",
          "paper V (0), II.B (1), VI (2)", 0, 2, kind="integer",
          items=(("resistors", "R_comp while compressing, R_ext while extending (paper V)"),
                 ("R_load", "the resistance of the R_load input (the bench, paper II.B)"),
                 ("bridge", "a full diode bridge onto the DC bus at v_bus (paper VI)"))),
    Param("efficiency_model", 1, "1",
          "0: divide by eta always (paper eq. (4)-(6)); 1: eta by direction of power flow",
          "1 is a real gear train: it never creates energy when the rotor back-drives the belt", 0, 1,
          kind="integer",
          items=(("paper", "divide by eta always, paper eq. (4)-(6) (creates energy when back-driven)"),
                 ("power_flow", "eta by direction of power flow (a real gear train)"))),
    Param("output_mode", 1, "1",
          "F output: 0 end-of-step value, 1 mean over the step, 2 mean extrapolated one step",
          "1 for Gauss-Seidel hosts, 2 for Jacobi hosts (FMPy simulate_ssp, libcosim)", 0, 2,
          kind="integer",
          items=(("end", "F is the force at the end of the step"),
                 ("mean", "F is the mean force over the step (Gauss-Seidel hosts)"),
                 ("extrapolated", "F is the mean extrapolated one step, 2 F_k - F_(k-1) (Jacobi hosts)"))),
    Param("h_max", 1.0e-3, "s", "largest internal substep",
          "numerics: the exact per-regime update is accurate at any step; this bounds regime lag;"
          " the absorber takes 2 / omega_b instead where a ringing belt mode omega_b = sqrt(k_c / M)"
          " needs a shorter one (absorber.BELT_RESOLVE); bound: 1 us, 1e6 substeps per simulated"
          " second (a step may take at most 1e5 substeps)",
          1.0e-6, 1.0),
    Param("h_warn", 2.0e-3, "s", "communication steps longer than this are warned about once; longer than"
          " 10 h_warn are refused",
          "numerics: coupling through the belt was validated to 2 ms (Gauss-Seidel); the inputs are held over a"
          " step, so 10 h_warn (20 ms) is the longest step taken: raise h_warn only for inputs constant over"
          " the step", 0.0, 10.0,
          lo_open=True),
]

BY_NAME = {p.name: p for p in TABLE}
DEFAULTS = defaults(TABLE)

#: The prototype of Sections III-IV: a small DC generator on a resistive load. The
#: paper gives no constants for it; these are a 30 mm 60 W class machine and are the
#: starting point of the calibration against Fig. 13 (harness/calibration.py).
PROTOTYPE = {
    "K_gen": 0.0259, "K_i": 0.0259, "R_i": 0.611, "L_i": 1.19e-4, "J_gen": 3.35e-6,
    "J_mul": 1.0e-6, "load_mode": 1,
}
PROTOTYPE_SOURCE = ("assumed: 30 mm, 60 W graphite-brush DC motor datasheet class (K 0.0259 N.m/A,"
                    " 0.611 ohm, 0.119 mH, 33.5 gcm^2); to be calibrated to Fig. 13")

PARAMETER_SETS = {"motorcycle": {}, "prototype": PROTOTYPE}


def parameter_set(name):
    """The full parameter mapping of a named set ("motorcycle" or "prototype")."""
    if name not in PARAMETER_SETS:
        raise KeyError(f"unknown parameter set {name!r}; choose one of {sorted(PARAMETER_SETS)}")
    values = dict(DEFAULTS)
    values.update(PARAMETER_SETS[name])
    return values


def cross_check(p):
    """Checks between parameters beyond each range; list of one-line reasons."""
    problems = []
    if p["K_i"] < p["K_gen"]:
        problems.append(f"K_i = {p['K_i']!r} N.m/A is below K_gen = {p['K_gen']!r} V.s/rad:"
                        " the machine would create energy")
    return problems

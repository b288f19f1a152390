"""The Motorcycle4Dof parameter table: every value, its unit, its range and where it comes from.

The paper (Section V) says only that the vehicle is "a lightweight electrically powered
vehicle" simulated as "a flat 4 DOF model" whose rear shock absorber is replaced by the
SP-EHSA (40 mm stroke, Section III). Every number below is therefore assumed for that
class: a light electric motorcycle (L3e-A1, 125 cc-equivalent, curb mass about
100-130 kg) with one 75 kg rider. Typical values come from G. Cossalter, "Motorcycle
Dynamics" (2nd ed., 2006; masses, inertias, tyre radial stiffness, suspension rates),
T. Foale, "Motorcycle Handling and Chassis Design" (2nd ed., 2006; geometry, spring
rates, sag, leverage ratios) and motorcycle-tyre radial-stiffness datasheet classes.

The rear spring and leverage are chosen so that the SP-EHSA's own damping (paper
eq. (5) with the Section V generator and loads: 782 N.s/m compression, 1733 N.s/m
extension at the shock) is a sensible damping ratio at the rear wheel: with
leverage_ratio 1.4 and k_rear 27 kN/m the rear wheel rate is 13.8 kN/m, the rear
suspension frequency 2.0 Hz and the damping ratio 0.18 in compression, 0.39 in
extension (docs/motorcycle.md). Sign conventions: z up, pitch positive nose down
(ISO 8855), strokes and tyre deflections positive in compression.
"""

import math

from ..params_table import Param, defaults

INF = float("inf")
DEG = math.pi / 180.0

_CLASS = "light electric motorcycle (L3e-A1 class) with a 75 kg rider"

TABLE = [
    # --- masses and geometry ---
    Param("m_body", 165.0, "kg", "sprung mass: frame, battery, motor electronics and rider",
          f"assumed: {_CLASS}; curb 120 kg less 30 kg unsprung plus 75 kg rider (EU reference"
          " driver mass); Cossalter, mass data; range 100-300; bound: 10 kg, the sprung mass must carry the accelerations (at 0 they are unbounded)", 10.0, 1000.0),
    Param("J_body", 30.0, "kg.m2", "pitch moment of inertia of the sprung mass about its centre of gravity",
          f"assumed: {_CLASS}; radius of gyration 0.43 m, Cossalter's motorcycle+rider data"
          " 0.35-0.45 m; range 10-60; bound: 0.1 kg.m2, as m_body for the pitch", 0.1, 1000.0),
    Param("m_wheel_front", 11.0, "kg", "front unsprung mass: wheel, tyre, brake, lower fork legs",
          f"assumed: {_CLASS}; 17 in. spoked or cast wheel with disc brake (Cossalter, Foale: 8-15 kg);"
          " range 5-25; bound: 0.5 kg, as m_body for the wheel hop", 0.5, 100.0),
    Param("m_wheel_rear", 19.0, "kg", "rear unsprung mass: wheel, tyre, hub motor, brake, share of swing arm",
          f"assumed: {_CLASS} with a rear hub motor (about 8 kg) on a 12-15 kg wheel set;"
          " range 10-35; bound: 0.5 kg, as m_body for the wheel hop", 0.5, 100.0),
    Param("wheelbase", 1.30, "m", "distance between the wheel axles",
          "assumed: light motorcycles 1.25-1.40 m (Foale, Cossalter: geometry data); must match the road FMU",
          0.5, 3.0),
    Param("cg_from_rear", 0.60, "m", "horizontal distance from the rear axle to the sprung centre of gravity",
          "assumed: 46 % of the sprung weight on the front, motorcycles with rider carry 45-50 %"
          " on the front (Cossalter: weight distribution); range 0.45-0.75 m at 1.30 m wheelbase", 0.0, 3.0,
          lo_open=True),
    Param("g", 9.80665, "m/s2", "gravitational acceleration",
          "standard gravity (ISO 80000-3)", 0.0, 100.0, lo_open=True),
    # --- tyres ---
    Param("k_tyre_front", 1.40e5, "N/m", "radial (vertical) stiffness of the front tyre",
          "assumed: 90/90-17 .. 110/70-17 front tyre at 2.0-2.25 bar, radial stiffness class"
          " 1.2e5-1.8e5 N/m (Cossalter: tyre radial stiffness; tyre datasheets); bound: 1 kN/m, a tyre softer carries no motorcycle", 1000.0, 1.0e8),
    Param("k_tyre_rear", 1.60e5, "N/m", "radial (vertical) stiffness of the rear tyre",
          "assumed: 110/80-17 .. 130/70-17 rear tyre at 2.25-2.5 bar, radial stiffness class"
          " 1.3e5-2.2e5 N/m (Cossalter: tyre radial stiffness; tyre datasheets); bound: 1 kN/m, a tyre softer carries no motorcycle", 1000.0, 1.0e8),
    Param("c_tyre_front", 100.0, "N.s/m", "radial damping of the front tyre (0: undamped spring)",
          "assumed: carcass hysteresis, damping ratio about 0.04 of the front wheel-hop mode;"
          " range 0-500", 0.0, 1.0e6),
    Param("c_tyre_rear", 100.0, "N.s/m", "radial damping of the rear tyre (0: undamped spring)",
          "assumed: carcass hysteresis, damping ratio about 0.03 of the rear wheel-hop mode;"
          " range 0-500", 0.0, 1.0e6),
    # --- front fork ---
    Param("fork_angle", 25.0 * DEG, "rad", "inclination of the fork from the vertical (caster angle, 25 deg)",
          "assumed: light motorcycles 24-27 deg (Foale, Cossalter: geometry data)", 0.0, 1.2, hi_open=False),
    Param("k_fork", 1.0e4, "N/m", "fork spring rate along the fork axis, both legs together",
          "assumed: 2 x 5 N/mm coil springs, light-motorcycle class 4-7 N/mm per leg (Foale: suspension setup);"
          " wheel rate k_fork / cos^2(fork_angle) = 12.2 kN/m, front suspension 2.0 Hz; bound: 100 N/m, so that the static equilibrium exists within the travel",
          100.0, 1.0e7),
    Param("c_fork_comp", 350.0, "N.s/m", "fork damping along its axis while compressing",
          "assumed: damping ratio 0.22 of the front suspension (road-motorcycle setup 0.15-0.3,"
          " Foale: suspension setup)", 0.0, 1.0e6),
    Param("c_fork_ext", 750.0, "N.s/m", "fork damping along its axis while extending (rebound)",
          "assumed: damping ratio 0.47, about twice compression (Foale: rebound 1.5-3 x"
          " compression)", 0.0, 1.0e6),
    Param("fork_travel", 0.110, "m", "usable fork travel along its axis",
          "assumed: light motorcycles 100-130 mm (Foale: suspension setup)", 0.0, 1.0, lo_open=True,
          display_unit="mm"),
    Param("sag_front", 0.033, "m", "static fork compression with rider (the static position)",
          "assumed: 30 % of fork_travel, the usual road setup 25-35 % (Foale: suspension setup);"
          " the spring preload follows from it", 0.0, 1.0, lo_open=True, display_unit="mm"),
    Param("k_stop_front", 3.0e5, "N/m", "fork top-out and bottoming stop stiffness along the axis",
          "assumed: elastomer / hydraulic stop, 1e5-1e6 N/m", 0.0, 1.0e9),
    Param("c_stop_front", 1.5e3, "N.s/m", "fork stop damping (only while in contact)",
          "assumed: 5e2-5e3 N.s/m", 0.0, 1.0e7),
    # --- rear suspension ---
    Param("leverage_ratio", 1.4, "1", "rear wheel travel per unit shock stroke (constant motion ratio)",
          "assumed: chosen so that the SP-EHSA damping (paper eq. (5), Section V: 782/1733 N.s/m)"
          " gives damping ratio 0.18/0.39 at the wheel; rear wheel travel 56 mm with the 40 mm"
          " stroke; direct monoshock class 1.3-1.6 (Foale: rear suspension); bound: 0.1, below it the wheel hardly moves the shock", 0.1, 10.0),
    Param("k_rear", 2.7e4, "N/m", "rear spring rate at the shock",
          "assumed: 27 N/mm; wheel rate k_rear / leverage_ratio^2 = 13.8 kN/m, rear suspension"
          " 2.0 Hz (road motorcycles 1.5-2.5 Hz, Cossalter: in-plane dynamics; Foale: rear suspension); bound: 100 N/m, as k_fork", 100.0, 1.0e8),
    Param("stroke_rear", 0.040, "m", "usable shock stroke between the end stops",
          "paper III: 40 mm (the SP-EHSA stroke)", 0.0, 1.0, lo_open=True, display_unit="mm"),
    Param("sag_rear", 0.040 / 3.0, "m", "static shock compression with rider (the static position)",
          "assumed: 1/3 of the stroke (road setup 25-35 %, Foale: rear suspension); the spring preload"
          " follows from it", 0.0, 1.0, lo_open=True, display_unit="mm"),
    Param("rear_damper", 0, "1", "rear damper: 0 the F_shock input (SP-EHSA), 1 the internal oil damper",
          "paper V: EHSA; paper V Fig. 17: oil damper for comparison", 0, 1, kind="integer",
          items=(("input", "the F_shock input (SP-EHSA)"), ("oil", "the internal oil damper"))),
    Param("c_oil_comp", 782.0, "N.s/m", "internal oil damper at the shock while compressing (rear_damper 1)",
          "assumed: the paper chose the generator to give the damping the motorcycle needs"
          " (Section V), so the oil damper it replaces has the SP-EHSA's eq. (5) value (782 N.s/m)",
          0.0, 1.0e7),
    Param("c_oil_ext", 1733.0, "N.s/m", "internal oil damper at the shock while extending (rear_damper 1)",
          "assumed: as c_oil_comp, the SP-EHSA's eq. (5) extension value (1733 N.s/m)", 0.0, 1.0e7),
    Param("rear_stops", 0, "1",
          "rear end stops: 0 internal only with the oil damper (SpEhsa's F includes its own), 1 always, 2 never",
          "modelling choice: the stops belong to the shock unit", 0, 2, kind="integer",
          items=(("with_oil", "internal stops only with the oil damper (SpEhsa's F includes its own)"),
                 ("always", "internal stops always"), ("never", "no internal stops"))),
    Param("k_stop_rear", 5.0e5, "N/m", "rear end-stop stiffness at the shock (internal stops)",
          "assumed: as SpEhsa k_stop, stiff polyurethane bump stop 2e5-2e6 N/m", 0.0, 1.0e9),
    Param("c_stop_rear", 2.0e3, "N.s/m", "rear end-stop damping at the shock (internal stops)",
          "assumed: as SpEhsa c_stop, 1e3-5e3 N.s/m", 0.0, 1.0e7),
    # --- numerics ---
    Param("h_max", 2.0e-3, "s", "largest internal piece of a communication step",
          "numerics: the per-regime update is exact; this bounds how long a regime change"
          " (contact, stop, damper direction) can go unseen; the model takes 0.5 / lambda_max instead where"
          " its fastest mode lambda_max needs a shorter piece for the energy books (model.RESOLVE; stiff or"
          " strongly damped tyres and suspensions, a stop in contact); bound: 1 us, a step may take at most"
          " 1e5 of them", 1e-06, 1.0),
    Param("max_depth", 12, "1", "halvings that locate a contact or stop change (to h / 2**max_depth)",
          "numerics: 12 locates them to 0.24 us at 1 ms steps (stroke error 4e-8 m over a bump"
          " against a converged reference; 8 gives 2e-6 m)", 0, 30, kind="integer"),
    Param("max_depth_dir", 4, "1", "halvings that locate a damper's change of direction",
          "numerics: the damper force is continuous there (c v with v = 0), so h/16 changes the"
          " impulse by about (c_ext - c_comp) a (h/16)^2 / 2, < 1e-5 N.s at 1 ms", 0, 20, kind="integer"),
    Param("v_eps", 1.0e-6, "m/s", "stroke speed band in which a damper keeps its direction",
          "numerics: hysteresis against chatter at rest; changes the damper force by < c*v_eps",
          0.0, 1.0),
]

BY_NAME = {p.name: p for p in TABLE}
DEFAULTS = defaults(TABLE)

"""BatteryCircuit: the DC link, battery, charge controller and dump path behind the
SP-EHSA bridge rectifier (paper Section VI, Fig. 18), as an FMI 2.0 co-simulation slave.

Thin layer: declares the variables and calls ``battery.circuit``. Couple it to SpEhsa
in load_mode 2: SpEhsa.i_dc -> i_in, v_bus -> SpEhsa.v_bus. Currents into the battery
are positive (charging). Outputs named v_*, i_* are end-of-step values, P_* are means
over the last step, E_* are integrals since the start.
"""

import math

from pythonfmu.default_experiment import DefaultExperiment

from fmu_src.battery import coupling
from fmu_src.battery.circuit import Circuit
from fmu_src.battery.controller import DUMP_FULL, DUMP_OFF, DUMP_REGULATING
from fmu_src.battery.params import TABLE, cross_check
from fmu_src.fmi import state as fmu_state
from fmu_src.fmi.envelope import Bound
from fmu_src.fmi.getters import of_parameters, of_physics, physics_attr, physics_entry
from fmu_src.fmi.slave import PhysicsSlave, Var
from fmu_src.params_table import out_of_range, range_text

#: the fmu_src packages this FMU ships besides the shared ones (params_table, fmi), its
#: own physics package first: harness/build.py reads it, so the build has no list of its own
PACKAGES = ("battery",)

#: largest i_in [A] accepted: the bridge behind a 12 V generator delivers tens of
#: amperes (30 A peak on the bump); a kiloampere is a diverging coupling
I_IN_MAX = 1.0e3
#: largest dump setpoint V_set [V] a state may hold: a terminal voltage sampled at a
#: cut-off (within the v_batt envelope) or V_dump (its range ends at the same 100 V)
V_SET_MAX = 100.0


VARIABLES = (
    Var("i_in", "input", "A", "current delivered by the bridge rectifier into the DC link (SpEhsa.i_dc), >= 0",
        0.0, lo=0.0, hi=I_IN_MAX, reason="a bridge cannot draw current from the DC link; a kiloampere is a"
                                         " diverging coupling"),
    Var("v_bus", "output", "V", "DC-link (capacitor) voltage, end of step (SpEhsa.v_bus)",
        getter=physics_attr("v")),
    Var("v_batt", "output", "V", "battery terminal voltage, end of step", getter=physics_attr("v_t")),
    Var("u_oc", "output", "V", "battery open-circuit voltage U_oc(soc), end of step", getter=physics_attr("U")),
    Var("v_1", "output", "V", "voltage across the battery's polarisation pair (R_1 parallel to C_1)",
        getter=physics_attr("v1")),
    Var("soc", "output", "1", "battery state of charge", getter=physics_attr("soc")),
    Var("i_batt", "output", "A", "battery current, charging positive, end of step", getter=physics_attr("i_b")),
    Var("i_dump", "output", "A", "current taken by the dump chopper, end of step",
        getter=physics_attr("i_dump")),
    Var("i_aux", "output", "A", "auxiliary load current, end of step", getter=physics_attr("i_aux")),
    Var("v_set", "output", "V", "dump chopper setpoint (sampled battery voltage at the cut-off, or V_dump)",
        getter=physics_attr("V_set")),
    Var("P_in", "output", "W", "power received from the rectifier (v_bus i_in), mean over the last step",
        getter=physics_entry("P", "in")),
    Var("P_batt", "output", "W", "power into the battery's chemical store (U_oc i_batt), mean over the last step",
        getter=physics_entry("P", "batt")),
    Var("P_dump", "output", "W", "power taken by the dump path, mean over the last step",
        getter=physics_entry("P", "dump")),
    Var("P_aux", "output", "W", "power taken by the auxiliary load, mean over the last step",
        getter=physics_entry("P", "aux")),
    Var("E_in", "output", "J", "energy received from the rectifier since start",
        getter=physics_entry("E", "in")),
    Var("E_batt", "output", "J", "energy into the battery's chemical store since start (integral of U_oc dq)",
        getter=physics_entry("E", "batt")),
    Var("E_dump", "output", "J", "energy taken by the dump path since start",
        getter=physics_entry("E", "dump")),
    Var("E_aux", "output", "J", "energy taken by the auxiliary load since start",
        getter=physics_entry("E", "aux")),
    Var("E_loss", "output", "J", "resistive loss since start (charge path R_s, battery R_0 and R_1)",
        getter=of_physics(lambda c: c.loss_energy())),
    Var("E_stored", "output", "J", "energy in C_bus and C_1 now, less at start",
        getter=of_physics(lambda c: c.stored_energy() - c.E_stored0)),
    Var("charge_open", "output", "1", "1 while the charge controller holds the charge path open (battery full)",
        getter=of_physics(lambda c: int(not c.closed), before=0), kind="integer"),
    Var("aux_on", "output", "1", "1 while the auxiliary load is connected (low-voltage disconnect)",
        getter=of_physics(lambda c: int(c.aux_on), before=0), kind="integer"),
    Var("cutoffs", "output", "1", "number of times the charge path has opened", getter=physics_attr("cutoffs"),
        kind="integer"),
    Var("h_couple_max", "calculatedParameter", "s",
        "largest communication step for a stable explicit exchange with a source of R_src: R_src*C_bus",
        getter=of_parameters(lambda p: coupling.h_stable(p["R_src"], p["C_bus"]))),
    Var("tau_bus", "calculatedParameter", "s", "bus time constant with the battery: C_bus*(R_s + R_0)",
        getter=of_parameters(lambda p: p["C_bus"] * (p["R_s"] + p["R_0"]))),
)


_DIVERGED = "a diverging coupling"
#: coupling: a kilovolt on the link, and tens of kiloamperes into the pack (1e4 A through
#: R_s + R_0 of 8..60 mOhm is a link at 100..600 V, inside its bound), are the loop with
#: the bridge (i_in against v_bus) overshooting. Not so the rest: the charge controller
#: opens the charge path at V_max and the disconnect drops the load at V_lvd, so a pack
#: below 0 V or above 100 V, or half a pack beyond its table, is the load, the run's
#: length or the parameters outgrowing the pack; and the dump takes 1e4 A inside a
#: 1 kV link only through R_dump < 0.1 Ohm (its plausible range starts there): the
#: parameters again. A shorter step changes none of those
ENVELOPE = (
    Bound("v_bus", "V", 0.0, 1.0e3, f"a 12.8 V pack's DC link; a kilovolt is {_DIVERGED}", coupling=True),
    Bound("v_batt", "V", 0.0, 100.0, "a 12.8 V pack", coupling=False),
    Bound("soc", "1", -0.5, 1.5, "the OCV table extrapolated by half a pack beyond empty or full", coupling=False),
    Bound("i_batt", "A", -1.0e4, 1.0e4, "tens of kiloamperes are no battery circuit", coupling=True),
    Bound("i_dump", "A", -1.0e4, 1.0e4, "tens of kiloamperes are no battery circuit", coupling=False),
)


class BatteryCircuit(PhysicsSlave):
    """DC link, LiFePO4 battery, charge controller and dump chopper (paper Section VI, Fig. 18)."""

    author = "sp-ehsa project"
    description = ("Battery circuit behind the SP-EHSA bridge rectifier: DC-link capacitor, 12.8 V "
                   "LiFePO4 battery (OCV(soc), R_0, one RC pair), charge controller with cut-off, "
                   "dump chopper, optional auxiliary load")
    license = "MIT"
    version = "0.1.0"
    TABLE = TABLE
    VARIABLES = VARIABLES
    STATE = Circuit.STATE
    ENVELOPE = ENVELOPE
    SUBSTEP = "h_int"
    CROSS_CHECK = staticmethod(cross_check)
    # model-description metadata (harness/model_description.py writes it; each claim is
    # checked by experiment in tests/test_model_description.py).
    #: 1 ms steps: the Fig. 19 pair's step, below R_src*C_bus/2 = 5.4 ms; 1 s: the bus
    #: settles in milliseconds (tau_bus 3 ms), and FMPy's simulate_fmu steps at the step
    #: size only up to 1000 steps (then it doubles it)
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1e-3)
    #: every output is computed by doStep: none changes with an input set after it
    FEEDTHROUGH = {}
    INITIAL_DEPENDENCIES = {
        **dict.fromkeys(("E_in", "E_batt", "E_dump", "E_aux", "E_loss", "E_stored"), ()),
        "h_couple_max": ("R_src", "C_bus"),
        "tau_bus": ("C_bus", "R_s", "R_0"),
    }

    def make_physics(self, params):
        c = Circuit(params)
        c.start(self.i_in)
        return c

    def check_state(self, c):
        # the controller's state is one a run can reach: counts >= 0, a chopper mode, a
        # setpoint that is a terminal voltage or V_dump (both within the v_batt envelope)
        for name in ("steps", "cutoffs"):
            if getattr(c, name) < 0:
                return out_of_range(f"state {name}", repr(getattr(c, name)), "1", range_text(0, math.inf),
                                    "a count since start")
        if c.dump_mode not in (DUMP_OFF, DUMP_REGULATING, DUMP_FULL):
            return out_of_range("state dump_mode", repr(c.dump_mode), "1", "{0, 1, 2}",
                                "off, regulating, full")
        if not 0.0 <= c.V_set <= V_SET_MAX:
            return out_of_range("state V_set", repr(c.V_set), "V", range_text(0.0, V_SET_MAX),
                                "a terminal voltage or V_dump")
        # the implicit midpoint rule closes the balance to round-off
        E = c.E
        scale = sum(abs(x) for x in E.values()) + abs(c.stored_energy() - c.E_stored0)
        return fmu_state.check_books(E, ("in", "dump", "aux", "R_s", "R_0", "R_1"), c.balance_residual(),
                                     scale, 1e-6)

    def substep(self):
        # the substep is h_int or the fastest bus time constant, whichever is shorter
        return self.physics.h_sub

    def physics_step(self, t, h):
        p = self.physics.p
        limit = 0.5 * coupling.h_stable(p["R_src"], p["C_bus"])
        if h > limit:
            self.warn_once("h_couple", f"communication step {h:g} s exceeds R_src*C_bus/2 = {limit:g} s: an"
                                       " explicit exchange with a rectifier of source resistance R_src ="
                                       f" {p['R_src']:g} Ohm is stable only for h < R_src*C_bus")
        return self.physics.step(self.i_in, h)

"""The charge controller (BMS) and the dump chopper.

Charge path (BMS): closed while charging; it opens when the battery's terminal voltage
reaches V_max (the chemistry's charge termination) and closes again only when the
terminal voltage has fallen to V_rec < V_max (hysteresis: a full battery is not
topped up again and again) and closing would not put it over V_max at once. The auxiliary load has a low-voltage disconnect: off
below V_lvd, on again above V_lvd_on.

Dump chopper: while the charge path is open it takes the rectifier's current so that
the absorber keeps its damping. Averaged over its PWM period (tens of kHz, far above
anything here) its duty is commanded so that it draws

    i_dump = 0                          v_bus <= V_set
    i_dump = (v_bus - V_set)/R_slope    regulating (duty d = i_dump R_dump / v_bus < 1)
    i_dump = v_bus / R_dump             full duty, v_bus >= V_sat

with V_sat = V_set R_dump / (R_dump - R_slope): a voltage source V_set behind R_slope,
limited by the resistor at full duty. With R_slope = R_s + R_0 and the setpoint V_set
sampled as the battery's terminal voltage the moment the charge path opens
(``dump_latch`` 1; that voltage is U_oc + v_1, the battery's internal voltage, as no
current flows), the chopper presents to the rectifier exactly the characteristic the
battery had at its cut-off: the bus voltage, the rectifier current and hence the
damping continue without a step. ``dump_latch`` 0 uses the fixed setpoint V_dump.
"""

DUMP_OFF, DUMP_REGULATING, DUMP_FULL = 0, 1, 2


def V_sat(V_set, R_slope, R_dump):
    """Bus voltage [V] at which the chopper reaches full duty."""
    return V_set * R_dump / (R_dump - R_slope)


def dump_mode(v_bus, charge_open, V_set, R_slope, R_dump):
    """Operating mode of the dump chopper at bus voltage v_bus [V]."""
    if not charge_open or v_bus <= V_set:
        return DUMP_OFF
    if v_bus >= V_sat(V_set, R_slope, R_dump):
        return DUMP_FULL
    return DUMP_REGULATING


def dump_affine(mode, R_slope, R_dump):
    """(g [S], k [S]) with i_dump = g v_bus + k V_set in ``mode``."""
    if mode == DUMP_REGULATING:
        return 1.0 / R_slope, -1.0 / R_slope
    if mode == DUMP_FULL:
        return 1.0 / R_dump, 0.0
    return 0.0, 0.0


def setpoint(latch, v_t_open, V_dump):
    """Chopper setpoint [V] chosen when the charge path opens: the battery's terminal
    voltage then (latch) or the fixed V_dump."""
    return v_t_open if latch else V_dump


def duty(v_bus, i_dump, R_dump):
    """Chopper duty [1] that draws i_dump [A] at v_bus [V] through R_dump [Ohm]."""
    return 0.0 if v_bus <= 0.0 else min(1.0, i_dump * R_dump / v_bus)


def charge_path_next(closed, v_t, v_t_closed, V_max, V_rec):
    """BMS: whether the charge path is closed after seeing terminal voltage v_t [V].

    Closed, it stays closed while v_t < V_max. Open, it closes once v_t has fallen to
    V_rec and the terminal voltage the closed path would give at this instant,
    v_t_closed (the same state, the switch on), is below V_max: a path that would at
    once be over the limit stays open. Without that second condition a battery pulled
    below V_rec by its load while the bus stands above V_max (a rectifier pulse held
    up by the chopper) is switched on and off at every located piece while the pulse
    lasts (a Zeno chatter bounded only by the halving: docs/battery.md). With it the
    path recloses when the bus has come down, i.e. between pulses.
    """
    if closed:
        return v_t < V_max
    return v_t <= V_rec and v_t_closed < V_max


def aux_next(on, v_t, V_lvd, V_lvd_on):
    """Low-voltage disconnect: whether the auxiliary load is on after seeing v_t [V]."""
    if on:
        return v_t > V_lvd
    return v_t >= V_lvd_on

/* Charge controller, low-voltage disconnect, dump chopper: fmu_src/battery/controller.py.
 *
 * The comparisons are the Python's, strict where it is strict: they decide the
 * regimes, and a <= for a < would move a switch by a piece where a value lands
 * exactly on a threshold. A NaN fails every comparison in C as in Python, so the
 * branches agree for it too.
 */
#include "controller.h"

/* controller.V_sat: V_set * R_dump / (R_dump - R_slope), left to right; the cross
 * check R_slope < R_dump keeps the divisor positive. */
double controller_V_sat(double V_set, double R_slope, double R_dump) {
    return V_set * R_dump / (R_dump - R_slope);
}

/* controller.dump_mode: off with the charge path closed or at or below the
 * setpoint, full duty at or above V_sat, regulating between. */
int controller_dump_mode(double v_bus, int charge_open, double V_set, double R_slope, double R_dump) {
    if (!charge_open || v_bus <= V_set) {
        return DUMP_OFF;
    }
    if (v_bus >= controller_V_sat(V_set, R_slope, R_dump)) {
        return DUMP_FULL;
    }
    return DUMP_REGULATING;
}

/* controller.dump_affine: regulating (1/R_slope, -1/R_slope), a source V_set behind
 * R_slope; full duty (1/R_dump, 0), the bare resistor; off (0, 0). */
void controller_dump_affine(int mode, double R_slope, double R_dump, double *g, double *k) {
    if (mode == DUMP_REGULATING) {
        *g = 1.0 / R_slope;
        *k = -1.0 / R_slope;
    } else if (mode == DUMP_FULL) {
        *g = 1.0 / R_dump;
        *k = 0.0;
    } else {
        *g = 0.0;
        *k = 0.0;
    }
}

/* controller.setpoint: the terminal voltage at the cut-off (latch) or V_dump. */
double controller_setpoint(int latch, double v_t_open, double V_dump) {
    return latch ? v_t_open : V_dump;
}

/* controller.charge_path_next: a closed path opens when v_t reaches V_max; an open
 * one closes when v_t has fallen to V_rec and v_t_closed, the terminal voltage the
 * closed path would give at this instant, is below V_max. */
int controller_charge_path_next(int closed, double v_t, double v_t_closed, double V_max, double V_rec) {
    if (closed) {
        return v_t < V_max;
    }
    return v_t <= V_rec && v_t_closed < V_max;
}

/* controller.aux_next: the load stays on above V_lvd; off, it comes back at V_lvd_on. */
int controller_aux_next(int on, double v_t, double V_lvd, double V_lvd_on) {
    if (on) {
        return v_t > V_lvd;
    }
    return v_t >= V_lvd_on;
}

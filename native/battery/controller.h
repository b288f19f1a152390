/* The charge controller (BMS), the auxiliary load's low-voltage disconnect and the
 * dump chopper's averaged law: fmu_src/battery/controller.py (the reasoning is in
 * its module text). Booleans are int 0/1. */
#ifndef BATTERY_CONTROLLER_H
#define BATTERY_CONTROLLER_H

/* controller.DUMP_OFF, DUMP_REGULATING, DUMP_FULL */
enum { DUMP_OFF = 0, DUMP_REGULATING = 1, DUMP_FULL = 2 };

/* controller.V_sat: bus voltage [V] at which the chopper reaches full duty. */
double controller_V_sat(double V_set, double R_slope, double R_dump);

/* controller.dump_mode: the chopper's mode at bus voltage v_bus [V]. */
int controller_dump_mode(double v_bus, int charge_open, double V_set, double R_slope, double R_dump);

/* controller.dump_affine: (g [S], k [S]) with i_dump = g v_bus + k V_set in mode. */
void controller_dump_affine(int mode, double R_slope, double R_dump, double *g, double *k);

/* controller.setpoint: the chopper setpoint [V] chosen when the charge path opens. */
double controller_setpoint(int latch, double v_t_open, double V_dump);

/* controller.charge_path_next: whether the charge path is closed after seeing v_t [V];
 * v_t_closed [V]: the terminal voltage at the same state with the path closed. */
int controller_charge_path_next(int closed, double v_t, double v_t_closed, double V_max, double V_rec);

/* controller.aux_next: whether the auxiliary load is on after seeing v_t [V]. */
int controller_aux_next(int on, double v_t, double V_lvd, double V_lvd_on);

#endif /* BATTERY_CONTROLLER_H */

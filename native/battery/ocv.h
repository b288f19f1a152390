/* Open-circuit voltage U_oc(soc) of a 12.8 V LiFePO4 pack: fmu_src/battery/ocv.py. */
#ifndef BATTERY_OCV_H
#define BATTERY_OCV_H

/* ocv.N_SERIES: cells in series */
#define OCV_N_SERIES 4

/* ocv.U_cell: cell open-circuit voltage [V] at state of charge soc [1]; linear
 * between the table's points, the end segments extended outside [0, 1]. */
double ocv_U_cell(double soc);

/* ocv.U_oc: pack open-circuit voltage [V] at state of charge soc [1]. */
double ocv_U_oc(double soc);

#endif /* BATTERY_OCV_H */

/* BatteryCircuit parameters: the C image of fmu_src/battery/params.py.
 *
 * One field per entry of params.TABLE, with the same names in the same order
 * (tests/test_native_battery.py checks it against the table): double for the real
 * entries, int for the integer ones. Units, ranges and provenance live in the Python
 * table only (it also generates the model description); the values reach this struct
 * through the FMU's parameters. Range and cross checks are the glue's (model.c), as
 * they are the slave's in Python: the physics assumes a struct that passed them.
 */
#ifndef BATTERY_PARAMS_H
#define BATTERY_PARAMS_H

typedef struct {
    double C_bus;      /* F     DC-link capacitance across the rectifier output */
    double Q_nom;      /* A.h   battery capacity */
    double soc0;       /* 1     initial state of charge */
    double R_0;        /* Ohm   battery series (ohmic) resistance, pack */
    double R_1;        /* Ohm   polarisation resistance of the RC pair */
    double C_1;        /* F     polarisation capacitance of the RC pair */
    double R_s;        /* Ohm   charge path resistance (wiring, fuse, BMS switch) */
    double V_max;      /* V     charge controller cut-off (terminal voltage) */
    double V_rec;      /* V     the charge path closes again at or below this */
    int    dump_latch; /* 1     1: chopper setpoint sampled at the cut-off, 0: V_dump */
    double V_dump;     /* V     fixed dump setpoint (dump_latch 0) */
    double R_slope;    /* Ohm   slope resistance of the dump regulator */
    double R_dump;     /* Ohm   dump resistor */
    double P_aux_nom;  /* W     auxiliary load at 12.8 V (0: none) */
    double V_lvd;      /* V     low-voltage disconnect of the auxiliary load */
    double V_lvd_on;   /* V     the auxiliary load reconnects at or above this */
    double h_int;      /* s     largest internal substep */
    double R_src;      /* Ohm   smallest source resistance expected at i_in */
} BatteryParams;

/* params.V_AUX_NOM: nominal voltage at which P_aux_nom is stated [V] (4 x 3.2 V) */
#define BATTERY_V_AUX_NOM 12.8

#endif /* BATTERY_PARAMS_H */

/* SpEhsa parameters: the C image of fmu_src/sp_ehsa/params.py.
 *
 * One field per entry of params.TABLE, with the same names in the same order
 * (tests/test_native_sp_ehsa.py checks it against the table): double for the real
 * entries, int for the integer ones. Units, ranges and provenance live in the Python
 * table only (it also generates the model description); the values reach this struct
 * through the FMU's parameters. Range and cross checks are the glue's (model.c), as
 * they are the slave's in Python (fmu_src/SpEhsa.py): the physics assumes a struct
 * that passed them. Entries appended to the Python table are appended here.
 */
#ifndef SP_EHSA_PARAMS_H
#define SP_EHSA_PARAMS_H

typedef struct {
    /* transmission (paper III, eq. (4)-(6)) */
    double r_pp;             /* m          radius of the power (generating) pulley */
    double r_pl;             /* m          radius of the idler pulley (freewheel) */
    double k_ec;             /* 1          bevel-gear ratio (output/input speed) */
    double k_mul;            /* 1          planetary multiplier ratio (generator/bevel speed) */
    double eta_pp;           /* 1          efficiency of belt and power pulley */
    double eta_ec;           /* 1          efficiency of the bevel gears */
    double eta_mul;          /* 1          efficiency of the planetary multiplier */
    /* inertias */
    double J_pl;             /* kg.m2      idler pulley and its shaft */
    double J_pp;             /* kg.m2      power pulley and its shaft */
    double J_ec;             /* kg.m2      bevel-gear pair, at the bevel output shaft */
    double J_mul;            /* kg.m2      planetary gearbox, at its fast side */
    double J_gen;            /* kg.m2      generator rotor */
    /* generator (paper V) */
    double K_gen;            /* V.s/rad    voltage constant */
    double K_i;              /* N.m/A      torque constant */
    double R_i;              /* Ohm        internal (armature) resistance */
    double L_i;              /* H          internal inductance */
    /* load */
    double R_comp;           /* Ohm        load while compressing (load_mode 0) */
    double R_ext;            /* Ohm        load while extending (load_mode 0) */
    double V_f;              /* V          forward drop of one bridge diode (load_mode 2) */
    /* friction (paper IV) */
    double T_cu;             /* N.m        Coulomb friction torque on the generator shaft */
    double f_vi;             /* N.m.s/rad  viscous friction coefficient */
    double omega_eps;        /* rad/s      friction regularised (linear) below this speed */
    /* belt, backlash, end stops */
    double k_c;              /* N/m        belt stiffness */
    double c_c;              /* N.s/m      belt and tensioner damping */
    double backlash;         /* m          total free play, as stroke displacement */
    double stroke;           /* m          usable stroke between the end stops */
    double k_stop;           /* N/m        end-stop stiffness */
    double c_stop;           /* N.s/m      end-stop damping */
    /* modes */
    int    load_mode;        /* 1          0 R_comp/R_ext, 1 R_load input, 2 bridge onto v_bus */
    int    efficiency_model; /* 1          0 divide by eta always, 1 by direction of power flow */
    int    output_mode;      /* 1          F: 0 end of step, 1 mean, 2 mean extrapolated */
    double h_max;            /* s          largest internal substep */
    double h_warn;           /* s          longer communication steps are warned about */
} SpEhsaParams;

#endif /* SP_EHSA_PARAMS_H */

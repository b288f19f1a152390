/* fmu_src/sp_ehsa/friction.py in C, operation for operation. */
#include "friction.h"

double friction_torque(double omega, double T_cu, double f_vi, double omega_eps) {
    if (omega > omega_eps) {
        return T_cu + f_vi * omega;
    }
    if (omega < -omega_eps) {
        return -T_cu + f_vi * omega;
    }
    return (T_cu / omega_eps + f_vi) * omega;
}

/* band 0: (T_cu / omega_eps + f_vi, 0.0); else (f_vi, band * T_cu) */
void friction_affine(int band, double T_cu, double f_vi, double omega_eps, double *c, double *t0) {
    if (band == 0) {
        *c = T_cu / omega_eps + f_vi;
        *t0 = 0.0;
        return;
    }
    *c = f_vi;
    *t0 = (double)band * T_cu;
}

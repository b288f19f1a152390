/* Stability of the explicit exchange with the rectifier: fmu_src/battery/coupling.py
 * (the derivation of the condition h < R_i C_bus is its module text). */
#include "coupling.h"

/* coupling.h_stable: R_i * C_bus. */
double coupling_h_stable(double R_i, double C_bus) {
    return R_i * C_bus;
}

/* Stability of the explicit exchange with the rectifier: fmu_src/battery/coupling.py.
 * Only h_stable is needed by the FMU (the calculated parameter h_couple_max and the
 * step-size warning at R_src*C_bus/2); the amplification-matrix analysis
 * (jacobi_matrix, spectral_radius, ...) stays in Python, where the tests use it. */
#ifndef BATTERY_COUPLING_H
#define BATTERY_COUPLING_H

/* coupling.h_stable: largest stable communication step [s] with only the capacitor
 * on the bus, R_i C_bus. */
double coupling_h_stable(double R_i, double C_bus);

#endif /* BATTERY_COUPLING_H */

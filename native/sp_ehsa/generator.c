/* fmu_src/sp_ehsa/generator.py in C, operation for operation (py_square is
 * Python's x ** 2; see absorber.c for how the mirroring holds to the last bit). */
#include "generator.h"
#include "drivetrain.h"
#include "pymath.h"

/* c_e: R = R_i + R_c; K_i K_gen R / (R R + (L_i omega)**2) */
double generator_c_e(double K_i, double K_gen, double R_i, double R_c, double L_i, double omega) {
    double R = R_i + R_c;
    return K_i * K_gen * R / (R * R + py_square(L_i * omega));
}

/* k_e: K_i K_gen L_i omega**2 / (R R + (L_i omega)**2) */
double generator_k_e(double K_i, double K_gen, double R_i, double R_c, double L_i, double omega) {
    double R = R_i + R_c;
    return K_i * K_gen * L_i * py_square(omega) / (R * R + py_square(L_i * omega));
}

/* _transmission: G G / (eta_pp eta_ec eta_mul) */
static double transmission(const SpEhsaParams *p) {
    double g = drivetrain_gear_ratio(p->r_pp, p->k_ec, p->k_mul);
    return g * g / (p->eta_pp * p->eta_ec * p->eta_mul);
}

double generator_c_eq_at(const SpEhsaParams *p, double R_c, double omega) {
    return transmission(p) * generator_c_e(p->K_i, p->K_gen, p->R_i, R_c, p->L_i, omega);
}

/* c_eq(p, R_c) with the Python's default omega = 0.0 */
double generator_c_eq(const SpEhsaParams *p, double R_c) {
    return generator_c_eq_at(p, R_c, 0.0);
}

double generator_k_eq(const SpEhsaParams *p, double R_c, double omega) {
    return transmission(p) * generator_k_e(p->K_i, p->K_gen, p->R_i, R_c, p->L_i, omega);
}

/* bridge_threshold: v_bus + 2.0 V_f */
double generator_bridge_threshold(double v_bus, double V_f) {
    return v_bus + 2.0 * V_f;
}

/* dead_band_velocity: bridge_threshold / (K_gen gear_ratio) */
double generator_dead_band_velocity(const SpEhsaParams *p, double v_bus) {
    return generator_bridge_threshold(v_bus, p->V_f)
           / (p->K_gen * drivetrain_gear_ratio(p->r_pp, p->k_ec, p->k_mul));
}

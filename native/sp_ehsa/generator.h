/* DC generator and its load: emf, the paper's equivalent damping and stiffness
 * (eq. (2), (3), (5), (6)) and the bridge-rectifier threshold (Section VI). The C
 * image of fmu_src/sp_ehsa/generator.py.
 */
#ifndef SP_EHSA_GENERATOR_H
#define SP_EHSA_GENERATOR_H

#include "params.h"

/* generator.c_e: eq. (2), electrical damping at the generator shaft [N.m.s/rad];
 * omega is the excitation angular frequency [rad/s] */
double generator_c_e(double K_i, double K_gen, double R_i, double R_c, double L_i, double omega);

/* generator.k_e: eq. (3), electrical stiffness at the generator shaft [N.m/rad] */
double generator_k_e(double K_i, double K_gen, double R_i, double R_c, double L_i, double omega);

/* generator.c_eq(p, R_c, omega): eq. (5) [N.s/m] at the stroke */
double generator_c_eq_at(const SpEhsaParams *p, double R_c, double omega);

/* generator.c_eq(p, R_c) (omega = 0): calculated parameters c_eq_comp, c_eq_ext */
double generator_c_eq(const SpEhsaParams *p, double R_c);

/* generator.k_eq: eq. (6) [N/m] at the stroke */
double generator_k_eq(const SpEhsaParams *p, double R_c, double omega);

/* generator.bridge_threshold: emf [V] above which the bridge conducts */
double generator_bridge_threshold(double v_bus, double V_f);

/* generator.dead_band_velocity: stroke speed [m/s] below which the bridge blocks */
double generator_dead_band_velocity(const SpEhsaParams *p, double v_bus);

#endif /* SP_EHSA_GENERATOR_H */

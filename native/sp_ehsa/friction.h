/* Friction on the generator shaft: Coulomb T_cu plus viscous f_vi (Section IV),
 * regularised to a linear law below omega_eps. The C image of
 * fmu_src/sp_ehsa/friction.py.
 */
#ifndef SP_EHSA_FRICTION_H
#define SP_EHSA_FRICTION_H

/* friction.friction_torque: torque [N.m] opposing the shaft speed omega [rad/s] */
double friction_torque(double omega, double T_cu, double f_vi, double omega_eps);

/* friction.friction_affine: (c, t0) with friction_torque = c omega + t0 in the band
 * (+1 above omega_eps, -1 below -omega_eps, 0 inside) */
void friction_affine(int band, double T_cu, double f_vi, double omega_eps, double *c, double *t0);

#endif /* SP_EHSA_FRICTION_H */

/* End stops at x = 0 (full extension) and x = stroke (full compression): bump
 * rubbers that only push, F = max(0, k p + c dp/dt) while the penetration p > 0,
 * integrated exactly over a first-order hold of the stroke. The C image of
 * fmu_src/sp_ehsa/endstop.py.
 */
#ifndef SP_EHSA_ENDSTOP_H
#define SP_EHSA_ENDSTOP_H

/* endstop.endstop_step: over one step of the stroke x0 + v t, the impulse [N.s],
 * the loss [J] and the force at the end F_end [N], with the sign of F (positive
 * when the compression stop pushes the mounts apart) */
void endstop_step(double x0, double v, double h, double stroke, double k, double c,
                  double *impulse, double *loss, double *f_end);

/* endstop.endstop_energy: spring energy [J] stored in the stops at stroke x */
double endstop_energy(double x, double stroke, double k);

#endif /* SP_EHSA_ENDSTOP_H */

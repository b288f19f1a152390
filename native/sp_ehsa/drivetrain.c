/* fmu_src/sp_ehsa/drivetrain.py in C, operation for operation (see absorber.c for
 * how the mirroring holds to the last bit; py_square is Python's x ** 2). */
#include "drivetrain.h"
#include "pymath.h"

/* gear_ratio: k_ec * k_mul / r_pp */
double drivetrain_gear_ratio(double r_pp, double k_ec, double k_mul) {
    return k_ec * k_mul / r_pp;
}

/* stage_factors: (1/eta_pp, 1/eta_ec, 1/eta_mul) when efficiency_model == 0 or
 * forward, else (eta_pp, eta_ec, eta_mul) */
StageFactors drivetrain_stage_factors(const SpEhsaParams *p, int forward, int efficiency_model) {
    StageFactors f;
    if (efficiency_model == 0 || forward) {
        f.f_pp = 1.0 / p->eta_pp;
        f.f_ec = 1.0 / p->eta_ec;
        f.f_mul = 1.0 / p->eta_mul;
    } else {
        f.f_pp = p->eta_pp;
        f.f_ec = p->eta_ec;
        f.f_mul = p->eta_mul;
    }
    return f;
}

StageFactors drivetrain_unit_factors(void) {
    StageFactors f = {1.0, 1.0, 1.0};
    return f;
}

/* reflected_mass: fast = f_mul k_mul**2 (J_gen + J_mul); bevel = f_ec k_ec**2
 * (J_ec + fast); f_pp ((J_pp + bevel) / r_pp**2 + J_pl / r_pl**2) */
double drivetrain_reflected_mass(const SpEhsaParams *p, StageFactors f) {
    double r = p->r_pp;
    double fast = f.f_mul * py_square(p->k_mul) * (p->J_gen + p->J_mul);
    double bevel = f.f_ec * py_square(p->k_ec) * (p->J_ec + fast);
    return f.f_pp * ((p->J_pp + bevel) / py_square(r) + p->J_pl / py_square(p->r_pl));
}

/* torque_gain: f_pp * f_ec * f_mul * gear_ratio */
double drivetrain_torque_gain(const SpEhsaParams *p, StageFactors f) {
    return f.f_pp * f.f_ec * f.f_mul * drivetrain_gear_ratio(p->r_pp, p->k_ec, p->k_mul);
}

/* m_eq: reflected_mass(p, stage_factors(p, True, 0)) */
double drivetrain_m_eq(const SpEhsaParams *p) {
    return drivetrain_reflected_mass(p, drivetrain_stage_factors(p, 1, 0));
}

/* Belt, pulleys, bevel gears and planetary multiplier: ratios, reflected inertia and
 * efficiency by direction of power flow (paper eq. (4)). The C image of
 * fmu_src/sp_ehsa/drivetrain.py; everything at the belt clamp (stroke side).
 */
#ifndef SP_EHSA_DRIVETRAIN_H
#define SP_EHSA_DRIVETRAIN_H

#include "params.h"

/* stage force multipliers (f_pp, f_ec, f_mul) [1] */
typedef struct {
    double f_pp, f_ec, f_mul;
} StageFactors;

/* drivetrain.gear_ratio: G [rad/m], generator shaft angle per metre of belt travel */
double drivetrain_gear_ratio(double r_pp, double k_ec, double k_mul);

/* drivetrain.stage_factors: 1/eta forward (or always, efficiency_model 0), eta backward */
StageFactors drivetrain_stage_factors(const SpEhsaParams *p, int forward, int efficiency_model);

/* drivetrain.reflected_mass: M [kg] seen at the belt, stage factors applied
 * (the Python default factors (1, 1, 1): drivetrain_unit_factors()) */
double drivetrain_reflected_mass(const SpEhsaParams *p, StageFactors f);

/* drivetrain.torque_gain: B [1/m], belt force per N.m of load torque at the generator */
double drivetrain_torque_gain(const SpEhsaParams *p, StageFactors f);

/* the Python's default factors (1.0, 1.0, 1.0) */
StageFactors drivetrain_unit_factors(void);

/* drivetrain.m_eq: paper eq. (4) [kg] (with the idler term); calculated parameter m_eq */
double drivetrain_m_eq(const SpEhsaParams *p);

#endif /* SP_EHSA_DRIVETRAIN_H */

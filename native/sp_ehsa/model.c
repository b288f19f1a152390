/* SpEhsa FMU: the model side of the glue (native/include/model.h), the C image of
 * fmu_src/SpEhsa.py: the same outputs from the same fields, the same checks with the
 * same words. The physics is native/sp_ehsa/absorber.h. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model.h"
#include "textlog.h"

/* SpEhsa._params: the physics' parameters once started */
static const SpEhsaParams *params(ModelInstance *comp)
{
    return M(started) ? &M(a).p : &M(p);
}

Status getOutputReal(ModelInstance *comp, unsigned vr, double *value, char *msg, size_t msg_size)
{
    const Absorber *a = &M(a);
    const int on = M(started);
    switch (vr) {
    case VR_F: *value = on ? a->s.F_out : 0.0; break;
    case VR_F_end: *value = on ? a->s.F_end : 0.0; break;
    case VR_F_mean: *value = on ? a->s.F_mean : 0.0; break;
    case VR_F_stop: *value = on ? a->s.F_stop : 0.0; break;
    case VR_omega_gen: *value = on ? a->G * a->s.u : 0.0; break;
    case VR_u_gen: *value = on ? absorber_terminal_voltage(a) : 0.0; break;
    case VR_i_gen: *value = on ? a->s.i : 0.0; break;
    case VR_i_dc: *value = (on && a->mode == 2) ? fabs(a->s.i) : 0.0; break;
    case VR_P_elec: *value = on ? a->s.P_elec : 0.0; break;
    case VR_P_mech: *value = on ? a->s.P_mech : 0.0; break;
    case VR_E_mech: *value = on ? a->s.E[TERM_mech] : 0.0; break;
    case VR_E_elec: *value = on ? a->s.E[TERM_elec] : 0.0; break;
    case VR_E_loss: *value = on ? absorber_loss_energy(a) : 0.0; break;
    case VR_E_stored: *value = on ? absorber_stored_energy(a) - a->s.E_stored0 : 0.0; break;
    case VR_E_gear: *value = on ? a->s.E[TERM_gear] : 0.0; break;
    case VR_E_fric: *value = on ? a->s.E[TERM_fric] : 0.0; break;
    case VR_E_copper: *value = on ? a->s.E[TERM_copper] : 0.0; break;
    case VR_d_belt: *value = on ? a->s.d : 0.0; break;
    case VR_m_eq: *value = drivetrain_m_eq(params(comp)); break;
    case VR_c_eq_comp: *value = generator_c_eq(params(comp), params(comp)->R_comp); break;
    case VR_c_eq_ext: *value = generator_c_eq(params(comp), params(comp)->R_ext); break;
    default:
        snprintf(msg, msg_size, "value reference %u is no Real output of SpEhsa", vr);
        return Error;
    }
    return OK;
}

Status getOutputInteger(ModelInstance *comp, unsigned vr, int *value, char *msg, size_t msg_size)
{
    const Absorber *a = &M(a);
    if (vr == VR_stop_hits) {
        long long n = M(started) ? a->s.stop_hits : 0;
        *value = (int)(n > 2147483647LL ? 2147483647LL : n);
        return OK;
    }
    snprintf(msg, msg_size, "value reference %u is no Integer output of SpEhsa", vr);
    return Error;
}

/* SpEhsa.check_parameters */
Status checkParameters(ModelInstance *comp, char *msg, size_t msg_size)
{
    char a[40], b[40];
    const SpEhsaParams *p = &M(p);
    msg[0] = '\0';
    if (p->K_i < p->K_gen) {
        snprintf(msg, msg_size, "K_i = %s N.m/A is below K_gen = %s V.s/rad: the machine would create energy",
                 pyRepr(p->K_i, a, sizeof a), pyRepr(p->K_gen, b, sizeof b));
        return Error;
    }
    return OK;
}

/* SpEhsa.check_inputs */
Status checkInputs(ModelInstance *comp, char *msg, size_t msg_size)
{
    char a[40], range[80], why[160];
    const double stroke = params(comp)->stroke;
    const int lm = M(p).load_mode;
    if (checkInput(comp, VR_x, msg, msg_size) != OK || checkInput(comp, VR_v, msg, msg_size) != OK)
        return Error;
    if (!(-MODEL_X_PAST <= M(x) && M(x) <= stroke + MODEL_X_PAST)) {
        snprintf(why, sizeof why, "more than %g m past an end stop: [%g, stroke + %g] m; a diverging coupling?",
                 MODEL_X_PAST, -MODEL_X_PAST, MODEL_X_PAST);
        outOfRange(msg, msg_size, "input x", pyRepr(M(x), a, sizeof a), "m",
                   rangeText(-MODEL_X_PAST, stroke + MODEL_X_PAST, 0, 0, range, sizeof range), why);
        return Error;
    }
    if (lm == 1 && !(0.0 < M(R_load) && M(R_load) <= MODEL_R_LOAD_MAX)) {
        snprintf(why, sizeof why, "load_mode 1; %g Ohm is an open circuit", MODEL_R_LOAD_MAX);
        outOfRange(msg, msg_size, "input R_load", pyRepr(M(R_load), a, sizeof a), "Ohm",
                   rangeText(0.0, MODEL_R_LOAD_MAX, 1, 0, range, sizeof range), why);
        return Error;
    }
    if (lm == 2 && !(0.0 <= M(v_bus) && M(v_bus) <= MODEL_V_BUS_MAX)) {
        outOfRange(msg, msg_size, "input v_bus", pyRepr(M(v_bus), a, sizeof a), "V",
                   rangeText(0.0, MODEL_V_BUS_MAX, 0, 0, range, sizeof range), "load_mode 2");
        return Error;
    }
    return OK;
}

/* SpEhsa.substep: the absorber's internal substep (h_max, or shorter for the belt mode) */
double modelSubstep(ModelInstance *comp)
{
    return M(a).h_max;
}

/* the envelope's entries whose bounds depend on the parameters or whose value is no
 * output (SpEhsa ENVELOPE: omega_gen within +-V_MAX G, x_end = the hold's end point) */
void envelopeEntry(ModelInstance *comp, size_t k, double *value, double *lo, double *hi)
{
    const Absorber *a = &M(a);
    const char *name = modelEnvelope[k].name;
    if (strcmp(name, "omega_gen") == 0) {
        const double G = drivetrain_gear_ratio(a->p.r_pp, a->p.k_ec, a->p.k_mul);
        *value = a->G * a->s.u;
        *lo = -1.0 * MODEL_V_MAX * G;
        *hi = 1.0 * MODEL_V_MAX * G;
    } else if (strcmp(name, "x_end") == 0) {
        *value = a->s.x;
        *lo = -2.0 * MODEL_X_PAST;
        *hi = a->p.stroke + 2.0 * MODEL_X_PAST;
    } else {
        *value = *lo = *hi = NAN;
    }
}

/* SpEhsa.check_call: a step longer than H_REFUSE h_warn is refused */
int modelCheckStep(ModelInstance *comp, double h, char *msg, size_t msg_size)
{
    char a[40];
    const double h_warn = M(a).p.h_warn;
    if (!(h > MODEL_H_REFUSE * h_warn * (1.0 + 1.0e-9)))     /* TIME_RTOL: t_(k+1) - t_k is a few ulps off */
        return 0;
    return snprintf(msg, msg_size, "communication step %s s exceeds %g h_warn = %g s: the inputs are held over a"
                    " step, so a stroke moving within it is lost; shorten the step (FMPy simulate_fmu steps at"
                    " output_interval), or raise h_warn if the inputs are constant over the step",
                    pyRepr(h, a, sizeof a), MODEL_H_REFUSE, MODEL_H_REFUSE * h_warn);
}

/* SpEhsa.do_step's fast path, taken for 0 < h <= min(h_warn, MAX_SUBSTEPS h_max)
 * (the call and the inputs already passed the same checks as the checked path's):
 * the forces within +-F_MAX, the rim speed within +-V_MAX G, and d + i + E_mech +
 * E_elec finite accept the step without the checked path's x_end and output checks */
int fastPathAccepts(ModelInstance *comp, double h)
{
    const Absorber *a = &M(a);
    const double h_fast = fmin(a->p.h_warn, 100000 * a->h_max);
    const double um = MODEL_V_MAX * a->G;
    const double sum = a->s.d + a->s.i + a->s.E[TERM_mech] + a->s.E[TERM_elec];
    if (!(0.0 < h && h <= h_fast))
        return -1;
    return -MODEL_F_MAX <= a->s.F_out && a->s.F_out <= MODEL_F_MAX && -MODEL_F_MAX <= a->s.F_end
           && a->s.F_end <= MODEL_F_MAX && -MODEL_F_MAX <= a->s.F_mean && a->s.F_mean <= MODEL_F_MAX
           && -um <= a->s.u && a->s.u <= um && -INFINITY < sum && sum < INFINITY;
}

void saveSnapshot(ModelInstance *comp, ModelSnapshot *snap)
{
    snap->s = M(a).s;
    snap->warned_h_warn = M(warned_h_warn);
}

void restoreSnapshot(ModelInstance *comp, const ModelSnapshot *snap)
{
    M(a).s = snap->s;
    M(warned_h_warn) = snap->warned_h_warn;
}

/* SpEhsa.make_physics */
Status startModel(ModelInstance *comp, char *msg, size_t msg_size)
{
    (void)msg;
    (void)msg_size;
    absorber_init(&M(a), &M(p));
    absorber_start(&M(a), M(x), M(v), M(R_load), M(v_bus));
    M(started) = 1;
    return OK;
}

/* SpEhsa.physics_step: the h_warn warning once, then the absorber's messages */
Status doModelStep(ModelInstance *comp, double t, double h, char *msg, size_t msg_size)
{
    const double h_warn = M(a).p.h_warn;
    TextLog log;
    char *tail;
    size_t room;
    (void)t;
    textlog_open(&log, msg, msg_size);
    if (!M(started)) {
        textlog_add(&log, "the physics was not started");
        return Error;
    }
    if (h > h_warn && !M(warned_h_warn)) {
        M(warned_h_warn) = 1;
        textlog_add(&log, "communication step %g s exceeds h_warn = %g s: coupling through the belt (k_c) is"
                    " validated up to h_warn", h, h_warn);
    }
    tail = textlog_tail(&log, &room);
    textlog_join(&log, absorber_step(&M(a), M(x), M(v), M(R_load), M(v_bus), h, tail, room));
    return log.failed ? Error : log.len > 0 ? Warning : OK;
}

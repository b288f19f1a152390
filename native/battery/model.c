/* BatteryCircuit FMU: the model side of the glue (native/include/model.h), the C
 * image of fmu_src/BatteryCircuit.py: the same outputs from the same fields, the
 * same checks with the same words. The physics is native/battery/circuit.h. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model.h"
#include "coupling.h"
#include "textlog.h"

/* the parameters the outputs are computed from: the physics' once started
 * (BatteryCircuit._params) */
static const BatteryParams *params(ModelInstance *comp)
{
    return M(started) ? &M(c).p : &M(p);
}

Status getOutputReal(ModelInstance *comp, unsigned vr, double *value, char *msg, size_t msg_size)
{
    const Circuit *c = &M(c);
    const int on = M(started);
    switch (vr) {
    case VR_v_bus: *value = on ? c->s.v : 0.0; break;
    case VR_v_batt: *value = on ? c->s.v_t : 0.0; break;
    case VR_u_oc: *value = on ? c->s.U : 0.0; break;
    case VR_v_1: *value = on ? c->s.v1 : 0.0; break;
    case VR_soc: *value = on ? c->s.soc : 0.0; break;
    case VR_i_batt: *value = on ? c->s.i_b : 0.0; break;
    case VR_i_dump: *value = on ? c->s.i_dump : 0.0; break;
    case VR_i_aux: *value = on ? c->s.i_aux : 0.0; break;
    case VR_v_set: *value = on ? c->s.V_set : 0.0; break;
    case VR_P_in: *value = on ? c->s.P[TERM_in] : 0.0; break;
    case VR_P_batt: *value = on ? c->s.P[TERM_batt] : 0.0; break;
    case VR_P_dump: *value = on ? c->s.P[TERM_dump] : 0.0; break;
    case VR_P_aux: *value = on ? c->s.P[TERM_aux] : 0.0; break;
    case VR_E_in: *value = on ? c->s.E[TERM_in] : 0.0; break;
    case VR_E_batt: *value = on ? c->s.E[TERM_batt] : 0.0; break;
    case VR_E_dump: *value = on ? c->s.E[TERM_dump] : 0.0; break;
    case VR_E_aux: *value = on ? c->s.E[TERM_aux] : 0.0; break;
    case VR_E_loss: *value = on ? circuit_loss_energy(c) : 0.0; break;
    case VR_E_stored: *value = on ? circuit_stored_energy(c) - c->s.E_stored0 : 0.0; break;
    case VR_h_couple_max: *value = circuit_h_couple_max(params(comp)); break;
    case VR_tau_bus: *value = circuit_tau_bus(params(comp)); break;
    default:
        snprintf(msg, msg_size, "value reference %u is no Real output of BatteryCircuit", vr);
        return Error;
    }
    return OK;
}

Status getOutputInteger(ModelInstance *comp, unsigned vr, int *value, char *msg, size_t msg_size)
{
    const Circuit *c = &M(c);
    const int on = M(started);
    switch (vr) {
    case VR_charge_open: *value = on ? !c->s.closed : 0; break;
    case VR_aux_on: *value = on ? (c->s.aux_on != 0) : 0; break;
    case VR_cutoffs: *value = on ? (int)(c->s.cutoffs > 2147483647LL ? 2147483647LL : c->s.cutoffs) : 0; break;
    default:
        snprintf(msg, msg_size, "value reference %u is no Integer output of BatteryCircuit", vr);
        return Error;
    }
    return OK;
}

/* fmu_src/battery/params.py cross_check */
Status checkParameters(ModelInstance *comp, char *msg, size_t msg_size)
{
    const BatteryParams *p = &M(p);
    char a[40], b[40];
    size_t used = 0;
    msg[0] = '\0';
#define ADD(...)                                                                          \
    do {                                                                                  \
        if (used) used += (size_t)snprintf(msg + used, used < msg_size ? msg_size - used : 0, "; "); \
        used += (size_t)snprintf(msg + used, used < msg_size ? msg_size - used : 0, __VA_ARGS__);    \
        if (used >= msg_size) used = msg_size - 1;                                        \
    } while (0)
    if (!(p->V_rec < p->V_max))
        ADD("V_rec = %s V must be below V_max = %s V (the charge controller needs hysteresis)",
            pyRepr(p->V_rec, a, sizeof a), pyRepr(p->V_max, b, sizeof b));
    if (!(p->V_lvd < p->V_lvd_on))
        ADD("V_lvd = %s V must be below V_lvd_on = %s V (the low-voltage disconnect needs hysteresis)",
            pyRepr(p->V_lvd, a, sizeof a), pyRepr(p->V_lvd_on, b, sizeof b));
    if (!(p->R_slope < p->R_dump))
        ADD("R_slope = %s Ohm must be below R_dump = %s Ohm (the chopper's law must reach full duty)",
            pyRepr(p->R_slope, a, sizeof a), pyRepr(p->R_dump, b, sizeof b));
#undef ADD
    return used ? Error : OK;
}

/* BatteryCircuit.substep: h_int or the fastest bus time constant (circuit._derive) */
double modelSubstep(ModelInstance *comp)
{
    return M(c).h_sub;
}

void saveSnapshot(ModelInstance *comp, ModelSnapshot *snap)
{
    snap->s = M(c).s;
    snap->warned_h_couple = M(warned_h_couple);
}

void restoreSnapshot(ModelInstance *comp, const ModelSnapshot *snap)
{
    M(c).s = snap->s;
    M(warned_h_couple) = snap->warned_h_couple;
}

/* BatteryCircuit.make_physics */
Status startModel(ModelInstance *comp, char *msg, size_t msg_size)
{
    (void)msg;
    (void)msg_size;
    circuit_init(&M(c), &M(p));
    circuit_start(&M(c), M(i_in));
    M(started) = 1;
    return OK;
}

/* BatteryCircuit.physics_step: the coupling warning once, then the circuit's events */
Status doModelStep(ModelInstance *comp, double t, double h, char *msg, size_t msg_size)
{
    const BatteryParams *p = &M(c).p;
    const double limit = 0.5 * coupling_h_stable(p->R_src, p->C_bus);
    TextLog log;
    char *tail;
    size_t room;
    (void)t;
    textlog_open(&log, msg, msg_size);
    if (!M(started)) {
        textlog_add(&log, "the physics was not started");
        return Error;
    }
    if (h > limit && !M(warned_h_couple)) {
        M(warned_h_couple) = 1;
        textlog_add(&log, "communication step %g s exceeds R_src*C_bus/2 = %g s: an explicit exchange with a"
                    " rectifier of source resistance R_src = %g Ohm is stable only for h < R_src*C_bus", h,
                    limit, p->R_src);
    }
    tail = textlog_tail(&log, &room);
    textlog_join(&log, circuit_step(&M(c), M(i_in), h, tail, room));
    return log.failed ? Error : log.len > 0 ? Warning : OK;
}

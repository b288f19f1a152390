/* Trivial FMU: benchmarks/trivial/Trivial.py in C (the same checks, no physics). */
#include <math.h>
#include <stdio.h>

#include "model.h"

Status getOutputReal(ModelInstance *comp, unsigned vr, double *value, char *msg, size_t msg_size)
{
    if (vr == VR_F) {
        *value = M(F);
        return OK;
    }
    snprintf(msg, msg_size, "value reference %u is no Real output of Trivial", vr);
    return Error;
}

Status getOutputInteger(ModelInstance *comp, unsigned vr, int *value, char *msg, size_t msg_size)
{
    (void)comp;
    (void)value;
    snprintf(msg, msg_size, "value reference %u is no Integer output of Trivial", vr);
    return Error;
}

/* Trivial.check_inputs: SpEhsa's checks of the time it was written */
Status checkInputs(ModelInstance *comp, char *msg, size_t msg_size)
{
    char a[40];
    if (!isfinite(M(x))) {
        snprintf(msg, msg_size, "input x = %s is not finite", pyRepr(M(x), a, sizeof a));
        return Error;
    }
    if (!isfinite(M(v))) {
        snprintf(msg, msg_size, "input v = %s is not finite", pyRepr(M(v), a, sizeof a));
        return Error;
    }
    if (M(p).load_mode == 1 && !(M(R_load) > 0.0 && isfinite(M(R_load)))) {
        snprintf(msg, msg_size, "input R_load = %s Ohm must be finite and > 0 (load_mode 1)",
                 pyRepr(M(R_load), a, sizeof a));
        return Error;
    }
    if (M(p).load_mode == 2 && !(M(v_bus) >= 0.0 && isfinite(M(v_bus)))) {
        snprintf(msg, msg_size, "input v_bus = %s V must be finite and >= 0 (load_mode 2)",
                 pyRepr(M(v_bus), a, sizeof a));
        return Error;
    }
    return OK;
}

void saveSnapshot(ModelInstance *comp, ModelSnapshot *snap)
{
    snap->F = M(F);
}

void restoreSnapshot(ModelInstance *comp, const ModelSnapshot *snap)
{
    M(F) = snap->F;
}

Status startModel(ModelInstance *comp, char *msg, size_t msg_size)
{
    (void)msg;
    (void)msg_size;
    M(F) = 0.0;
    return OK;
}

Status doModelStep(ModelInstance *comp, double t, double h, char *msg, size_t msg_size)
{
    (void)comp;
    (void)t;
    (void)h;
    (void)msg;
    (void)msg_size;
    return OK;
}

/* The FMI-version-neutral half of the glue (instance.c): the instance, the call
 * sequence, variable access by value reference, initialisation, the step and the
 * FMU state. fmi2Functions.c and fmi3Functions.c translate their API onto these
 * and add nothing but argument checks and the type of each call. */
#ifndef NATIVE_INSTANCE_H
#define NATIVE_INSTANCE_H

#include <stddef.h>

#include "model.h"

/* NULL (after logging why through log) when the token is not this FMU's GUID */
ModelInstance *createInstance(const char *instanceName, const char *token, int fmiVersion,
                              void *hostEnvironment, void (*hostLogger)(void), LogFunction log,
                              int loggingOn);
void freeInstance(ModelInstance *comp);

/* 1 if the call f is allowed in the instance's state (mask of ModelState bits),
 * else 0 after logging an error naming the call and the state */
int allowedIn(ModelInstance *comp, const char *f, int mask);

Status resetInstance(ModelInstance *comp);
Status enterInitialization(ModelInstance *comp, double startTime);
Status exitInitialization(ModelInstance *comp);
Status doStep(ModelInstance *comp, double t, double h);

/* one variable; fixedInStepMode refuses parameters after initialisation */
Status setReal(ModelInstance *comp, unsigned vr, double value);
Status setInteger(ModelInstance *comp, unsigned vr, long long value, int asEnumeration);
Status getReal(ModelInstance *comp, unsigned vr, double *value);
Status getInteger(ModelInstance *comp, unsigned vr, int *value, int asEnumeration);

/* an FMU state: a copy of the instance's state and ModelData (the simulation
 * state in full; a restored instance continues bit for bit) */
Status getState(ModelInstance *comp, void **state);
Status setState(ModelInstance *comp, const void *state);
Status freeState(ModelInstance *comp, void **state);
size_t serializedStateSize(void);
Status serializeState(ModelInstance *comp, const void *state, unsigned char *out, size_t size);
Status deserializeState(ModelInstance *comp, const unsigned char *in, size_t size, void **state);

#endif /* NATIVE_INSTANCE_H */

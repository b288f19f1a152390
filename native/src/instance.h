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
/* debug logging on or off for the n categories (f the call's name for the message):
 * every category must be one of the FMU's; warnings and errors are logged always, the
 * switch governs the events */
Status setDebugLogging(ModelInstance *comp, const char *f, int loggingOn, size_t n, const char *const categories[]);
/* the experiment's start time (FMI 2.0 setupExperiment, FMI 3.0 enterInitializationMode,
 * f the call's name for the message): refused, nothing changed, unless finite */
Status setStartTime(ModelInstance *comp, const char *f, double startTime);
Status enterInitialization(ModelInstance *comp);
Status exitInitialization(ModelInstance *comp);
Status doStep(ModelInstance *comp, double t, double h);

/* A set call is all or nothing (PhysicsSlave._set_all): the host's set runs every
 * variable of the call through SET_LOOKUP (a variable of that type), then every one
 * through SET_CHECK (settable now: parameters only before the end of initialisation;
 * an Int32), then SET_STORE, which cannot fail; a refusal in the first two passes
 * returns Error with the log line and changes nothing. */
typedef enum { SET_LOOKUP, SET_CHECK, SET_STORE } SetPhase;
Status setReal(ModelInstance *comp, unsigned vr, double value, SetPhase phase);
Status setInteger(ModelInstance *comp, unsigned vr, long long value, int asEnumeration, SetPhase phase);
Status getReal(ModelInstance *comp, unsigned vr, double *value);
Status getInteger(ModelInstance *comp, unsigned vr, int *value, int asEnumeration);

/* an FMU state: a copy of the instance's state and ModelData (the simulation
 * state in full; a restored instance continues bit for bit) behind a header (magic
 * word, model, GUID, size). Every call taking a state refuses (Error, a log line
 * starting with f, the call's name; nothing changed, nothing freed) a pointer that
 * is not a state of this FMU and build: another FMU's, a Python FMU's, a freed one.
 * getState with *state != NULL reuses that state, after the same check. */
Status getState(ModelInstance *comp, const char *f, void **state);
Status setState(ModelInstance *comp, const char *f, const void *state);
Status freeState(ModelInstance *comp, const char *f, void **state);
size_t serializedStateSize(void);
Status serializeState(ModelInstance *comp, const char *f, const void *state, unsigned char *out, size_t size);
Status deserializeState(ModelInstance *comp, const unsigned char *in, size_t size, void **state);

#endif /* NATIVE_INSTANCE_H */

/* FMI 2.0 co-simulation API over instance.c. Each function checks its arguments
 * and the call sequence, then calls the version-neutral glue. Every fmi2 function
 * the standard declares is defined (a model-exchange or unsupported one returns
 * fmi2Error with a log line). */

#include "fmi2Functions.h"
#include "instance.h"

#define S ((ModelInstance *)c)
#define ALL (StartAndEnd | Instantiated | InitializationMode | StepMode | Terminated)
#define AFTER_INSTANTIATE (Instantiated | InitializationMode | StepMode | Terminated)

/* the glue's log line to the host's fmi2CallbackLogger: the text is passed as the
 * message, a printf format with no arguments, so a '%' in it is written "%%" */
static void logToHost(void *instance, Status status, const char *category, const char *text)
{
    ModelInstance *comp = (ModelInstance *)instance;
    fmi2CallbackLogger logger = (fmi2CallbackLogger)comp->hostLogger;
    char escaped[MODEL_MSG_MAX];
    size_t i, k = 0;
    if (logger == NULL)
        return;
    for (i = 0; text[i] && k + 2 < sizeof escaped; i++) {
        if (text[i] == '%')
            escaped[k++] = '%';
        escaped[k++] = text[i];
    }
    escaped[k] = '\0';
    logger(comp->hostEnvironment, comp->instanceName, (fmi2Status)status, category, escaped);
}

#define CHECK(f, mask)                                                  \
    do {                                                                \
        if (c == NULL)                                                  \
            return fmi2Error;                                           \
        if (!allowedIn(S, f, (mask)))                                   \
            return fmi2Error;                                           \
    } while (0)

#define NOT_NULL(f, p)                                                  \
    do {                                                                \
        if ((p) == NULL) {                                              \
            logMessage(S, Error, "%s: argument %s must not be NULL", f, #p); \
            return fmi2Error;                                           \
        }                                                               \
    } while (0)

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    CHECK("fmi2SetDebugLogging", AFTER_INSTANTIATE);
    if (nCategories > 0)
        NOT_NULL("fmi2SetDebugLogging", categories);
    return (fmi2Status)setDebugLogging(S, "fmi2SetDebugLogging", loggingOn, nCategories, categories);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    fmi2CallbackLogger logger = functions ? functions->logger : NULL;
    void *env = functions ? functions->componentEnvironment : NULL;
    (void)fmuResourceLocation;
    (void)visible;
    if (fmuType != fmi2CoSimulation) {
        if (logger)
            logger(env, instanceName ? instanceName : "", fmi2Error, "logStatusError",
                   "fmi2Instantiate: this FMU supports co-simulation only (fmuType fmi2CoSimulation)");
        return NULL;
    }
    return (fmi2Component)createInstance(instanceName, fmuGUID, 2, env, (void (*)(void))logger, logToHost, loggingOn);
}

void fmi2FreeInstance(fmi2Component c)
{
    freeInstance(S);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    CHECK("fmi2SetupExperiment", Instantiated);
    return (fmi2Status)setStartTime(S, "setupExperiment", startTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    CHECK("fmi2EnterInitializationMode", Instantiated);
    return (fmi2Status)enterInitialization(S);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    CHECK("fmi2ExitInitializationMode", InitializationMode);
    return (fmi2Status)exitInitialization(S);
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    CHECK("fmi2Terminate", StepMode);
    S->state = Terminated;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    CHECK("fmi2Reset", AFTER_INSTANTIATE);
    return (fmi2Status)resetInstance(S);
}

/* ------------------------------------------------------------ variables */

#define GET_SET_MASK (Instantiated | InitializationMode | StepMode | Terminated)
#define SET_MASK (Instantiated | InitializationMode | StepMode)

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    size_t i;
    CHECK("fmi2GetReal", GET_SET_MASK);
    if (nvr == 0)
        return fmi2OK;
    NOT_NULL("fmi2GetReal", vr);
    NOT_NULL("fmi2GetReal", value);
    for (i = 0; i < nvr; i++)
        if (getReal(S, vr[i], &value[i]) != OK)
            return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    size_t i;
    CHECK("fmi2GetInteger", GET_SET_MASK);
    if (nvr == 0)
        return fmi2OK;
    NOT_NULL("fmi2GetInteger", vr);
    NOT_NULL("fmi2GetInteger", value);
    for (i = 0; i < nvr; i++) {
        int v;
        if (getInteger(S, vr[i], &v, 0) != OK)
            return fmi2Error;
        value[i] = v;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    (void)value;
    CHECK("fmi2GetBoolean", GET_SET_MASK);
    if (nvr == 0)
        return fmi2OK;
    NOT_NULL("fmi2GetBoolean", vr);
    logMessage(S, Error, "this FMU has no Boolean variables");
    return fmi2Error;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    (void)value;
    CHECK("fmi2GetString", GET_SET_MASK);
    if (nvr == 0)
        return fmi2OK;
    NOT_NULL("fmi2GetString", vr);
    logMessage(S, Error, "this FMU has no String variables");
    return fmi2Error;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    size_t i;
    int phase;
    CHECK("fmi2SetReal", SET_MASK);
    if (nvr == 0)
        return fmi2OK;
    NOT_NULL("fmi2SetReal", vr);
    NOT_NULL("fmi2SetReal", value);
    for (phase = SET_LOOKUP; phase <= SET_STORE; phase++)     /* all or nothing: instance.h */
        for (i = 0; i < nvr; i++)
            if (setReal(S, vr[i], value[i], (SetPhase)phase) != OK)
                return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    size_t i;
    int phase;
    CHECK("fmi2SetInteger", SET_MASK);
    if (nvr == 0)
        return fmi2OK;
    NOT_NULL("fmi2SetInteger", vr);
    NOT_NULL("fmi2SetInteger", value);
    for (phase = SET_LOOKUP; phase <= SET_STORE; phase++)     /* all or nothing: instance.h */
        for (i = 0; i < nvr; i++)
            if (setInteger(S, vr[i], value[i], 0, (SetPhase)phase) != OK)
                return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    (void)value;
    CHECK("fmi2SetBoolean", SET_MASK);
    if (nvr == 0)
        return fmi2OK;
    NOT_NULL("fmi2SetBoolean", vr);
    logMessage(S, Error, "this FMU has no Boolean variables");
    return fmi2Error;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    (void)value;
    CHECK("fmi2SetString", SET_MASK);
    if (nvr == 0)
        return fmi2OK;
    NOT_NULL("fmi2SetString", vr);
    logMessage(S, Error, "this FMU has no String variables");
    return fmi2Error;
}

/* ------------------------------------------------------------ FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    CHECK("fmi2GetFMUstate", AFTER_INSTANTIATE);
    NOT_NULL("fmi2GetFMUstate", FMUstate);
    return (fmi2Status)getState(S, "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    CHECK("fmi2SetFMUstate", AFTER_INSTANTIATE);
    return (fmi2Status)setState(S, "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    CHECK("fmi2FreeFMUstate", AFTER_INSTANTIATE);
    return (fmi2Status)freeState(S, "fmi2FreeFMUstate", FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    (void)FMUstate;
    CHECK("fmi2SerializedFMUstateSize", AFTER_INSTANTIATE);
    NOT_NULL("fmi2SerializedFMUstateSize", size);
    *size = serializedStateSize();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    CHECK("fmi2SerializeFMUstate", AFTER_INSTANTIATE);
    return (fmi2Status)serializeState(S, "fmi2SerializeFMUstate", FMUstate,
                                      (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    CHECK("fmi2DeSerializeFMUstate", AFTER_INSTANTIATE);
    return (fmi2Status)deserializeState(S, (const unsigned char *)serializedState, size, FMUstate);
}

/* ------------------------------------------------------------ unsupported */

#define UNSUPPORTED(f)                                                       \
    do {                                                                     \
        if (c == NULL)                                                       \
            return fmi2Error;                                                \
        logMessage(S, Error, "%s is not supported: this FMU is co-simulation only, without derivatives"\
                   " or asynchronous steps", f);                            \
        return fmi2Error;                                                    \
    } while (0)

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    UNSUPPORTED("fmi2GetDirectionalDerivative");
}

fmi2Status fmi2EnterEventMode(fmi2Component c) { UNSUPPORTED("fmi2EnterEventMode"); }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo)
{
    (void)eventInfo;
    UNSUPPORTED("fmi2NewDiscreteStates");
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { UNSUPPORTED("fmi2EnterContinuousTimeMode"); }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    UNSUPPORTED("fmi2CompletedIntegratorStep");
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    (void)time;
    UNSUPPORTED("fmi2SetTime");
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    (void)x; (void)nx;
    UNSUPPORTED("fmi2SetContinuousStates");
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    (void)derivatives; (void)nx;
    UNSUPPORTED("fmi2GetDerivatives");
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    (void)eventIndicators; (void)ni;
    UNSUPPORTED("fmi2GetEventIndicators");
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    (void)x; (void)nx;
    UNSUPPORTED("fmi2GetContinuousStates");
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    (void)x_nominal; (void)nx;
    UNSUPPORTED("fmi2GetNominalsOfContinuousStates");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    UNSUPPORTED("fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    UNSUPPORTED("fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2CancelStep(fmi2Component c) { UNSUPPORTED("fmi2CancelStep"); }

/* ------------------------------------------------------------ stepping */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    if (c == NULL)
        return fmi2Error;       /* the call sequence: doStep's own refusal (instance.c) */
    return (fmi2Status)doStep(S, currentCommunicationPoint, communicationStepSize);
}

/* the step is synchronous: no status is ever pending */
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s; (void)value;
    UNSUPPORTED("fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    CHECK("fmi2GetRealStatus", AFTER_INSTANTIATE);
    NOT_NULL("fmi2GetRealStatus", value);
    if (s == fmi2LastSuccessfulTime) {
        *value = S->time;
        return fmi2OK;
    }
    UNSUPPORTED("fmi2GetRealStatus (other than fmi2LastSuccessfulTime)");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s; (void)value;
    UNSUPPORTED("fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    CHECK("fmi2GetBooleanStatus", AFTER_INSTANTIATE);
    NOT_NULL("fmi2GetBooleanStatus", value);
    if (s == fmi2Terminated) {
        *value = fmi2False;
        return fmi2OK;
    }
    UNSUPPORTED("fmi2GetBooleanStatus (other than fmi2Terminated)");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s; (void)value;
    UNSUPPORTED("fmi2GetStringStatus");
}

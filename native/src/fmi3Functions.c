/* FMI 3.0 co-simulation API over instance.c. Each function checks its arguments
 * and the call sequence, then calls the version-neutral glue. Every fmi3 function
 * the standard declares is defined: Float64, Int32 and (for the Enumerations)
 * Int64 access; the rest (other types, model exchange, scheduled execution, clocks,
 * derivatives, event mode) return fmi3Error with a log line. */

#include "fmi3Functions.h"
#include "instance.h"

#define S ((ModelInstance *)instance)
#define AFTER_INSTANTIATE (Instantiated | InitializationMode | StepMode | Terminated)
#define GET_MASK (Instantiated | InitializationMode | StepMode | Terminated)
#define SET_MASK (Instantiated | InitializationMode | StepMode)

/* the glue's log line to the host's fmi3LogMessageCallback (plain text) */
static void logToHost(void *inst, Status status, const char *category, const char *text)
{
    ModelInstance *comp = (ModelInstance *)inst;
    fmi3LogMessageCallback logger = (fmi3LogMessageCallback)comp->hostLogger;
    if (logger != NULL)
        logger(comp->hostEnvironment, (fmi3Status)status, category, text);
}

#define CHECK(f, mask)                                                  \
    do {                                                                \
        if (instance == NULL)                                           \
            return fmi3Error;                                           \
        if (!allowedIn(S, f, (mask)))                                   \
            return fmi3Error;                                           \
    } while (0)

#define NOT_NULL(f, p)                                                  \
    do {                                                                \
        if ((p) == NULL) {                                              \
            logMessage(S, Error, "%s: argument %s must not be NULL", f, #p); \
            return fmi3Error;                                           \
        }                                                               \
    } while (0)

#define SCALARS(f)                                                      \
    do {                                                                \
        if (nValueReferences == 0)                                      \
            return fmi3OK;                                              \
        NOT_NULL(f, valueReferences);                                   \
        NOT_NULL(f, values);                                            \
        if (nValues != nValueReferences) {                              \
            logMessage(S, Error, "%s: %lu values for %lu value references (every variable is a scalar)", \
                       f, (unsigned long)nValues, (unsigned long)nValueReferences); \
            return fmi3Error;                                           \
        }                                                               \
    } while (0)

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    CHECK("fmi3SetDebugLogging", AFTER_INSTANTIATE);
    if (nCategories > 0)
        NOT_NULL("fmi3SetDebugLogging", categories);
    return (fmi3Status)setDebugLogging(S, "fmi3SetDebugLogging", loggingOn, nCategories, categories);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    if (eventModeUsed) {
        if (logMessage)
            logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                       "fmi3InstantiateCoSimulation: this FMU has no event mode (eventModeUsed must be false)");
        return NULL;
    }
    return (fmi3Instance)createInstance(instanceName, instantiationToken, 3, instanceEnvironment,
                                        (void (*)(void))logMessage, logToHost, loggingOn);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateModelExchange: this FMU supports co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: this FMU supports co-simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    freeInstance(S);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    CHECK("fmi3EnterInitializationMode", Instantiated);
    if (setStartTime(S, "enterInitializationMode", startTime) != OK)
        return fmi3Error;
    return (fmi3Status)enterInitialization(S);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    CHECK("fmi3ExitInitializationMode", InitializationMode);
    return (fmi3Status)exitInitialization(S);
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    CHECK("fmi3Terminate", StepMode);
    S->state = Terminated;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    CHECK("fmi3Reset", AFTER_INSTANTIATE);
    return (fmi3Status)resetInstance(S);
}

/* ------------------------------------------------------------ variables */

/* each type the variables have, in one shape (the Reference-FMUs' GET_VARIABLES /
 * SET_VARIABLES): get##T(comp, vr, &value) and set##T(comp, vr, value, phase) over
 * instance.c; Int64 is the Enumerations' type (FMI 3.0 sets and gets them as Int64) */
static Status getFloat64(ModelInstance *comp, unsigned vr, fmi3Float64 *value)
{
    return getReal(comp, vr, value);
}

static Status setFloat64(ModelInstance *comp, unsigned vr, fmi3Float64 value, SetPhase phase)
{
    return setReal(comp, vr, value, phase);
}

static Status getInt32(ModelInstance *comp, unsigned vr, fmi3Int32 *value)
{
    int v;
    Status s = getInteger(comp, vr, &v, 0);
    if (s == OK)
        *value = v;
    return s;
}

static Status setInt32(ModelInstance *comp, unsigned vr, fmi3Int32 value, SetPhase phase)
{
    return setInteger(comp, vr, value, 0, phase);
}

static Status getInt64(ModelInstance *comp, unsigned vr, fmi3Int64 *value)
{
    int v;
    Status s = getInteger(comp, vr, &v, 1);
    if (s == OK)
        *value = v;
    return s;
}

static Status setInt64(ModelInstance *comp, unsigned vr, fmi3Int64 value, SetPhase phase)
{
    return setInteger(comp, vr, (long long)value, 1, phase);
}

/* fmi3Get<T> and fmi3Set<T> of a type the variables have; a set is all or nothing
 * (instance.h SetPhase) */
#define ACCESSORS(T)                                                                             \
    fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],    \
                          size_t nValueReferences, fmi3##T values[], size_t nValues)             \
    {                                                                                            \
        size_t i;                                                                                \
        CHECK("fmi3Get" #T, GET_MASK);                                                           \
        SCALARS("fmi3Get" #T);                                                                   \
        for (i = 0; i < nValueReferences; i++)                                                   \
            if (get##T(S, valueReferences[i], &values[i]) != OK)                                 \
                return fmi3Error;                                                                \
        return fmi3OK;                                                                           \
    }                                                                                            \
    fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],    \
                          size_t nValueReferences, const fmi3##T values[], size_t nValues)       \
    {                                                                                            \
        size_t i;                                                                                \
        int phase;                                                                               \
        CHECK("fmi3Set" #T, SET_MASK);                                                           \
        SCALARS("fmi3Set" #T);                                                                   \
        for (phase = SET_LOOKUP; phase <= SET_STORE; phase++)                                    \
            for (i = 0; i < nValueReferences; i++)                                               \
                if (set##T(S, valueReferences[i], values[i], (SetPhase)phase) != OK)             \
                    return fmi3Error;                                                            \
        return fmi3OK;                                                                           \
    }

ACCESSORS(Float64)
ACCESSORS(Int32)
ACCESSORS(Int64)

/* every other type: no variable has it */
#define NO_TYPE(f, T)                                                   \
    do {                                                                \
        CHECK(f, GET_MASK);                                             \
        if (nValueReferences == 0)                                      \
            return fmi3OK;                                              \
        NOT_NULL(f, valueReferences);                                   \
        logMessage(S, Error, "%s: no variable is of type " T " (value reference %u)", f, \
                   (unsigned)valueReferences[0]);                       \
        return fmi3Error;                                               \
    } while (0)

#if defined(__GNUC__)
#pragma GCC diagnostic ignored "-Wunused-parameter"
#endif

/* fmi3Get<T> and fmi3Set<T> of a type no variable has */
#define NO_ACCESSORS(T)                                                                          \
    fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],    \
                          size_t nValueReferences, fmi3##T values[], size_t nValues)             \
    {                                                                                            \
        NO_TYPE("fmi3Get" #T, #T);                                                               \
    }                                                                                            \
    fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],    \
                          size_t nValueReferences, const fmi3##T values[], size_t nValues)       \
    {                                                                                            \
        NO_TYPE("fmi3Set" #T, #T);                                                               \
    }

NO_ACCESSORS(Float32)
NO_ACCESSORS(Int8)
NO_ACCESSORS(UInt8)
NO_ACCESSORS(Int16)
NO_ACCESSORS(UInt16)
NO_ACCESSORS(UInt32)
NO_ACCESSORS(UInt64)
NO_ACCESSORS(Boolean)
NO_ACCESSORS(String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    NO_TYPE("fmi3GetBinary", "Binary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[], const fmi3Binary values[],
                         size_t nValues)
{
    NO_TYPE("fmi3SetBinary", "Binary");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[])
{
    NO_TYPE("fmi3GetClock", "Clock");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[])
{
    NO_TYPE("fmi3SetClock", "Clock");
}

/* ------------------------------------------------------------ FMU state */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    CHECK("fmi3GetFMUState", AFTER_INSTANTIATE);
    NOT_NULL("fmi3GetFMUState", FMUState);
    return (fmi3Status)getState(S, "fmi3GetFMUState", FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    CHECK("fmi3SetFMUState", AFTER_INSTANTIATE);
    return (fmi3Status)setState(S, "fmi3SetFMUState", FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    CHECK("fmi3FreeFMUState", AFTER_INSTANTIATE);
    return (fmi3Status)freeState(S, "fmi3FreeFMUState", FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    CHECK("fmi3SerializedFMUStateSize", AFTER_INSTANTIATE);
    NOT_NULL("fmi3SerializedFMUStateSize", size);
    *size = serializedStateSize();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size)
{
    CHECK("fmi3SerializeFMUState", AFTER_INSTANTIATE);
    return (fmi3Status)serializeState(S, "fmi3SerializeFMUState", FMUState,
                                      (unsigned char *)serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState)
{
    CHECK("fmi3DeserializeFMUState", AFTER_INSTANTIATE);
    return (fmi3Status)deserializeState(S, (const unsigned char *)serializedState, size, FMUState);
}

/* ------------------------------------------------------------ stepping */

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    Status s;
    if (instance == NULL)
        return fmi3Error;       /* the call sequence: doStep's own refusal (instance.c) */
    s = doStep(S, currentCommunicationPoint, communicationStepSize);
    if (eventHandlingNeeded)
        *eventHandlingNeeded = fmi3False;
    if (terminateSimulation)
        *terminateSimulation = fmi3False;
    if (earlyReturn)
        *earlyReturn = fmi3False;
    if (lastSuccessfulTime)
        *lastSuccessfulTime = S->time;
    return (fmi3Status)s;
}

/* ------------------------------------------------------------ unsupported */

#define UNSUPPORTED(f)                                                                      \
    do {                                                                                    \
        if (instance == NULL)                                                               \
            return fmi3Error;                                                               \
        logMessage(S, Error, "%s is not supported: this FMU is co-simulation only, without event" \
                   " mode, clocks or derivatives", f);                                      \
        return fmi3Error;                                                                   \
    } while (0)

fmi3Status fmi3EnterEventMode(fmi3Instance instance) { UNSUPPORTED("fmi3EnterEventMode"); }
fmi3Status fmi3EnterStepMode(fmi3Instance instance) { UNSUPPORTED("fmi3EnterStepMode"); }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) { UNSUPPORTED("fmi3EnterConfigurationMode"); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) { UNSUPPORTED("fmi3ExitConfigurationMode"); }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) { UNSUPPORTED("fmi3EvaluateDiscreteStates"); }
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { UNSUPPORTED("fmi3EnterContinuousTimeMode"); }

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    UNSUPPORTED("fmi3GetNumberOfVariableDependencies (the model description lists them)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies)
{
    UNSUPPORTED("fmi3GetVariableDependencies (the model description lists them)");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                        const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                        size_t nSensitivity)
{
    UNSUPPORTED("fmi3GetDirectionalDerivative");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                    const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                    size_t nSensitivity)
{
    UNSUPPORTED("fmi3GetAdjointDerivative");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    UNSUPPORTED("fmi3GetIntervalDecimal");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[])
{
    UNSUPPORTED("fmi3GetIntervalFraction");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    UNSUPPORTED("fmi3GetShiftDecimal");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[])
{
    UNSUPPORTED("fmi3GetShiftFraction");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    UNSUPPORTED("fmi3SetIntervalDecimal");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    UNSUPPORTED("fmi3SetIntervalFraction");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    UNSUPPORTED("fmi3SetShiftDecimal");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    UNSUPPORTED("fmi3SetShiftFraction");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    UNSUPPORTED("fmi3UpdateDiscreteStates");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    UNSUPPORTED("fmi3CompletedIntegratorStep");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) { UNSUPPORTED("fmi3SetTime"); }

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    UNSUPPORTED("fmi3SetContinuousStates");
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    UNSUPPORTED("fmi3GetContinuousStateDerivatives");
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators)
{
    UNSUPPORTED("fmi3GetEventIndicators");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates)
{
    UNSUPPORTED("fmi3GetContinuousStates");
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates)
{
    UNSUPPORTED("fmi3GetNominalsOfContinuousStates");
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    UNSUPPORTED("fmi3GetNumberOfEventIndicators");
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    UNSUPPORTED("fmi3GetNumberOfContinuousStates");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues)
{
    UNSUPPORTED("fmi3GetOutputDerivatives");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    UNSUPPORTED("fmi3ActivateModelPartition");
}

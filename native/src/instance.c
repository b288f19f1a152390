/* The FMI-version-neutral glue: see instance.h. The rules are the Python FMUs'
 * (fmu_src/fmi/slave.py, fmu_src/fmi/table.py; docs/hosts.md "Error rules"), with
 * the Reference-FMUs' way of reporting them: every refusal is an Error status
 * with a log line naming the variable, its value and the allowed range, logged
 * whatever the host's debug logging; the instance stays usable (a refused call
 * changes nothing), and freeInstance is always safe.
 */
#include <math.h>
#include <stddef.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "instance.h"
#include "guid.h"

#if !defined(MODEL_GUID)
#error guid.h must define MODEL_GUID (written by harness/native_build.py)
#endif

#define xstr(s) str(s)
#define str(s) #s
#define MODEL_NAME xstr(MODEL_IDENTIFIER)

/* ------------------------------------------------------------------ log */

void logMessage(ModelInstance *comp, Status status, const char *fmt, ...)
{
    char text[MODEL_MSG_MAX];
    const char *category;
    va_list ap;

    if (comp == NULL || comp->log == NULL)
        return;
    if (status == OK && !comp->logEvents)
        return;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    category = status >= Error ? "logStatusError" : status == Warning ? "logStatusWarning" : "logEvents";
    comp->log(comp, status, category, text);
}

const char *pyRepr(double x, char *buf, size_t size)
{
    /* CPython's float_repr: the shortest digits that read back as x; fixed
     * notation when the decimal exponent e is in -4 <= e < 16 (with ".0" when
     * there is no fraction), else d.ddde+XX */
    char tmp[40], digits[24];
    int prec, exp10, nd = 0, neg;
    const char *p;

    if (isnan(x)) {
        snprintf(buf, size, "nan");
        return buf;
    }
    if (isinf(x)) {
        snprintf(buf, size, x > 0 ? "inf" : "-inf");
        return buf;
    }
    if (x == 0.0) {
        snprintf(buf, size, signbit(x) ? "-0.0" : "0.0");
        return buf;
    }
    for (prec = 1; prec <= 17; prec++) {
        snprintf(tmp, sizeof tmp, "%.*e", prec - 1, x);
        if (strtod(tmp, NULL) == x)
            break;
    }
    neg = tmp[0] == '-';
    for (p = tmp + neg; *p && *p != 'e'; p++)
        if (*p >= '0' && *p <= '9')
            digits[nd++] = *p;
    while (nd > 1 && digits[nd - 1] == '0')
        nd--;
    digits[nd] = '\0';
    exp10 = atoi(p + 1);
    if (exp10 >= -4 && exp10 < 16) {
        char out[48];
        int k = 0, i;
        if (neg)
            out[k++] = '-';
        if (exp10 < 0) {
            out[k++] = '0';
            out[k++] = '.';
            for (i = 0; i < -exp10 - 1; i++)
                out[k++] = '0';
            for (i = 0; i < nd; i++)
                out[k++] = digits[i];
        } else {
            for (i = 0; i <= exp10; i++)
                out[k++] = i < nd ? digits[i] : '0';
            out[k++] = '.';
            if (nd > exp10 + 1)
                for (i = exp10 + 1; i < nd; i++)
                    out[k++] = digits[i];
            else
                out[k++] = '0';
        }
        out[k] = '\0';
        snprintf(buf, size, "%s", out);
    } else {
        snprintf(buf, size, "%s%c%s%s%se%c%02d", neg ? "-" : "", digits[0], nd > 1 ? "." : "",
                 nd > 1 ? digits + 1 : "", "", exp10 < 0 ? '-' : '+', exp10 < 0 ? -exp10 : exp10);
    }
    return buf;
}

/* ------------------------------------------------------------- variables */

const VariableInfo *findVariable(unsigned vr)
{
    return vr < modelVariableCount ? &modelVariables[vr] : NULL;
}

static double *realAt(ModelInstance *comp, const VariableInfo *v)
{
    return (double *)((char *)&comp->modelData + v->offset);
}

static int *intAt(ModelInstance *comp, const VariableInfo *v)
{
    return (int *)((char *)&comp->modelData + v->offset);
}

/* the variable vr for a set or get of kind (asEnumeration: FMI 3.0 Enumeration
 * access); NULL after logging why (PhysicsSlave._lookup) */
static const VariableInfo *lookup(ModelInstance *comp, unsigned vr, VariableKind kind, int asEnumeration,
                                  int setting)
{
    const VariableInfo *v = findVariable(vr);
    if (v == NULL || v->kind != kind) {
        /* word for word the Python's "is not a {kind.__name__} variable" */
        logMessage(comp, Error, "value reference %u is not a %s variable of %s", vr,
                   kind == KIND_REAL ? "Real" : "Integer", MODEL_NAME);
        return NULL;
    }
    if (comp->fmiVersion == 3 && kind == KIND_INTEGER && v->enumeration != asEnumeration) {
        logMessage(comp, Error, "%s (value reference %u) is %s: use fmi3%sInt%s", v->name, vr,
                   v->enumeration ? "an Enumeration" : "an Int32", setting ? "Set" : "Get",
                   v->enumeration ? "64" : "32");
        return NULL;
    }
    return v;
}

/* PhysicsSlave._check_settable: parameters before the end of initialisation, inputs
 * always */
static Status settable(ModelInstance *comp, const VariableInfo *v, double x)
{
    char value[40];
    if (v->causality == CAUSALITY_OUTPUT || v->causality == CAUSALITY_CALCULATED) {
        logMessage(comp, Error, "%s is an %s and cannot be set", v->name,
                   v->causality == CAUSALITY_OUTPUT ? "output" : "calculatedParameter");
        return Error;
    }
    if (v->causality == CAUSALITY_PARAMETER && !(comp->state & (Instantiated | InitializationMode))) {
        if (v->kind == KIND_REAL)
            pyRepr(x, value, sizeof value);
        else
            snprintf(value, sizeof value, "%.0f", x);
        logMessage(comp, Error, "parameter %s cannot be set after initialisation (value %s refused): set it"
                   " before exitInitializationMode, or reset", v->name, value);
        return Error;
    }
    return OK;
}

/* PhysicsSlave._set_all, one variable at a time: SET_LOOKUP (_lookup), SET_CHECK
 * (_check_settable), SET_STORE (setattr: inputs and parameters are stored as sent,
 * their ranges are checked where a status can be returned) */
Status setReal(ModelInstance *comp, unsigned vr, double value, SetPhase phase)
{
    const VariableInfo *v;
    if (phase == SET_STORE) {
        *realAt(comp, findVariable(vr)) = value;
        return OK;
    }
    v = lookup(comp, vr, KIND_REAL, 0, 1);
    if (v == NULL || (phase == SET_CHECK && settable(comp, v, value) != OK))
        return Error;
    return OK;
}

Status setInteger(ModelInstance *comp, unsigned vr, long long value, int asEnumeration, SetPhase phase)
{
    const VariableInfo *v;
    if (phase == SET_STORE) {
        *intAt(comp, findVariable(vr)) = (int)value;
        return OK;
    }
    v = lookup(comp, vr, KIND_INTEGER, asEnumeration, 1);
    if (v == NULL)
        return Error;
    if (phase == SET_CHECK) {
        if (settable(comp, v, (double)value) != OK)
            return Error;
        if (value < -2147483647LL - 1 || value > 2147483647LL) {
            char val[24], msg[256];
            snprintf(val, sizeof val, "%lld", value);
            outOfRange(msg, sizeof msg, v->name, val, v->unit, "[-2147483648, 2147483647]", "an Int32");
            logMessage(comp, Error, "%s", msg);
            return Error;
        }
    }
    return OK;
}

Status getReal(ModelInstance *comp, unsigned vr, double *value)
{
    char msg[MODEL_MSG_MAX];
    const VariableInfo *v;
#ifdef TIME_VALUE_REFERENCE
    if (comp->fmiVersion == 3 && vr == TIME_VALUE_REFERENCE) {
        *value = comp->time;
        return OK;
    }
#endif
    v = lookup(comp, vr, KIND_REAL, 0, 0);
    if (v == NULL)
        return Error;
    if (v->offset >= 0) {
        *value = *realAt(comp, v);
        return OK;
    }
    msg[0] = '\0';
    if (getOutputReal(comp, vr, value, msg, sizeof msg) != OK) {
        logMessage(comp, Error, "%s cannot be computed (%s)", v->name, msg);
        return Error;
    }
    return OK;
}

Status getInteger(ModelInstance *comp, unsigned vr, int *value, int asEnumeration)
{
    char msg[MODEL_MSG_MAX];
    const VariableInfo *v = lookup(comp, vr, KIND_INTEGER, asEnumeration, 0);
    if (v == NULL)
        return Error;
    if (v->offset >= 0) {
        *value = *intAt(comp, v);
        return OK;
    }
    msg[0] = '\0';
    if (getOutputInteger(comp, vr, value, msg, sizeof msg) != OK) {
        logMessage(comp, Error, "%s cannot be computed (%s)", v->name, msg);
        return Error;
    }
    return OK;
}

/* ------------------------------------------------------------ lifecycle */

/* ModelData zeroed, then every parameter and input at its start value (the
 * variable table's): the physics not started */
static void setStartValues(ModelInstance *comp)
{
    size_t i;
    memset(&comp->modelData, 0, sizeof comp->modelData);
    for (i = 0; i < modelVariableCount; i++) {
        const VariableInfo *v = &modelVariables[i];
        if (v->offset < 0)
            continue;
        if (v->kind == KIND_REAL)
            *realAt(comp, v) = v->start;
        else
            *intAt(comp, v) = (int)v->start;
    }
}

static const char *stateName(ModelState s)
{
    switch (s) {
    case StartAndEnd: return "start and end";
    case Instantiated: return "instantiated";
    case InitializationMode: return "initialization mode";
    case StepMode: return "step mode";
    default: return "terminated";
    }
}

int allowedIn(ModelInstance *comp, const char *f, int mask)
{
    if (comp->state & mask)
        return 1;
    logMessage(comp, Error, "%s must not be called in %s", f, stateName(comp->state));
    return 0;
}

ModelInstance *createInstance(const char *instanceName, const char *token, int fmiVersion,
                              void *hostEnvironment, void (*hostLogger)(void), LogFunction log,
                              int loggingOn)
{
    ModelInstance tmp, *comp;
    const char *name = instanceName ? instanceName : "";

    memset(&tmp, 0, sizeof tmp);
    tmp.instanceName = (char *)name;
    tmp.hostEnvironment = hostEnvironment;
    tmp.hostLogger = hostLogger;
    tmp.log = log;
    tmp.fmiVersion = fmiVersion;
    if (token == NULL || strcmp(token, MODEL_GUID) != 0) {
        logMessage(&tmp, Error, "instantiate: the GUID / instantiation token %s is not this FMU's %s (%s): the"
                   " host read another model description", token ? token : "(null)", MODEL_GUID, MODEL_NAME);
        return NULL;
    }
    comp = (ModelInstance *)calloc(1, sizeof *comp);
    if (comp != NULL)
        comp->instanceName = (char *)malloc(strlen(name) + 1);
    if (comp == NULL || comp->instanceName == NULL) {
        logMessage(&tmp, Error, "instantiate: out of memory (%lu bytes)", (unsigned long)sizeof *comp);
        free(comp);
        return NULL;
    }
    strcpy(comp->instanceName, name);
    comp->hostEnvironment = hostEnvironment;
    comp->hostLogger = hostLogger;
    comp->log = log;
    comp->logEvents = loggingOn != 0;
    comp->fmiVersion = fmiVersion;
    comp->state = Instantiated;
    setStartValues(comp);
    return comp;
}

void freeInstance(ModelInstance *comp)
{
    if (comp == NULL)
        return;
    free(comp->instanceName);
    free(comp);
}

Status resetInstance(ModelInstance *comp)
{
    comp->state = Instantiated;
    comp->startTime = 0.0;
    comp->time = 0.0;
    setStartValues(comp);
    return OK;
}

Status setDebugLogging(ModelInstance *comp, const char *f, int loggingOn, size_t n, const char *const categories[])
{
    size_t i;
    for (i = 0; i < n; i++) {
        const char *k = categories[i];
        if (k == NULL || (strcmp(k, "logEvents") && strcmp(k, "logStatusWarning") && strcmp(k, "logStatusError"))) {
            logMessage(comp, Error, "%s: unknown log category %s (this FMU has logEvents, logStatusWarning,"
                       " logStatusError)", f, k ? k : "(null)");
            return Error;
        }
    }
    comp->logEvents = loggingOn != 0;
    return OK;
}

Status setStartTime(ModelInstance *comp, const char *f, double startTime)
{
    char t[40];
    if (!isfinite(startTime)) {
        logMessage(comp, Error, "%s: start time = %s s refused: must be finite", f,
                   pyRepr(startTime, t, sizeof t));
        return Error;
    }
    comp->startTime = startTime;
    comp->time = startTime;
    return OK;
}

Status enterInitialization(ModelInstance *comp)
{
    comp->time = comp->startTime;
    comp->state = InitializationMode;
    return OK;
}

const char *rangeText(double lo, double hi, int lo_open, int hi_open, char *buf, size_t size)
{
    snprintf(buf, size, "%s%g, %g%s", lo_open || lo == -INFINITY ? "(" : "[", lo, hi,
             hi_open || hi == INFINITY ? ")" : "]");
    return buf;
}

int outOfRange(char *msg, size_t size, const char *name, const char *value, const char *unit,
               const char *range, const char *why)
{
    const int dimensionless = strcmp(unit, "1") == 0;
    return snprintf(msg, size, "%s = %s%s%s is out of range %s%s%s%s", name, value, dimensionless ? "" : " ",
                    dimensionless ? "" : unit, range, why ? " (" : "", why ? why : "", why ? ")" : "");
}

/* Param.check (fmu_src/params_table.py) of one parameter: the reason into buf, or 0 */
static int checkParameter(ModelInstance *comp, const VariableInfo *v, char *buf, size_t size)
{
    char val[40], range[80];
    double x;

    if (v->kind == KIND_INTEGER) {
        x = (double)*intAt(comp, v);
        snprintf(val, sizeof val, "%d", *intAt(comp, v));
    } else {
        x = *realAt(comp, v);
        pyRepr(x, val, sizeof val);
        if (!isfinite(x))
            return snprintf(buf, size, "%s = %s is not a finite number", v->name, val);
    }
    if (x < v->lo || (v->lo_open && x == v->lo) || x > v->hi || (v->hi_open && x == v->hi))
        return outOfRange(buf, size, v->name, val, v->unit,
                          rangeText(v->lo, v->hi, v->lo_open, v->hi_open, range, sizeof range), NULL);
    return 0;
}

Status checkInput(ModelInstance *comp, unsigned vr, char *msg, size_t msg_size)
{
    const VariableInfo *v = findVariable(vr);
    char val[40], name[80], range[80];
    double x = v->kind == KIND_REAL ? *realAt(comp, v) : (double)*intAt(comp, v);
    if (isfinite(x) && v->lo <= x && x <= v->hi)
        return OK;                    /* the common case: no formatting */
    if (v->kind == KIND_REAL)
        pyRepr(x, val, sizeof val);
    else
        snprintf(val, sizeof val, "%d", *intAt(comp, v));
    if (!isfinite(x))
        snprintf(msg, msg_size, "input %s = %s %s is not finite", v->name, val, v->unit);
    else {
        snprintf(name, sizeof name, "input %s", v->name);
        outOfRange(msg, msg_size, name, val, v->unit, rangeText(v->lo, v->hi, 0, 0, range, sizeof range),
                   v->reason);
    }
    return Error;
}

Status checkInputRanges(ModelInstance *comp, char *msg, size_t msg_size)
{
    size_t i;
    for (i = 0; i < modelVariableCount; i++)
        if (modelVariables[i].causality == CAUSALITY_INPUT && checkInput(comp, (unsigned)i, msg, msg_size) != OK)
            return Error;
    return OK;
}

/* the model's input checks (HAS_CHECK_INPUTS) or the declared ranges: 1 refused
 * (the reason in msg), else 0 */
static int modelInputsRefused(ModelInstance *comp, char *msg, size_t msg_size)
{
#ifdef HAS_CHECK_INPUTS
    return checkInputs(comp, msg, msg_size) != OK;
#else
    return checkInputRanges(comp, msg, msg_size) != OK;
#endif
}

/* envelope.violation: the first bound the state breaks, then any output that is not
 * finite, with *coupling that bound's Bound.coupling (a NaN or a non-finite output:
 * 0); 0 if the state is inside */
static int diverged(ModelInstance *comp, char *msg, size_t msg_size, int *coupling)
{
    char val[40], tmp[8];
    size_t k;
    for (k = 0; k < modelEnvelopeCount; k++) {
        const EnvelopeInfo *b = &modelEnvelope[k];
        double value, lo = b->lo, hi = b->hi;
        if (b->custom)
#ifdef HAS_ENVELOPE_ENTRY
            envelopeEntry(comp, k, &value, &lo, &hi);
#else
            value = NAN;
#endif
        else if (getOutputReal(comp, (unsigned)b->vr, &value, tmp, sizeof tmp) != OK)
            value = NAN;
        if (!(lo <= value && value <= hi)) {
            *coupling = b->coupling && !isnan(value);
            return snprintf(msg, msg_size, "%s = %s %s left its envelope [%g, %g] %s (%s)", b->name,
                            pyRepr(value, val, sizeof val), b->unit, lo, hi, b->unit, b->reason);
        }
    }
    *coupling = 0;
    for (k = 0; k < modelVariableCount; k++) {
        const VariableInfo *v = &modelVariables[k];
        double value;
        if (v->causality != CAUSALITY_OUTPUT || v->kind != KIND_REAL)
            continue;
        if (getOutputReal(comp, (unsigned)k, &value, tmp, sizeof tmp) != OK)
            value = NAN;
        if (!isfinite(value))
            return snprintf(msg, msg_size, "%s = %s %s is not finite", v->name, pyRepr(value, val, sizeof val),
                            v->unit);
    }
    return 0;
}

/* PhysicsSlave.exit_initialization_mode */
Status exitInitialization(ModelInstance *comp)
{
    char msg[MODEL_MSG_MAX], one[512];
    size_t i, used = 0;
    int coupling;

    msg[0] = '\0';
    for (i = 0; i < modelVariableCount; i++) {
        const VariableInfo *v = &modelVariables[i];
        if (v->causality != CAUSALITY_PARAMETER || !checkParameter(comp, v, one, sizeof one))
            continue;
        used += (size_t)snprintf(msg + used, used < sizeof msg ? sizeof msg - used : 0, "%s%s",
                                 used ? "; " : "", one);
        if (used >= sizeof msg)
            used = sizeof msg - 1;
    }
#ifdef HAS_CHECK_PARAMETERS
    if (used == 0 && checkParameters(comp, msg, sizeof msg) != OK)
        used = strlen(msg);
#endif
    if (used > 0) {
        logMessage(comp, Error, "parameters refused: %s", msg);
        return Error;
    }
    if (modelInputsRefused(comp, msg, sizeof msg)) {
        logMessage(comp, Error, "start values refused: %s", msg);
        return Error;
    }
    if (startModel(comp, msg, sizeof msg) != OK) {
        logMessage(comp, Error, "initialisation failed with these parameters (%s)", msg);
        return Error;
    }
    if (diverged(comp, msg, sizeof msg, &coupling)) {
        logMessage(comp, Error, "initial state refused: %s", msg);
        return Error;
    }
    comp->time = comp->startTime;
    comp->state = StepMode;
    return OK;
}

/* log each '\n'-separated text of msg at status */
static void logLines(ModelInstance *comp, Status status, char *msg)
{
    char *line = msg, *nl;
    while (*line) {
        nl = strchr(line, '\n');
        if (nl)
            *nl = '\0';
        logMessage(comp, status, "%s", line);
        if (!nl)
            break;
        line = nl + 1;
    }
}

/* fmi.slave TIME_RTOL, MAX_SUBSTEPS */
#define TIME_RTOL 1.0e-9
#define MAX_SUBSTEPS 100000

/* PhysicsSlave.check_call: why doStep(t, h) is refused before any physics, or 0 */
static int checkCall(ModelInstance *comp, double t, double h, char *msg, size_t msg_size)
{
    char a[40], b[40];
    double h_sub;
    if (comp->state != StepMode)
        return snprintf(msg, msg_size, comp->state == Terminated ? "doStep called after terminate"
                        : "doStep called before a successful exitInitializationMode");
    if (!(h > 0.0 && isfinite(h)))
        return snprintf(msg, msg_size, "communication step size = %s s refused: must be finite and > 0",
                        pyRepr(h, a, sizeof a));
    if (!(fabs(t - comp->time) <= TIME_RTOL * fmax(fabs(comp->time), h)))
        return snprintf(msg, msg_size, "communication point %s s is not the FMU's time %s s (tolerance %g of"
                        " max(|t|, h)): steps must follow each other; go back with setFMUstate or reset",
                        pyRepr(t, a, sizeof a), pyRepr(comp->time, b, sizeof b), TIME_RTOL);
#ifdef MODEL_SUBSTEP_NAME
    h_sub = modelSubstep(comp);
    if (h > MAX_SUBSTEPS * h_sub)
        return snprintf(msg, msg_size, "communication step %s s needs %.4g internal substeps of %g s (%s), more"
                        " than %d: shorten the step", pyRepr(h, a, sizeof a), ceil(h / h_sub), h_sub,
                        MODEL_SUBSTEP_NAME, MAX_SUBSTEPS);
#else
    (void)h_sub;
#endif
#ifdef MODEL_CHECK_STEP
    return modelCheckStep(comp, h, msg, msg_size);
#else
    return 0;
#endif
}

/* PhysicsSlave.do_step and _guarded_step */
Status doStep(ModelInstance *comp, double t, double h)
{
    char msg[MODEL_MSG_MAX], why[MODEL_MSG_MAX], a[40], b[40];
    ModelSnapshot snap;
    Status s;
    int coupling = 0;

    msg[0] = '\0';
    if (checkCall(comp, t, h, msg, sizeof msg) || modelInputsRefused(comp, msg, sizeof msg)) {
        logMessage(comp, Error, "doStep at t = %s s refused: %s", pyRepr(t, a, sizeof a), msg);
        return Error;
    }
    saveSnapshot(comp, &snap);
    msg[0] = why[0] = '\0';
    s = doModelStep(comp, t, h, msg, sizeof msg);
    if (s == Error) {
        snprintf(why, sizeof why, "the step failed (%s)", msg);
    } else {
#ifdef HAS_FAST_PATH
        int fast = fastPathAccepts(comp, h);
#else
        int fast = -1;
        (void)h;
#endif
        if (fast < 0)
            diverged(comp, why, sizeof why, &coupling);
        else if (fast == 0 && !diverged(comp, why, sizeof why, &coupling))
            snprintf(why, sizeof why, "the state left its envelope");   /* PhysicsSlave.refuse_step */
    }
    if (why[0]) {       /* fmi.slave._step_refusal, envelope.COUPLING_ADVICE */
        restoreSnapshot(comp, &snap);
        logMessage(comp, Error, "doStep at t = %s s over h = %s s refused: %s; the state is left as it was"
                   " before the step%s", pyRepr(t, a, sizeof a), pyRepr(h, b, sizeof b), why,
                   coupling ? " (a diverging coupling: shorten the step)" : "");
        return Error;
    }
    if (s == Warning)
        logLines(comp, Warning, msg);
    comp->time = t + h;
    return OK;
}

/* ------------------------------------------------------------ FMU state */

/* what an FMU state holds: the instance's place and the whole ModelData */
typedef struct {
    int state;
    double startTime;
    double time;
    ModelData modelData;
} SavedState;

/* serialised: a header naming the format, the model and its GUID, then the
 * SavedState bytes and their FNV-1a checksum. Readable only by the same build
 * of the same FMU (the struct's layout is the binary's). The model's scratch
 * (MODEL_SCRATCH_OFFSET/SIZE, config.h: a cache, a pure function of the rest) is
 * zero in the blob and zeroed on reading, so that equal states give equal blobs:
 * a refused step, which may fill the cache, leaves the blob bit for bit as it was,
 * and a blob read back and written again is the same bytes. */
#ifndef MODEL_SCRATCH_SIZE
#define MODEL_SCRATCH_OFFSET 0
#define MODEL_SCRATCH_SIZE 0
#endif
#define SCRATCH_AT (offsetof(SavedState, modelData) + (MODEL_SCRATCH_OFFSET))
#define STATE_MAGIC "SPEHSA-STATE"
#define STATE_FORMAT 1u
enum { H_MAGIC = 0, H_FORMAT = 16, H_PAYLOAD = 20, H_MODEL = 28, H_GUID = 92, H_CHECK = 156, HEADER_SIZE = 164 };

static uint64_t fnv1a(const unsigned char *p, size_t n)
{
    uint64_t h = 1469598103934665603ULL;
    size_t i;
    for (i = 0; i < n; i++) {
        h ^= p[i];
        h *= 1099511628211ULL;
    }
    return h;
}

/* An FMU state in memory: a header checked before anything of the state is read or
 * written, then the SavedState. A host may hand any pointer to setFMUstate,
 * getFMUstate (a state to reuse), serializeFMUstate and freeFMUstate: another FMU's
 * state, a Python FMU's object, a freed state. The magic word comes first, so that
 * only the first 8 bytes of a foreign object are read; every native FMU of this
 * project shares this header layout, so once the magic matches, the model name, the
 * GUID and the size can be read to say whose state it is. Only the SavedState is
 * serialised (the blob format does not depend on this header). */
#define LIVE_MAGIC "SPEHSAst"     /* 8 bytes, no NUL */
#define LIVE_DEAD "SPEHSAfr"      /* written over the magic when a state is freed */
typedef struct {
    char magic[8];                      /* LIVE_MAGIC */
    uint64_t size;                      /* sizeof(StateBox) of the FMU that made it */
    char model[H_GUID - H_MODEL];       /* MODEL_NAME */
    char guid[H_CHECK - H_GUID];        /* MODEL_GUID */
    SavedState saved;
} StateBox;

/* a StateBox of this model and build, initialised (the payload not) */
static StateBox *newBox(void)
{
    StateBox *b = (StateBox *)malloc(sizeof *b);
    if (b != NULL) {
        memset(b, 0, offsetof(StateBox, saved));
        memcpy(b->magic, LIVE_MAGIC, sizeof b->magic);
        b->size = sizeof *b;
        strncpy(b->model, MODEL_NAME, sizeof b->model - 1);
        strncpy(b->guid, MODEL_GUID, sizeof b->guid - 1);
    }
    return b;
}

/* 1 if state is a state this FMU (model and build) made, else 0 after logging why,
 * f the call refused and what happens to it (e.g. "the instance is unchanged") */
static int ownState(ModelInstance *comp, const char *f, const void *state, const char *unchanged)
{
    const StateBox *b = (const StateBox *)state;
    char model[sizeof b->model], guid[sizeof b->guid];

    if (memcmp(b->magic, LIVE_MAGIC, sizeof b->magic) != 0) {
        logMessage(comp, Error, "%s refused: the FMU state was not made by this FMU (it does not start with"
                   " %s: another FMU's state, a freed one or no state at all); %s", f, LIVE_MAGIC, unchanged);
        return 0;
    }
    memcpy(model, b->model, sizeof model);
    model[sizeof model - 1] = '\0';
    memcpy(guid, b->guid, sizeof guid);
    guid[sizeof guid - 1] = '\0';
    if (strcmp(model, MODEL_NAME) != 0) {
        logMessage(comp, Error, "%s refused: the FMU state was made by model '%s', not %s; %s", f, model,
                   MODEL_NAME, unchanged);
        return 0;
    }
    if (strcmp(guid, MODEL_GUID) != 0) {
        logMessage(comp, Error, "%s refused: the FMU state was made by a different build of %s (guid '%s', this"
                   " FMU '%s'); %s", f, MODEL_NAME, guid, MODEL_GUID, unchanged);
        return 0;
    }
    if (b->size != sizeof *b) {
        logMessage(comp, Error, "%s refused: the FMU state has %lu bytes, a state of this FMU has %lu; %s", f,
                   (unsigned long)b->size, (unsigned long)sizeof *b, unchanged);
        return 0;
    }
    return 1;
}

static int validInstanceState(int s)
{
    return s == Instantiated || s == InitializationMode || s == StepMode || s == Terminated;
}

Status getState(ModelInstance *comp, const char *f, void **state)
{
    StateBox *b;
    if (*state != NULL && !ownState(comp, f, *state, "the state to reuse and the instance are unchanged"))
        return Error;
    b = *state ? (StateBox *)*state : newBox();
    if (b == NULL) {
        logMessage(comp, Error, "%s: out of memory (%lu bytes)", f, (unsigned long)sizeof *b);
        return Error;
    }
    memset(&b->saved, 0, sizeof b->saved);   /* padding too, so serialised states compare */
    b->saved.state = (int)comp->state;
    b->saved.startTime = comp->startTime;
    b->saved.time = comp->time;
    memcpy(&b->saved.modelData, &comp->modelData, sizeof b->saved.modelData);
    *state = b;
    return OK;
}

Status setState(ModelInstance *comp, const char *f, const void *state)
{
    const SavedState *s;
    if (state == NULL) {
        logMessage(comp, Error, "%s refused: the FMU state is NULL; the instance is unchanged", f);
        return Error;
    }
    if (!ownState(comp, f, state, "the instance is unchanged"))
        return Error;
    s = &((const StateBox *)state)->saved;
    if (!validInstanceState(s->state)) {
        logMessage(comp, Error, "%s refused: the FMU state holds no valid instance state (%d); the instance is"
                   " unchanged", f, s->state);
        return Error;
    }
    comp->state = (ModelState)s->state;
    comp->startTime = s->startTime;
    comp->time = s->time;
    memcpy(&comp->modelData, &s->modelData, sizeof comp->modelData);
    return OK;
}

Status freeState(ModelInstance *comp, const char *f, void **state)
{
    if (state == NULL || *state == NULL)
        return OK;
    if (!ownState(comp, f, *state, "it is not freed"))
        return Error;
    /* a freed state handed back by mistake is refused while its memory is not reused */
    memcpy(((StateBox *)*state)->magic, LIVE_DEAD, sizeof LIVE_DEAD - 1);
    free(*state);
    *state = NULL;
    return OK;
}

size_t serializedStateSize(void)
{
    return HEADER_SIZE + sizeof(SavedState);
}

static void put64(unsigned char *p, uint64_t x)
{
    int i;
    for (i = 0; i < 8; i++)
        p[i] = (unsigned char)(x >> (8 * i));
}

static uint64_t get64(const unsigned char *p)
{
    uint64_t x = 0;
    int i;
    for (i = 7; i >= 0; i--)
        x = (x << 8) | p[i];
    return x;
}

Status serializeState(ModelInstance *comp, const char *f, const void *state, unsigned char *out, size_t size)
{
    if (state == NULL || out == NULL) {
        logMessage(comp, Error, "%s refused: the FMU state or the buffer is NULL", f);
        return Error;
    }
    if (!ownState(comp, f, state, "the buffer is unchanged"))
        return Error;
    if (size < serializedStateSize()) {
        logMessage(comp, Error, "%s refused: the buffer holds %lu bytes, the state needs %lu", f,
                   (unsigned long)size, (unsigned long)serializedStateSize());
        return Error;
    }
    state = &((const StateBox *)state)->saved;
    memset(out, 0, HEADER_SIZE);
    memcpy(out + H_MAGIC, STATE_MAGIC, sizeof STATE_MAGIC - 1);
    out[H_FORMAT] = (unsigned char)STATE_FORMAT;
    put64(out + H_PAYLOAD, sizeof(SavedState));
    strncpy((char *)out + H_MODEL, MODEL_NAME, H_GUID - H_MODEL - 1);
    strncpy((char *)out + H_GUID, MODEL_GUID, H_CHECK - H_GUID - 1);
    memcpy(out + HEADER_SIZE, state, sizeof(SavedState));
    memset(out + HEADER_SIZE + SCRATCH_AT, 0, MODEL_SCRATCH_SIZE);
    put64(out + H_CHECK, fnv1a(out + HEADER_SIZE, sizeof(SavedState)));
    return OK;
}

Status deserializeState(ModelInstance *comp, const unsigned char *in, size_t size, void **state)
{
    StateBox *b;
    int saved;
    const char *f = "deSerializeFMUstate refused";
    char model[H_GUID - H_MODEL], guid[H_CHECK - H_GUID];

    if (in == NULL || state == NULL) {
        logMessage(comp, Error, "%s: the buffer or the state pointer is NULL", f);
        return Error;
    }
    if (size < HEADER_SIZE || memcmp(in + H_MAGIC, STATE_MAGIC, sizeof STATE_MAGIC - 1) != 0) {
        logMessage(comp, Error, "%s: the state blob (%lu bytes) is not a valid FMU state (no %s header); the"
                   " instance is unchanged", f, (unsigned long)size, STATE_MAGIC);
        return Error;
    }
    memcpy(model, in + H_MODEL, sizeof model);
    model[sizeof model - 1] = '\0';
    memcpy(guid, in + H_GUID, sizeof guid);
    guid[sizeof guid - 1] = '\0';
    if (in[H_FORMAT] != STATE_FORMAT) {
        logMessage(comp, Error, "%s: the FMU state has format %s version %u; %s reads %s version %u; the"
                   " instance is unchanged", f, STATE_MAGIC, in[H_FORMAT], MODEL_NAME, STATE_MAGIC, STATE_FORMAT);
        return Error;
    }
    if (strcmp(model, MODEL_NAME) != 0) {
        logMessage(comp, Error, "%s: the FMU state belongs to model '%s', not %s; the instance is unchanged", f,
                   model, MODEL_NAME);
        return Error;
    }
    if (guid[0] == '\0') {
        logMessage(comp, Error, "%s: the FMU state carries no guid: it was not saved by this build of %s; the"
                   " instance is unchanged", f, MODEL_NAME);
        return Error;
    }
    if (strcmp(guid, MODEL_GUID) != 0) {
        logMessage(comp, Error, "%s: the FMU state was saved by a different build of %s (guid '%s', this FMU"
                   " '%s'); the instance is unchanged", f, MODEL_NAME, guid, MODEL_GUID);
        return Error;
    }
    if (get64(in + H_PAYLOAD) != sizeof(SavedState) || size != serializedStateSize()) {
        logMessage(comp, Error, "%s: the state blob has %lu bytes, a state of this FMU has %lu; the instance"
                   " is unchanged", f, (unsigned long)size, (unsigned long)serializedStateSize());
        return Error;
    }
    if (get64(in + H_CHECK) != fnv1a(in + HEADER_SIZE, sizeof(SavedState))) {
        logMessage(comp, Error, "%s: the state blob's checksum does not match (the bytes were changed); the"
                   " instance is unchanged", f);
        return Error;
    }
    memcpy(&saved, in + HEADER_SIZE + offsetof(SavedState, state), sizeof saved);
    if (!validInstanceState(saved)) {
        logMessage(comp, Error, "%s: the state blob holds no valid instance state (%d); the instance is"
                   " unchanged", f, saved);
        return Error;
    }
    if (*state != NULL && !ownState(comp, "deSerializeFMUstate", *state,
                                    "the state to reuse and the instance are unchanged"))
        return Error;
    /* on the heap, not the stack: a state is as large as ModelData (75 kB for SpEhsa) */
    if ((b = *state != NULL ? (StateBox *)*state : newBox()) == NULL) {
        logMessage(comp, Error, "%s: out of memory (%lu bytes)", f, (unsigned long)sizeof *b);
        return Error;
    }
    memcpy(&b->saved, in + HEADER_SIZE, sizeof b->saved);
    memset((unsigned char *)&b->saved + SCRATCH_AT, 0, MODEL_SCRATCH_SIZE);
    *state = b;
    return OK;
}

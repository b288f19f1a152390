/*
 * fmi2_host.c - a small FMI 2.0 co-simulation host (C99 + POSIX.1-2008).
 *
 * Loads <dir>/binaries/linux64/<modelIdentifier>.so from an extracted FMU,
 * instantiates it with logging on, sets parameters by value reference, drives
 * Real inputs from a CSV file (one row per communication step), calls
 * fmi2DoStep with a fixed step and writes the requested Real outputs as CSV
 * with %.17g (round-trip exact).
 *
 * Build:  gcc -std=c99 -O2 -Wall -Wextra -I<dir of fmi2Functions.h> fmi2_host.c -o fmi2_host -ldl
 *
 * Usage:  fmi2_host -d DIR -m MODEL_ID -g GUID (-h STEP_S | -n STEP_NS)
 *                   -u VR[,VR...] -c INPUTS.csv -y VR[,VR...] [-o OUT.csv]
 *                   [-r VR=REAL]... [-i VR=INT]... [-I NAME] [-R]
 *
 *   -d DIR    directory of the extracted FMU (holds modelDescription.xml)
 *   -m ID     modelIdentifier of the CoSimulation element
 *   -g GUID   guid attribute of fmiModelDescription
 *   -h STEP   fixed step in seconds: doStep(k*STEP, STEP)
 *   -n NS     fixed step in integer nanoseconds: t_k = (k*NS)/1e9 s and
 *             h_k = t_(k+1) - t_k, the time grid libcosim uses (its clock counts
 *             nanoseconds), so the doStep arguments match libcosim bit for bit
 *   -u VRS    value references of the Real inputs, in the column order of -c
 *   -c FILE   input CSV: row k holds the input values for step k (t_k to t_(k+1));
 *             row 0 is also set in initialization mode; one step per row;
 *             blank lines and lines starting with '#' are skipped; "nan" parses
 *   -y VRS    value references of the Real outputs to record after each step
 *   -o FILE   output CSV (default stdout): header "time,vr<N>,...", then one row
 *             per step: t_(k+1) and the outputs read after that step
 *   -r VR=X   set a Real variable (parameter or input start) in initialization mode
 *   -i VR=N   set an Integer variable (parameter) in initialization mode
 *   -I NAME   instance name (default "fmi2_host")
 *   -R        print log messages verbatim instead of as printf formats (FMI 2.0
 *             makes the message a format; pythonfmu passes plain text as the
 *             format, so a '%' in its text would be misread without -R)
 *
 * Exit status: 0 success, 1 bad usage or input file, 2 the FMU could not be
 * loaded, 3 an FMI call returned a status worse than fmi2Warning (the message
 * names the call; the FMU's own log lines precede it on stderr).
 *
 * A pythonfmu FMU links against libpython without naming it as a dependency:
 * on Linux run this host with LD_PRELOAD=<libpython3.X.so> (see docs/hosts.md).
 */
#define _XOPEN_SOURCE 700   /* POSIX.1-2008 with XSI: dlopen, getline, getopt, realpath */

#include <errno.h>
#include <limits.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

/* The same host builds for Windows (x86_64-w64-mingw32-gcc; tests/test_native_fmu.py
 * runs it under wine): the few POSIX calls it uses, over the Win32 API. */
#ifdef _WIN32
#include <windows.h>
#define BINARIES "/binaries/win64/"
#define LIBRARY_SUFFIX ".dll"
#define RTLD_NOW 0
#define RTLD_LOCAL 0
static void *dlopen(const char *path, int flags)
{
    (void)flags;
    return (void *)LoadLibraryA(path);
}
static void *dlsym(void *lib, const char *name)
{
    FARPROC f = GetProcAddress((HMODULE)lib, name);
    void *p;
    memcpy(&p, &f, sizeof p);
    return p;
}
static const char *dlerror(void) { return NULL; }
static char *realpath(const char *path, char *resolved)
{
    (void)resolved;
    return _fullpath(NULL, path, 0);
}
static ssize_t getline(char **line, size_t *cap, FILE *f)
{
    size_t n = 0;
    int c;
    while ((c = fgetc(f)) != EOF) {
        if (n + 2 > *cap) {
            *cap = *cap ? 2 * *cap : 256;
            *line = realloc(*line, *cap);
            if (*line == NULL)
                return -1;
        }
        (*line)[n++] = (char)c;
        if (c == '\n')
            break;
    }
    if (n == 0)
        return -1;
    (*line)[n] = '\0';
    return (ssize_t)n;
}
#else
#include <dlfcn.h>
#define BINARIES "/binaries/linux64/"
#define LIBRARY_SUFFIX ".so"
#endif

enum { EXIT_USAGE = 1, EXIT_LOAD = 2, EXIT_FMI = 3 };

/* ------------------------------------------------------------------ logging */

struct log_env {
    int raw;               /* -R: print messages verbatim */
    unsigned long count;   /* messages received */
};

static const char *status_name(fmi2Status s)
{
    switch (s) {
    case fmi2OK:      return "fmi2OK";
    case fmi2Warning: return "fmi2Warning";
    case fmi2Discard: return "fmi2Discard";
    case fmi2Error:   return "fmi2Error";
    case fmi2Fatal:   return "fmi2Fatal";
    case fmi2Pending: return "fmi2Pending";
    }
    return "fmi2Status(?)";
}

/*
 * The FMI logger: `message` is a printf format whose arguments follow. It is
 * formatted with vsnprintf into a bounded buffer (a heap buffer when longer),
 * never with a format the host builds; NULL strings are tolerated.
 */
static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    struct log_env *le = (struct log_env *)env;
    char buf[1024];
    char *heap = NULL;
    const char *text = buf;

    if (message == NULL) {
        text = "(no message)";
    } else if (le != NULL && le->raw) {
        text = message;
    } else {
        va_list ap, ap2;
        int n;
        va_start(ap, message);
        va_copy(ap2, ap);
        n = vsnprintf(buf, sizeof buf, message, ap);
        if (n < 0) {
            text = message;                      /* unformattable: show it as is */
        } else if ((size_t)n >= sizeof buf) {    /* longer than buf: format again */
            heap = malloc((size_t)n + 1);
            if (heap != NULL && vsnprintf(heap, (size_t)n + 1, message, ap2) >= 0)
                text = heap;                     /* else keep the truncated buf */
        }
        va_end(ap2);
        va_end(ap);
    }
    fprintf(stderr, "[%s] %s %s: %s\n", instance ? instance : "?", status_name(status),
            category ? category : "-", text);
    fflush(stderr);
    free(heap);
    if (le != NULL)
        le->count++;
}

/* -------------------------------------------------------------- arguments */

static void die_usage(const char *msg, const char *arg)
{
    fprintf(stderr, "fmi2_host: %s%s%s\n", msg, arg ? ": " : "", arg ? arg : "");
    fprintf(stderr, "usage: fmi2_host -d DIR -m MODEL_ID -g GUID (-h STEP_S | -n STEP_NS)\n"
                    "                 -u VR[,VR...] -c INPUTS.csv -y VR[,VR...] [-o OUT.csv]\n"
                    "                 [-r VR=REAL]... [-i VR=INT]... [-I NAME] [-R]\n");
    exit(EXIT_USAGE);
}

static void *xrealloc(void *p, size_t n)
{
    void *q = realloc(p, n ? n : 1);
    if (q == NULL) {
        fprintf(stderr, "fmi2_host: out of memory\n");
        exit(EXIT_USAGE);
    }
    return q;
}

static int parse_vr(const char *s, char **end, fmi2ValueReference *vr)
{
    unsigned long v;
    if (*s < '0' || *s > '9')
        return 0;
    errno = 0;
    v = strtoul(s, end, 10);
    if (errno != 0 || v > 0xFFFFFFFFUL)
        return 0;
    *vr = (fmi2ValueReference)v;
    return 1;
}

/* "1,2,3" -> array of value references */
static size_t parse_vr_list(const char *s, fmi2ValueReference **out)
{
    size_t n = 0;
    fmi2ValueReference *vrs = NULL;
    for (;;) {
        char *end;
        fmi2ValueReference vr;
        if (!parse_vr(s, &end, &vr) || (*end != ',' && *end != '\0'))
            die_usage("bad value-reference list", s);
        vrs = xrealloc(vrs, (n + 1) * sizeof *vrs);
        vrs[n++] = vr;
        if (*end == '\0')
            break;
        s = end + 1;
    }
    *out = vrs;
    return n;
}

static int parse_double(const char *s, char **end, double *x)
{
    *x = strtod(s, end);   /* accepts nan, inf; ERANGE underflow is a valid result */
    return *end != s;
}

struct real_set { size_t n; fmi2ValueReference *vr; fmi2Real *val; };
struct int_set  { size_t n; fmi2ValueReference *vr; fmi2Integer *val; };

static void add_real(struct real_set *rs, const char *arg)
{
    char *end;
    fmi2ValueReference vr;
    double x;
    if (!parse_vr(arg, &end, &vr) || *end != '=' || !parse_double(end + 1, &end, &x) || *end)
        die_usage("expected -r VR=REAL", arg);
    rs->vr = xrealloc(rs->vr, (rs->n + 1) * sizeof *rs->vr);
    rs->val = xrealloc(rs->val, (rs->n + 1) * sizeof *rs->val);
    rs->vr[rs->n] = vr;
    rs->val[rs->n++] = x;
}

static void add_int(struct int_set *is, const char *arg)
{
    char *end;
    fmi2ValueReference vr;
    long v;
    if (!parse_vr(arg, &end, &vr) || *end != '=')
        die_usage("expected -i VR=INT", arg);
    errno = 0;
    v = strtol(end + 1, &end, 10);
    if (errno != 0 || *end || end == strchr(arg, '=') + 1 || v < INT_MIN || v > INT_MAX)
        die_usage("expected -i VR=INT", arg);
    is->vr = xrealloc(is->vr, (is->n + 1) * sizeof *is->vr);
    is->val = xrealloc(is->val, (is->n + 1) * sizeof *is->val);
    is->vr[is->n] = vr;
    is->val[is->n++] = (fmi2Integer)v;
}

/* Reads the input CSV: returns the number of rows; *rows holds rows*ncol values. */
static size_t read_inputs(const char *path, size_t ncol, double **rows)
{
    FILE *f = fopen(path, "r");
    char *line = NULL;
    size_t cap = 0, n = 0;
    unsigned long lineno = 0;
    double *v = NULL;
    if (f == NULL) {
        fprintf(stderr, "fmi2_host: cannot open %s: %s\n", path, strerror(errno));
        exit(EXIT_USAGE);
    }
    while (getline(&line, &cap, f) != -1) {
        char *p = line;
        size_t j;
        lineno++;
        while (*p == ' ' || *p == '\t')
            p++;
        if (*p == '#' || *p == '\n' || *p == '\r' || *p == '\0')
            continue;
        v = xrealloc(v, (n + 1) * ncol * sizeof *v);
        for (j = 0; j < ncol; j++) {
            char *end;
            if (!parse_double(p, &end, &v[n * ncol + j])) {
                fprintf(stderr, "fmi2_host: %s:%lu: column %zu is not a number\n", path, lineno, j + 1);
                exit(EXIT_USAGE);
            }
            while (*end == ' ' || *end == '\t')
                end++;
            if (j + 1 < ncol && *end != ',') {
                fprintf(stderr, "fmi2_host: %s:%lu: expected %zu columns\n", path, lineno, ncol);
                exit(EXIT_USAGE);
            }
            if (j + 1 == ncol && *end != '\n' && *end != '\r' && *end != '\0') {
                fprintf(stderr, "fmi2_host: %s:%lu: more than %zu columns\n", path, lineno, ncol);
                exit(EXIT_USAGE);
            }
            p = end + 1;
        }
        n++;
    }
    if (ferror(f)) {
        fprintf(stderr, "fmi2_host: error reading %s\n", path);
        exit(EXIT_USAGE);
    }
    free(line);
    fclose(f);
    *rows = v;
    return n;
}

/* "file://" + percent-encoded absolute path + "/resources" (RFC 3986, as FMPy does) */
static char *resource_uri(const char *dir)
{
    char *abs = realpath(dir, NULL);
    const char *suffix = "/resources";
    char *uri, *q;
    const char *p;
    if (abs == NULL) {
        fprintf(stderr, "fmi2_host: FMU directory %s: %s\n", dir, strerror(errno));
        exit(EXIT_LOAD);
    }
    uri = xrealloc(NULL, strlen("file://") + 3 * strlen(abs) + strlen(suffix) + 1);
    q = uri + sprintf(uri, "file://");
    for (p = abs; *p; p++) {
        unsigned char c = (unsigned char)*p;
        if ((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
            c == '-' || c == '.' || c == '_' || c == '~' || c == '/')
            *q++ = (char)c;
        else
            q += sprintf(q, "%%%02X", c);
    }
    strcpy(q, suffix);
    free(abs);
    return uri;
}

/* ------------------------------------------------------------------- FMI */

struct fmi2_api {
    fmi2GetVersionTYPE *GetVersion;
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2TerminateTYPE *Terminate;
    fmi2SetRealTYPE *SetReal;
    fmi2SetIntegerTYPE *SetInteger;
    fmi2GetRealTYPE *GetReal;
    fmi2DoStepTYPE *DoStep;
};

static void *symbol(void *lib, const char *name)
{
    void *p;
    dlerror();
    p = dlsym(lib, name);
    if (p == NULL) {
        const char *err = dlerror();
        fprintf(stderr, "fmi2_host: the FMU does not export %s%s%s\n", name, err ? ": " : "",
                err ? err : "");
        exit(EXIT_LOAD);
    }
    return p;
}

/* object pointer -> function pointer, the POSIX dlsym idiom without a cast warning */
#define LOAD(api, lib, f) (*(void **)(&(api).f) = symbol((lib), "fmi2" #f))

static void *load_fmu(const char *dir, const char *id, struct fmi2_api *api)
{
    size_t len = strlen(dir) + strlen(BINARIES) + strlen(id) + strlen(LIBRARY_SUFFIX) + 1;
    char *path = xrealloc(NULL, len);
    void *lib;
    snprintf(path, len, "%s" BINARIES "%s" LIBRARY_SUFFIX, dir, id);
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        const char *err = dlerror();
        fprintf(stderr, "fmi2_host: cannot load %s: %s\n", path, err ? err : "?");
        if (err && (strstr(err, "undefined symbol: Py") || strstr(err, "undefined symbol: _Py")))
            fprintf(stderr, "fmi2_host: a pythonfmu FMU needs libpython loaded first: "
                            "run with LD_PRELOAD=<path to libpython3.X.so>\n");
        exit(EXIT_LOAD);
    }
    free(path);
    LOAD(*api, lib, GetVersion);
    LOAD(*api, lib, Instantiate);
    LOAD(*api, lib, FreeInstance);
    LOAD(*api, lib, SetupExperiment);
    LOAD(*api, lib, EnterInitializationMode);
    LOAD(*api, lib, ExitInitializationMode);
    LOAD(*api, lib, Terminate);
    LOAD(*api, lib, SetReal);
    LOAD(*api, lib, SetInteger);
    LOAD(*api, lib, GetReal);
    LOAD(*api, lib, DoStep);
    return lib;
}

static struct fmi2_api api;
static fmi2Component comp;

/* Reports a failed call and leaves: frees the instance unless it is fatal. */
static void check(fmi2Status s, const char *what, double t)
{
    if (s == fmi2OK || s == fmi2Warning)
        return;
    fprintf(stderr, "fmi2_host: %s at t = %.17g s returned %s\n", what, t, status_name(s));
    if (s != fmi2Fatal && comp != NULL)
        api.FreeInstance(comp);   /* allowed after fmi2Error and fmi2Discard */
    exit(EXIT_FMI);
}

/* ------------------------------------------------------------------- main */

int main(int argc, char **argv)
{
    const char *dir = NULL, *id = NULL, *guid = NULL, *in_path = NULL, *out_path = NULL;
    const char *name = "fmi2_host";
    double step_s = 0.0;
    long long step_ns = 0;
    struct real_set reals = {0, NULL, NULL};
    struct int_set ints = {0, NULL, NULL};
    fmi2ValueReference *in_vr = NULL, *out_vr = NULL;
    size_t n_in = 0, n_out = 0, n_rows, k, j;
    double *rows = NULL, *y;
    struct log_env le = {0, 0};
    fmi2CallbackFunctions cb;
    char *uri, *end;
    const char *version;
    FILE *out = stdout;
    double t_stop;
    int opt;

    while ((opt = getopt(argc, argv, "d:m:g:h:n:u:c:y:o:r:i:I:R")) != -1) {
        switch (opt) {
        case 'd': dir = optarg; break;
        case 'm': id = optarg; break;
        case 'g': guid = optarg; break;
        case 'h':
            if (!parse_double(optarg, &end, &step_s) || *end || !(step_s > 0.0 && step_s < 1e300))
                die_usage("-h needs a finite step > 0 in seconds", optarg);
            break;
        case 'n':
            errno = 0;
            step_ns = strtoll(optarg, &end, 10);
            if (errno || *end || end == optarg || step_ns <= 0)
                die_usage("-n needs an integer step > 0 in nanoseconds", optarg);
            break;
        case 'u': n_in = parse_vr_list(optarg, &in_vr); break;
        case 'c': in_path = optarg; break;
        case 'y': n_out = parse_vr_list(optarg, &out_vr); break;
        case 'o': out_path = optarg; break;
        case 'r': add_real(&reals, optarg); break;
        case 'i': add_int(&ints, optarg); break;
        case 'I': name = optarg; break;
        case 'R': le.raw = 1; break;
        default: die_usage("unknown option", NULL);
        }
    }
    if (optind != argc)
        die_usage("unexpected argument", argv[optind]);
    if (!dir || !id || !guid)
        die_usage("-d, -m and -g are required", NULL);
    if ((step_s > 0.0) == (step_ns > 0))
        die_usage("give exactly one of -h and -n", NULL);
    if (!n_in || !in_path || !n_out)
        die_usage("-u, -c and -y are required", NULL);

    n_rows = read_inputs(in_path, n_in, &rows);
    if (n_rows == 0)
        die_usage("the input file has no rows", in_path);
    if (step_ns > 0 && (long long)n_rows > INT64_MAX / step_ns)
        die_usage("too many steps for -n", NULL);
    y = xrealloc(NULL, n_out * sizeof *y);
    if (out_path != NULL && (out = fopen(out_path, "w")) == NULL) {
        fprintf(stderr, "fmi2_host: cannot write %s: %s\n", out_path, strerror(errno));
        return EXIT_USAGE;
    }

    load_fmu(dir, id, &api);
    version = api.GetVersion();
    if (version == NULL || strncmp(version, "2.", 2) != 0) {
        fprintf(stderr, "fmi2_host: fmi2GetVersion() = %s, not 2.x\n", version ? version : "NULL");
        return EXIT_LOAD;
    }
    uri = resource_uri(dir);

    cb.logger = logger;
    cb.allocateMemory = calloc;
    cb.freeMemory = free;
    cb.stepFinished = NULL;
    cb.componentEnvironment = &le;
    comp = api.Instantiate(name, fmi2CoSimulation, guid, uri, &cb, fmi2False, fmi2True);
    if (comp == NULL) {
        fprintf(stderr, "fmi2_host: fmi2Instantiate returned NULL\n");
        return EXIT_FMI;
    }

    t_stop = step_ns > 0 ? (double)((long long)n_rows * step_ns) / 1e9 : (double)n_rows * step_s;
    check(api.SetupExperiment(comp, fmi2False, 0.0, 0.0, fmi2True, t_stop), "fmi2SetupExperiment", 0.0);
    check(api.EnterInitializationMode(comp), "fmi2EnterInitializationMode", 0.0);
    if (ints.n)
        check(api.SetInteger(comp, ints.vr, ints.n, ints.val), "fmi2SetInteger (parameters)", 0.0);
    if (reals.n)
        check(api.SetReal(comp, reals.vr, reals.n, reals.val), "fmi2SetReal (parameters)", 0.0);
    check(api.SetReal(comp, in_vr, n_in, rows), "fmi2SetReal (inputs, row 1)", 0.0);
    check(api.ExitInitializationMode(comp), "fmi2ExitInitializationMode", 0.0);

    fprintf(out, "time");
    for (j = 0; j < n_out; j++)
        fprintf(out, ",vr%lu", (unsigned long)out_vr[j]);
    fprintf(out, "\n");

    for (k = 0; k < n_rows; k++) {
        double t, h, t_next;
        if (step_ns > 0) {
            t = (double)((long long)k * step_ns) / 1e9;
            t_next = (double)((long long)(k + 1) * step_ns) / 1e9;
            h = t_next - t;
        } else {
            t = (double)k * step_s;
            t_next = (double)(k + 1) * step_s;
            h = step_s;
        }
        check(api.SetReal(comp, in_vr, n_in, rows + k * n_in), "fmi2SetReal (inputs)", t);
        check(api.DoStep(comp, t, h, fmi2True), "fmi2DoStep", t);
        check(api.GetReal(comp, out_vr, n_out, y), "fmi2GetReal (outputs)", t_next);
        fprintf(out, "%.17g", t_next);
        for (j = 0; j < n_out; j++)
            fprintf(out, ",%.17g", y[j]);
        fprintf(out, "\n");
        fflush(out);   /* the rows before a failing step stay on disk */
    }

    check(api.Terminate(comp), "fmi2Terminate", t_stop);
    api.FreeInstance(comp);
    comp = NULL;
    /* The library is not dlclose'd: it embeds a Python interpreter, which must not
       be unloaded while the process may still run its exit handlers. */
    if (ferror(out) || (out != stdout && fclose(out) != 0)) {
        fprintf(stderr, "fmi2_host: error writing %s\n", out_path ? out_path : "stdout");
        return EXIT_USAGE;
    }
    fprintf(stderr, "fmi2_host: %zu steps done, %lu log messages\n", n_rows, le.count);
    free(uri);
    free(rows);
    free(y);
    free(in_vr);
    free(out_vr);
    free(reals.vr);
    free(reals.val);
    free(ints.vr);
    free(ints.val);
    return 0;
}

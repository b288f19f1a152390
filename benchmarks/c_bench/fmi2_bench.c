/*
 * fmi2_bench.c - the per-step cost of an FMI 2.0 co-simulation FMU in a plain C host.
 *
 * One step is what a host does per communication step: fmi2SetReal of the inputs,
 * fmi2DoStep(k h, h), fmi2GetReal of the outputs. The inputs are 1 Hz sines
 * (value = MEAN + AMP sin(2 pi t)). Prints the wall time per step (ns) of each of
 * ROUNDS blocks of STEPS steps (the instance runs on from block to block).
 *
 * Build:  gcc -std=c99 -O2 -I<fmpy/c-code> fmi2_bench.c -o fmi2_bench -ldl -lm
 * Usage:  fmi2_bench -d DIR -m ID -g GUID -n STEPS -k ROUNDS -u VR=MEAN:AMP[,...] -y VR[,...]
 *                    [-i VR=INT]...
 * A pythonfmu FMU needs LD_PRELOAD=<libpython>.
 */
#define _POSIX_C_SOURCE 200809L

#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    if (status >= fmi2Error)
        fprintf(stderr, "[%s] %d %s: %s\n", name, (int)status, category ? category : "-", message);
}

static void *sym(void *lib, const char *name)
{
    void *p = dlsym(lib, name);
    if (p == NULL) {
        fprintf(stderr, "fmi2_bench: no %s\n", name);
        exit(2);
    }
    return p;
}

#define LOAD(T, name) T *name = NULL; *(void **)(&name) = sym(lib, #name)

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv)
{
    const char *dir = NULL, *id = NULL, *guid = NULL;
    char *uarg = NULL, *yarg = NULL, path[4096], *tok;
    long steps = 1000, rounds = 5, k, r;
    fmi2ValueReference uvr[16], yvr[16], ivr[16];
    double mean[16], amp[16], u[16], y[16], h = 1e-3, t = 0.0;
    fmi2Integer ival[16];
    size_t nu = 0, ny = 0, ni = 0;
    int c;
    void *lib;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component s;

    while ((c = getopt(argc, argv, "d:m:g:n:k:u:y:i:")) != -1) {
        switch (c) {
        case 'd': dir = optarg; break;
        case 'm': id = optarg; break;
        case 'g': guid = optarg; break;
        case 'n': steps = atol(optarg); break;
        case 'k': rounds = atol(optarg); break;
        case 'u': uarg = optarg; break;
        case 'y': yarg = optarg; break;
        case 'i':
            if (ni < 16 && sscanf(optarg, "%u=%d", &ivr[ni], &ival[ni]) == 2)
                ni++;
            break;
        default: return 1;
        }
    }
    if (!dir || !id || !guid || !uarg || !yarg)
        return 1;
    for (tok = strtok(uarg, ","); tok && nu < 16; tok = strtok(NULL, ","))
        if (sscanf(tok, "%u=%lf:%lf", &uvr[nu], &mean[nu], &amp[nu]) == 3)
            nu++;
    for (tok = strtok(yarg, ","); tok && ny < 16; tok = strtok(NULL, ","))
        yvr[ny++] = (fmi2ValueReference)strtoul(tok, NULL, 10);
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "fmi2_bench: %s\n", dlerror());
        return 2;
    }
    {
        LOAD(fmi2InstantiateTYPE, fmi2Instantiate);
        LOAD(fmi2SetupExperimentTYPE, fmi2SetupExperiment);
        LOAD(fmi2EnterInitializationModeTYPE, fmi2EnterInitializationMode);
        LOAD(fmi2ExitInitializationModeTYPE, fmi2ExitInitializationMode);
        LOAD(fmi2SetRealTYPE, fmi2SetReal);
        LOAD(fmi2SetIntegerTYPE, fmi2SetInteger);
        LOAD(fmi2GetRealTYPE, fmi2GetReal);
        LOAD(fmi2DoStepTYPE, fmi2DoStep);
        LOAD(fmi2FreeInstanceTYPE, fmi2FreeInstance);
        snprintf(path, sizeof path, "file://%s/resources", dir);
        s = fmi2Instantiate("bench", fmi2CoSimulation, guid, path, &cb, fmi2False, fmi2False);
        if (s == NULL)
            return 3;
        fmi2SetupExperiment(s, fmi2False, 0.0, 0.0, fmi2False, 0.0);
        fmi2EnterInitializationMode(s);
        if (ni)
            fmi2SetInteger(s, ivr, ni, ival);
        for (k = 0; k < (long)nu; k++)
            u[k] = mean[k];
        fmi2SetReal(s, uvr, nu, u);
        if (fmi2ExitInitializationMode(s) > fmi2Warning)
            return 3;
        for (r = 0; r < rounds; r++) {
            double t0 = now(), sum = 0.0;
            for (k = 0; k < steps; k++) {
                size_t j;
                for (j = 0; j < nu; j++)
                    u[j] = mean[j] + amp[j] * sin(6.283185307179586 * t);
                if (fmi2SetReal(s, uvr, nu, u) > fmi2Warning || fmi2DoStep(s, t, h, fmi2True) > fmi2Warning
                    || fmi2GetReal(s, yvr, ny, y) > fmi2Warning)
                    return 3;
                sum += y[0];
                t += h;
            }
            printf("%.1f %.17g\n", 1e9 * (now() - t0) / steps, sum);
        }
        fmi2FreeInstance(s);
    }
    return 0;
}

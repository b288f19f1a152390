/*
 * embed_host.c - a C program that embeds Python itself and then runs a pythonfmu
 * FMU: the interpreter is the host's, not the FMU binary's (C99 + POSIX dlopen).
 *
 * It starts the interpreter (Py_Initialize, no command line), releases the GIL, loads
 * <dir>/binaries/linux64/<modelIdentifier>.so, instantiates it with logging on, takes
 * N_STEPS steps of 1 ms from its start values, frees the instance and, if asked,
 * finalises the interpreter before it returns from main; the C library's exit
 * handlers run after that.
 *
 * Build:  gcc -std=c99 -O1 -Wall -Wextra -I<fmi2 headers> -I<Python include dir>
 *             embed_host.c -o embed_host -L<libdir> -lpython3.X -Wl,-rpath,<libdir> -ldl
 * Usage:  embed_host DIR MODEL_ID GUID FINALIZE   (FINALIZE 1: Py_Finalize before exit)
 * Exit status: 0 success, 1 bad usage, 2 the FMU could not be loaded, 3 an FMI call
 * returned a status worse than fmi2Warning.
 */
#define _XOPEN_SOURCE 700
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2Functions.h"

enum { N_STEPS = 3 };

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    (void)category;
    fprintf(stderr, "[%s] status %d: %s\n", instance ? instance : "?", (int)status,
            message ? message : "(no message)");
}

static void *sym(void *lib, const char *name)
{
    void *p = dlsym(lib, name);
    if (p == NULL) {
        fprintf(stderr, "embed_host: %s not found\n", name);
        exit(2);
    }
    return p;
}

#define LOAD(T, name) T *name = (T *)sym(lib, #name)

int main(int argc, char **argv)
{
    char so[4096], uri[4096];
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    PyThreadState *main_state;
    void *lib;
    int k, finalize;

    if (argc != 5) {
        fprintf(stderr, "usage: embed_host DIR MODEL_ID GUID FINALIZE\n");
        return 1;
    }
    finalize = argv[4][0] == '1';
    snprintf(so, sizeof so, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    snprintf(uri, sizeof uri, "file://%s/resources", argv[1]);

    Py_Initialize();
    main_state = PyEval_SaveThread();   /* the FMU's calls take the GIL themselves */

    lib = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "embed_host: %s\n", dlerror());
        return 2;
    }
    {
        LOAD(fmi2InstantiateTYPE, fmi2Instantiate);
        LOAD(fmi2SetupExperimentTYPE, fmi2SetupExperiment);
        LOAD(fmi2EnterInitializationModeTYPE, fmi2EnterInitializationMode);
        LOAD(fmi2ExitInitializationModeTYPE, fmi2ExitInitializationMode);
        LOAD(fmi2DoStepTYPE, fmi2DoStep);
        LOAD(fmi2TerminateTYPE, fmi2Terminate);
        LOAD(fmi2FreeInstanceTYPE, fmi2FreeInstance);
        fmi2Component c = fmi2Instantiate("embed_host", fmi2CoSimulation, argv[3], uri, &cb,
                                          fmi2False, fmi2True);
        if (c == NULL) {
            fprintf(stderr, "embed_host: fmi2Instantiate returned NULL\n");
            return 3;
        }
        if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning
            || fmi2EnterInitializationMode(c) > fmi2Warning
            || fmi2ExitInitializationMode(c) > fmi2Warning)
            return 3;
        for (k = 0; k < N_STEPS; k++)
            if (fmi2DoStep(c, k * 1e-3, 1e-3, fmi2True) > fmi2Warning)
                return 3;
        if (fmi2Terminate(c) > fmi2Warning)
            return 3;
        fmi2FreeInstance(c);
    }
    if (finalize) {
        PyEval_RestoreThread(main_state);
        Py_Finalize();
    }
    fprintf(stderr, "embed_host: %d steps done, finalize %d\n", N_STEPS, finalize);
    return 0;
}

/* Trivial FMU: the benchmark's baseline, SpEhsa's interface shape without physics
 * (benchmarks/trivial/Trivial.py), on the same glue as the native FMUs, so that what
 * it costs per step is the FMI glue alone. */
#ifndef TRIVIAL_CONFIG_H
#define TRIVIAL_CONFIG_H

#include "params.h"
#include "variables.h"

#define MODEL_IDENTIFIER Trivial

/* the optional hooks of native/include/model.h this model has */
#define HAS_CHECK_INPUTS      /* checkInputs: checks beyond the declared ranges */

typedef struct {
    TrivialParams p;
    double x, v, R_load, v_bus;   /* inputs */
    double F;                     /* the physics: holds nothing but the output, 0 */
} ModelData;

typedef struct {
    double F;
} ModelSnapshot;

#endif /* TRIVIAL_CONFIG_H */

/* SpEhsa FMU: what the glue (native/src) needs to know of the model.
 *
 * ModelData is the whole simulation state, plain data (no pointers): the glue saves
 * an FMU state as a struct copy of it. Its parameter and input fields are the ones
 * variables.c (generated from fmu_src/SpEhsa.py) points at: the parameters at
 * p.<name>, each input at <name>.
 */
#ifndef SP_EHSA_CONFIG_H
#define SP_EHSA_CONFIG_H

#include <stddef.h>

#include "absorber.h"
#include "variables.h"

#define MODEL_IDENTIFIER SpEhsa

/* the optional hooks of native/include/model.h this model has */
#define HAS_CHECK_PARAMETERS  /* checkParameters: the cross checks */
#define HAS_CHECK_INPUTS      /* checkInputs: checks beyond the declared ranges */
#define HAS_FAST_PATH         /* fastPathAccepts: the slave's fast path */
#define HAS_ENVELOPE_ENTRY    /* envelopeEntry: envelope bounds from the parameters */
/* SpEhsa.check_call: a step longer than MODEL_H_REFUSE h_warn is refused (modelCheckStep) */
#define MODEL_CHECK_STEP 1
#define MODEL_H_REFUSE 10.0

typedef struct {
    SpEhsaParams p;       /* the parameters as set (fmu_src/sp_ehsa/params.py TABLE) */
    double x, v, R_load, v_bus;   /* inputs */
    int started;          /* the physics exists (Python: self.physics is not None) */
    int warned_h_warn;    /* the h_warn warning was logged (Python: warn_once "h_warn") */
    Absorber a;           /* the physics (native/sp_ehsa/absorber.h) */
} ModelData;

/* the physics' update cache: scratch, a pure function of the parameters (a result
 * never depends on what it holds), empty when zero; a serialised FMU state holds it
 * zero (native/include/model.h) */
#define MODEL_SCRATCH_OFFSET offsetof(ModelData, a.cache)
#define MODEL_SCRATCH_SIZE sizeof(AbsorberCache)

/* what a refused step puts back (SpEhsa.STATE and the warnings given) */
typedef struct {
    AbsorberState s;
    int warned_h_warn;
} ModelSnapshot;

#endif /* SP_EHSA_CONFIG_H */

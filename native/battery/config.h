/* BatteryCircuit FMU: what the glue (native/src) needs to know of the model.
 *
 * ModelData is the whole simulation state, plain data (no pointers): the glue
 * saves an FMU state as a struct copy of it. Its parameter and input fields are
 * the ones variables.c (generated from fmu_src/BatteryCircuit.py) points at:
 * the parameters at p.<name>, each input at <name>.
 */
#ifndef BATTERY_CONFIG_H
#define BATTERY_CONFIG_H

#include <stddef.h>

#include "circuit.h"
#include "variables.h"

#define MODEL_IDENTIFIER BatteryCircuit

/* the optional hooks of native/include/model.h this model has */
#define HAS_CHECK_PARAMETERS  /* checkParameters: the cross checks */

typedef struct {
    BatteryParams p;      /* the parameters as set (fmu_src/battery/params.py TABLE) */
    double i_in;          /* input: current from the bridge rectifier [A] */
    int started;          /* the physics exists (Python: self.physics is not None) */
    int warned_h_couple;  /* the coupling warning was logged (Python: warn_once "h_couple") */
    Circuit c;            /* the physics (native/battery/circuit.h) */
} ModelData;

/* the physics' update cache: scratch, a pure function of the parameters (a result
 * never depends on what it holds), empty when zero; a serialised FMU state holds it
 * zero (native/include/model.h) */
#define MODEL_SCRATCH_OFFSET offsetof(ModelData, c.cache)
#define MODEL_SCRATCH_SIZE sizeof(CircuitCache)

/* what a refused step puts back (BatteryCircuit.STATE and the warnings given) */
typedef struct {
    CircuitState s;
    int warned_h_couple;
} ModelSnapshot;

#endif /* BATTERY_CONFIG_H */

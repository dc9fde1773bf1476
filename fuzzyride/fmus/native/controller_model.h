/* SuspensionController's own state (fmi2_cs.h's MODEL_HEADER): fuzzyride/fmus/slaves/
 * suspension_controller.py in C, the law in control.c. */
#ifndef FUZZYRIDE_CONTROLLER_MODEL_H
#define FUZZYRIDE_CONTROLLER_MODEL_H

#include "control.h"

typedef struct {
    fr_controller core;
    bool has_core;
    bool dirty;          /* inputs or state changed since the outputs were evaluated */
    bool fresh[5];       /* inputs set by the host since the last step */
    double stepped[5];   /* the inputs of the last step, and of the one before */
    double before[5];
    bool has_stepped, has_before;
    double steps[2];     /* the lengths of the step before the last and of the last */
    bool extrapolated;   /* the outputs are for extrapolated inputs */
} fr_model_state;

#endif

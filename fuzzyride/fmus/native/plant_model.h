/* QuarterCarPlant's own state (fmi2_cs.h's MODEL_HEADER): fuzzyride/fmus/slaves/
 * quarter_car_plant.py in C, the physics in corner.c. */
#ifndef FUZZYRIDE_PLANT_MODEL_H
#define FUZZYRIDE_PLANT_MODEL_H

#include "corner.h"

typedef struct {
    fr_plant_constants c;
    fr_bump bump;
    fr_corner_state x;
    double sub_h;   /* the communication step whose substeps sub_n counts (0: none yet) */
    int sub_n;
    bool in_contact;
} fr_model_state;

#endif

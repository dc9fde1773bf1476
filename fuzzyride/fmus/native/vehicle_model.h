/* VehiclePlant's own state (fmi2_cs.h's MODEL_HEADER): fuzzyride/fmus/slaves/
 * vehicle_plant.py in C, the physics in vehicle.c. */
#ifndef FUZZYRIDE_VEHICLE_MODEL_H
#define FUZZYRIDE_VEHICLE_MODEL_H

#include "vehicle.h"

typedef struct {
    fr_vehicle_constants vc;
    fr_bump bumps[4];
    fr_vehicle_state x;
    double sub_h;   /* the communication step whose substeps sub_n counts (0: none yet) */
    int sub_n;
    bool in_contact[4];
    bool engaged[4];
} fr_model_state;

#endif

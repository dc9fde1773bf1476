/* The one FMI 2.0 Co-Simulation layer of the native FMUs (fmi2_cs.c), and what a model
 * gives it. A model (plant_model.c, controller_model.c, vehicle_model.c) maps the FMU's
 * variables to its physics (corner.c, control.c, vehicle.c) and knows nothing of FMI:
 * it reads its parameters and inputs from, and writes its outputs to, the arrays of
 * fr_data indexed by value reference, and implements the five hooks below.
 *
 * config.h is generated at build from the FMU's modelDescription.xml, itself generated
 * from fuzzyride/fmus/interface.py (fuzzyride/fmus/native_build.py): the model's
 * identifier and GUID, a VR_<name> value reference per variable, the table of every
 * variable (type, causality, start value) and MODEL_HEADER, the model's own header. */
#ifndef FUZZYRIDE_FMI2_CS_H
#define FUZZYRIDE_FMI2_CS_H

#include <stdbool.h>
#include <stddef.h>

typedef enum { FR_REAL, FR_INTEGER, FR_BOOLEAN } fr_type;
typedef enum { FR_PARAMETER, FR_INPUT, FR_OUTPUT } fr_causality;

typedef struct {
    const char *name;
    fr_type type;
    fr_causality causality;
    double start;
    const char *unit;
} fr_variable;

#include "config.h"

#include MODEL_HEADER

/* Everything an instance computes with: plain data, no pointer (fmi2GetFMUstate copies it,
 * fmi2SerializeFMUstate writes its bytes). */
typedef struct {
    double r[N_VARIABLES]; /* Reals by value reference */
    int i[N_VARIABLES];    /* Integers and Booleans by value reference */
    double start_time;
    double time;
    fr_model_state s;      /* the model's own (MODEL_HEADER) */
} fr_data;

/* Length of a message a hook writes (the layer logs it with status error). */
#define FR_MESSAGE 512

/* The model's hooks. Each returning int returns 0 when done, else writes why into msg. */
/* The state at instantiation and after fmi2Reset; the variables hold their start values. */
void fr_model_reset(fr_data *d);
/* fmi2ExitInitializationMode: check every parameter and input, build the constants, give
 * the outputs at start_time. */
int fr_model_exit_init(fr_data *d, char *msg);
/* fmi2DoStep from t by h [s] (the layer has checked that h is a finite number > 0). */
int fr_model_do_step(fr_data *d, double t, double h, char *msg);
/* The Real variable vr has been set (inputs: a lazily evaluated model marks it). */
void fr_model_real_set(fr_data *d, unsigned int vr);
/* Before outputs are read: bring them up to date with the inputs. */
void fr_model_outputs(fr_data *d);

extern const fr_variable fr_variables[N_VARIABLES];

/* For the models' checks: 0 if the Real vr is a finite number > 0 (sign 1), >= 0 (sign 0)
 * or any finite number (sign -1), else 1 with why in msg, naming it with its value and
 * unit (the python slaves' wording). */
int fr_refuse_real(const fr_data *d, char *msg, unsigned int vr, int sign);
/* fr_refuse_real of the n Reals from vr first on, signs[k] for the k-th */
int fr_refuse_reals(const fr_data *d, char *msg, unsigned int first, const int *signs, int n);

/* A model's check that the generated value references lie as its slave registers them
 * (runs of variables in order): the build fails otherwise. */
#define FR_CHECK(name, cond) typedef char fr_check_##name[(cond) ? 1 : -1]

#endif

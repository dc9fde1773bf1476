/* The FMI 2.0 Co-Simulation layer shared by the native FMUs (fmi2_cs.h): instantiation,
 * the state machine, get/set with the variables' types and causalities checked, doStep,
 * FMU state get/set/serialise, and logging. Every refusal is logged through the host's
 * logger with status error and names the variable, the value, the time or the state.
 * Allocation happens in fmi2Instantiate (the instance) and in fmi2GetFMUstate only. C99. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

/* config.h defines the table of variables here, once */
#define FR_DEFINE_VARIABLES

/* The table of variables and the model's hooks are this binary's own, hidden even where
 * the sources are compiled with the default visibility (fmpy compile's CMake build of
 * the source FMU): else another FMU of this family loaded into the process's global scope
 * (RTLD_GLOBAL) would lend this one its table and hooks, to run on this model's data. */
#if defined(__GNUC__)
#pragma GCC visibility push(hidden)
#endif
#include "fmi2_cs.h"
#if defined(__GNUC__)
#pragma GCC visibility pop
#endif

typedef enum {
    MODE_INSTANTIATED = 1,
    MODE_INITIALIZATION = 2,
    MODE_STEP_COMPLETE = 4,
    MODE_STEP_FAILED = 8,
    MODE_TERMINATED = 16,
    MODE_ERROR = 32
} fr_mode;

#define ANY_MODE (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP_COMPLETE \
                  | MODE_STEP_FAILED | MODE_TERMINATED | MODE_ERROR)
#define MODE_NAMES "instantiated", "initialization mode", "step complete", "step failed", \
                   "terminated", "error"

typedef struct {
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    char *name;
    bool logging;
    fr_mode mode;
    fr_data data;
} fr_instance;

/* The serialised state: a header (GUID and size check) and the data's bytes. */
#define STATE_MAGIC "fuzzyride-native-state-1"
typedef struct {
    char magic[32];
    char guid[64];
    unsigned long size;
    int mode;
} fr_state_header;

typedef struct {
    fr_mode mode;
    fr_data data;
} fr_saved_state;

static const char *mode_name(fr_mode mode)
{
    static const char *names[] = {MODE_NAMES};
    int i;
    for (i = 0; i < 6; i++)
        if ((int)mode == (1 << i))
            return names[i];
    return "?";
}

static void logf_(fr_instance *inst, fmi2Status status, const char *category,
                  const char *fmt, ...)
{
    char buf[FR_MESSAGE + 128];
    va_list args;
    if (!inst || !inst->logger)
        return;
    if (status == fmi2OK && !inst->logging)
        return;
    va_start(args, fmt);
    vsnprintf(buf, sizeof buf, fmt, args);
    va_end(args);
    inst->logger(inst->environment, inst->name, status, category, "%s", buf);
}

#define LOG_ERROR(inst, ...) logf_((inst), fmi2Error, "logStatusError", __VA_ARGS__)

/* Is the call allowed in this state? If not, log why and say so. */
static bool allowed(fr_instance *inst, const char *function, int modes)
{
    if (!inst)
        return false;
    if (inst->mode & modes)
        return true;
    LOG_ERROR(inst, "%s: not allowed in state %s", function, mode_name(inst->mode));
    return false;
}

/* An error: the instance goes to the error state (reset or free it). */
static fmi2Status fail(fr_instance *inst)
{
    inst->mode = MODE_ERROR;
    return fmi2Error;
}

static void apply_start_values(fr_data *d)
{
    unsigned int vr;
    memset(d, 0, sizeof *d);
    for (vr = 0; vr < N_VARIABLES; vr++) {
        if (fr_variables[vr].type == FR_REAL)
            d->r[vr] = fr_variables[vr].start;
        else
            d->i[vr] = (int)fr_variables[vr].start;
    }
    fr_model_reset(d);
}

int fr_refuse_real(const fr_data *d, char *msg, unsigned int vr, int sign)
{
    double v = d->r[vr];
    const char *name = fr_variables[vr].name, *unit = fr_variables[vr].unit;
    const char *space = strcmp(unit, "1") ? " " : "";
    if (strcmp(unit, "1") == 0)
        unit = "";
    if (sign > 0 && !(isfinite(v) && v > 0.0))
        snprintf(msg, FR_MESSAGE, "%s = %.17g%s%s must be a finite number > 0", name, v,
                 space, unit);
    else if (sign == 0 && !(isfinite(v) && v >= 0.0))
        snprintf(msg, FR_MESSAGE, "%s = %.17g%s%s must be a finite number >= 0", name, v,
                 space, unit);
    else if (!isfinite(v))
        snprintf(msg, FR_MESSAGE, "%s = %.17g%s%s is not finite", name, v, space, unit);
    else
        return 0;
    return 1;
}

int fr_refuse_reals(const fr_data *d, char *msg, unsigned int first, const int *signs, int n)
{
    int k;
    for (k = 0; k < n; k++)
        if (fr_refuse_real(d, msg, first + (unsigned int)k, signs[k]))
            return 1;
    return 0;
}

/* -- inquiry ------------------------------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n,
                               const fmi2String categories[])
{
    fr_instance *inst = (fr_instance *)c;
    (void)n;
    (void)categories;
    if (!allowed(inst, "fmi2SetDebugLogging", ANY_MODE))
        return fmi2Error;
    inst->logging = loggingOn ? true : false;
    return fmi2OK;
}

/* -- creation and destruction -------------------------------------------------------- */
fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    fr_instance *inst;
    fr_instance probe;
    (void)resources;
    (void)visible;
    memset(&probe, 0, sizeof probe);
    if (functions) {
        probe.logger = functions->logger;
        probe.environment = functions->componentEnvironment;
    }
    probe.name = (char *)(instanceName ? instanceName : "?");
    if (!instanceName || !*instanceName) {
        LOG_ERROR(&probe, "fmi2Instantiate: the instance name is empty");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        LOG_ERROR(&probe, "fmi2Instantiate: %s is a Co-Simulation FMU only",
                  MODEL_IDENTIFIER_STRING);
        return NULL;
    }
    if (!guid || strcmp(guid, MODEL_GUID) != 0) {
        LOG_ERROR(&probe, "fmi2Instantiate: GUID %s is not this FMU's %s",
                  guid ? guid : "(null)", MODEL_GUID);
        return NULL;
    }
    inst = (fr_instance *)calloc(1, sizeof *inst);
    if (inst)
        inst->name = (char *)malloc(strlen(instanceName) + 1);
    if (!inst || !inst->name) {
        free(inst);
        LOG_ERROR(&probe, "fmi2Instantiate: out of memory");
        return NULL;
    }
    strcpy(inst->name, instanceName);
    inst->logger = probe.logger;
    inst->environment = probe.environment;
    inst->logging = loggingOn ? true : false;
    inst->mode = MODE_INSTANTIATED;
    apply_start_values(&inst->data);
    return inst;
}

void fmi2FreeInstance(fmi2Component c)
{
    fr_instance *inst = (fr_instance *)c;
    if (!inst)
        return;
    free(inst->name);
    free(inst);
}

/* -- initialisation, termination, reset ---------------------------------------------- */
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    fr_instance *inst = (fr_instance *)c;
    (void)toleranceDefined;
    (void)tolerance;
    if (!allowed(inst, "fmi2SetupExperiment", MODE_INSTANTIATED))
        return fmi2Error;
    if (!isfinite(startTime)) {
        LOG_ERROR(inst, "fmi2SetupExperiment: start time %.17g s is not finite", startTime);
        return fail(inst);
    }
    if (stopTimeDefined && !(stopTime >= startTime)) {
        LOG_ERROR(inst, "fmi2SetupExperiment: stop time %.17g s is before the start time "
                  "%.17g s", stopTime, startTime);
        return fail(inst);
    }
    inst->data.start_time = startTime;
    inst->data.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    fr_instance *inst = (fr_instance *)c;
    if (!allowed(inst, "fmi2EnterInitializationMode", MODE_INSTANTIATED))
        return fmi2Error;
    inst->mode = MODE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    fr_instance *inst = (fr_instance *)c;
    char msg[FR_MESSAGE];
    if (!allowed(inst, "fmi2ExitInitializationMode", MODE_INITIALIZATION))
        return fmi2Error;
    msg[0] = '\0';
    if (fr_model_exit_init(&inst->data, msg)) {
        LOG_ERROR(inst, "%s refuses its parameters: %s", MODEL_IDENTIFIER_STRING, msg);
        return fail(inst);
    }
    inst->data.time = inst->data.start_time;
    inst->mode = MODE_STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    fr_instance *inst = (fr_instance *)c;
    if (!allowed(inst, "fmi2Terminate", MODE_STEP_COMPLETE | MODE_STEP_FAILED))
        return fmi2Error;
    inst->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    fr_instance *inst = (fr_instance *)c;
    if (!allowed(inst, "fmi2Reset", ANY_MODE))
        return fmi2Error;
    apply_start_values(&inst->data);
    inst->mode = MODE_INSTANTIATED;
    return fmi2OK;
}

/* -- getting and setting variables --------------------------------------------------- */
#define GET_MODES ANY_MODE /* a value may be read in every state */

static bool check_vr(fr_instance *inst, const char *function, fmi2ValueReference vr,
                     fr_type type)
{
    static const char *types[] = {"Real", "Integer", "Boolean"};
    if (vr >= N_VARIABLES) {
        LOG_ERROR(inst, "%s: no variable has value reference %u", function, vr);
        return false;
    }
    if (fr_variables[vr].type != type) {
        LOG_ERROR(inst, "%s: %s (value reference %u) is a%s %s", function,
                  fr_variables[vr].name, vr, fr_variables[vr].type == FR_INTEGER ? "n" : "",
                  types[fr_variables[vr].type]);
        return false;
    }
    return true;
}

static bool outputs_read(const fmi2ValueReference vr[], size_t nvr)
{
    size_t k;
    for (k = 0; k < nvr; k++)
        if (vr[k] < N_VARIABLES && fr_variables[vr[k]].causality == FR_OUTPUT)
            return true;
    return false;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    fr_instance *inst = (fr_instance *)c;
    size_t k;
    if (!allowed(inst, "fmi2GetReal", GET_MODES))
        return fmi2Error;
    for (k = 0; k < nvr; k++)
        if (!check_vr(inst, "fmi2GetReal", vr[k], FR_REAL))
            return fmi2Error;
    if (inst->mode != MODE_INSTANTIATED && outputs_read(vr, nvr))
        fr_model_outputs(&inst->data);
    for (k = 0; k < nvr; k++)
        value[k] = inst->data.r[vr[k]];
    return fmi2OK;
}

static fmi2Status get_int(fr_instance *inst, const char *function,
                          const fmi2ValueReference vr[], size_t nvr, int value[], fr_type type)
{
    size_t k;
    if (!allowed(inst, function, GET_MODES))
        return fmi2Error;
    for (k = 0; k < nvr; k++)
        if (!check_vr(inst, function, vr[k], type))
            return fmi2Error;
    for (k = 0; k < nvr; k++)
        value[k] = inst->data.i[vr[k]];
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    return get_int((fr_instance *)c, "fmi2GetInteger", vr, nvr, value, FR_INTEGER);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    return get_int((fr_instance *)c, "fmi2GetBoolean", vr, nvr, value, FR_BOOLEAN);
}

/* The models have no String variables: getting or setting none is fine, any is an error. */
static fmi2Status no_strings(fr_instance *inst, const char *function, int modes, size_t nvr)
{
    if (!allowed(inst, function, modes))
        return fmi2Error;
    if (nvr == 0)
        return fmi2OK;
    LOG_ERROR(inst, "%s: %s has no String variables", function, MODEL_IDENTIFIER_STRING);
    return fmi2Error;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    (void)vr;
    (void)value;
    return no_strings((fr_instance *)c, "fmi2GetString", GET_MODES, nvr);
}

/* May vr be set now? Parameters (fixed) before exitInitializationMode, inputs before it
 * and between steps; outputs never. */
static bool settable(fr_instance *inst, const char *function, fmi2ValueReference vr)
{
    const fr_variable *v = &fr_variables[vr];
    if (v->causality == FR_OUTPUT) {
        LOG_ERROR(inst, "%s: %s is an output", function, v->name);
        return false;
    }
    if (v->causality == FR_PARAMETER
        && !(inst->mode & (MODE_INSTANTIATED | MODE_INITIALIZATION))) {
        LOG_ERROR(inst, "%s: the parameter %s is fixed after initialization (state %s)",
                  function, v->name, mode_name(inst->mode));
        return false;
    }
    return true;
}

#define SET_MODES (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP_COMPLETE)

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    fr_instance *inst = (fr_instance *)c;
    size_t k;
    if (!allowed(inst, "fmi2SetReal", SET_MODES))
        return fmi2Error;
    for (k = 0; k < nvr; k++) {
        if (!check_vr(inst, "fmi2SetReal", vr[k], FR_REAL)
            || !settable(inst, "fmi2SetReal", vr[k]))
            return fmi2Error;
        if (!isfinite(value[k])) {
            const char *unit = fr_variables[vr[k]].unit;
            LOG_ERROR(inst, "fmi2SetReal: %s %s = %g%s%s at t=%.17g s is not finite",
                      fr_variables[vr[k]].causality == FR_INPUT ? "input" : "parameter",
                      fr_variables[vr[k]].name, value[k], strcmp(unit, "1") ? " " : "",
                      strcmp(unit, "1") ? unit : "", inst->data.time);
            return fail(inst);
        }
    }
    for (k = 0; k < nvr; k++) {
        inst->data.r[vr[k]] = value[k];
        fr_model_real_set(&inst->data, vr[k]);
    }
    return fmi2OK;
}

static fmi2Status set_int(fr_instance *inst, const char *function,
                          const fmi2ValueReference vr[], size_t nvr, const int value[],
                          fr_type type)
{
    size_t k;
    if (!allowed(inst, function, SET_MODES))
        return fmi2Error;
    for (k = 0; k < nvr; k++)
        if (!check_vr(inst, function, vr[k], type) || !settable(inst, function, vr[k]))
            return fmi2Error;
    for (k = 0; k < nvr; k++)
        inst->data.i[vr[k]] = type == FR_BOOLEAN ? (value[k] ? 1 : 0) : value[k];
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    return set_int((fr_instance *)c, "fmi2SetInteger", vr, nvr, value, FR_INTEGER);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    return set_int((fr_instance *)c, "fmi2SetBoolean", vr, nvr, value, FR_BOOLEAN);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    (void)vr;
    (void)value;
    return no_strings((fr_instance *)c, "fmi2SetString", SET_MODES, nvr);
}

/* -- the FMU state ------------------------------------------------------------------- */
#define STATE_MODES (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP_COMPLETE \
                     | MODE_STEP_FAILED | MODE_TERMINATED)

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    fr_instance *inst = (fr_instance *)c;
    fr_saved_state *saved;
    if (!allowed(inst, "fmi2GetFMUstate", STATE_MODES))
        return fmi2Error;
    saved = state && *state ? (fr_saved_state *)*state
                            : (fr_saved_state *)malloc(sizeof *saved);
    if (!saved) {
        LOG_ERROR(inst, "fmi2GetFMUstate: out of memory");
        return fmi2Error;
    }
    saved->mode = inst->mode;
    saved->data = inst->data;
    *state = saved;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    fr_instance *inst = (fr_instance *)c;
    const fr_saved_state *saved = (const fr_saved_state *)state;
    if (!allowed(inst, "fmi2SetFMUstate", STATE_MODES))
        return fmi2Error;
    if (!saved) {
        LOG_ERROR(inst, "fmi2SetFMUstate: no state given");
        return fmi2Error;
    }
    inst->mode = saved->mode;
    inst->data = saved->data;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    (void)c;
    if (state) {
        free(*state);
        *state = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    (void)c;
    (void)state;
    *size = sizeof(fr_state_header) + sizeof(fr_data);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[],
                                 size_t size)
{
    fr_instance *inst = (fr_instance *)c;
    const fr_saved_state *saved = (const fr_saved_state *)state;
    fr_state_header header;
    if (!inst)
        return fmi2Error;
    if (!saved || size < sizeof header + sizeof(fr_data)) {
        LOG_ERROR(inst, "fmi2SerializeFMUstate: %lu bytes given, %lu needed",
                  (unsigned long)size, (unsigned long)(sizeof header + sizeof(fr_data)));
        return fmi2Error;
    }
    memset(&header, 0, sizeof header);
    strncpy(header.magic, STATE_MAGIC, sizeof header.magic - 1);
    strncpy(header.guid, MODEL_GUID, sizeof header.guid - 1);
    header.size = (unsigned long)sizeof(fr_data);
    header.mode = (int)saved->mode;
    memcpy(bytes, &header, sizeof header);
    memcpy(bytes + sizeof header, &saved->data, sizeof(fr_data));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state)
{
    fr_instance *inst = (fr_instance *)c;
    fr_state_header header;
    fr_saved_state *saved;
    if (!inst)
        return fmi2Error;
    if (size != sizeof header + sizeof(fr_data)) {
        LOG_ERROR(inst, "fmi2DeSerializeFMUstate: %lu bytes is not a state of this FMU "
                  "(%lu)", (unsigned long)size,
                  (unsigned long)(sizeof header + sizeof(fr_data)));
        return fmi2Error;
    }
    memcpy(&header, bytes, sizeof header);
    if (strncmp(header.magic, STATE_MAGIC, sizeof header.magic) != 0
        || strncmp(header.guid, MODEL_GUID, sizeof header.guid) != 0
        || header.size != sizeof(fr_data)) {
        LOG_ERROR(inst, "fmi2DeSerializeFMUstate: the bytes are not a state of this FMU "
                  "(GUID %s)", MODEL_GUID);
        return fmi2Error;
    }
    saved = state && *state ? (fr_saved_state *)*state
                            : (fr_saved_state *)malloc(sizeof *saved);
    if (!saved) {
        LOG_ERROR(inst, "fmi2DeSerializeFMUstate: out of memory");
        return fmi2Error;
    }
    saved->mode = (fr_mode)header.mode;
    memcpy(&saved->data, bytes + sizeof header, sizeof(fr_data));
    *state = saved;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vU[],
                                        size_t nU, const fmi2ValueReference vK[], size_t nK,
                                        const fmi2Real dvK[], fmi2Real dvU[])
{
    (void)vU; (void)nU; (void)vK; (void)nK; (void)dvK; (void)dvU;
    LOG_ERROR((fr_instance *)c, "fmi2GetDirectionalDerivative: not provided "
              "(providesDirectionalDerivative is false)");
    return fmi2Error;
}

/* -- co-simulation --------------------------------------------------------------------- */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    LOG_ERROR((fr_instance *)c, "fmi2SetRealInputDerivatives: inputs are held over a step "
              "(canInterpolateInputs is false)");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    LOG_ERROR((fr_instance *)c, "fmi2GetRealOutputDerivatives: not provided "
              "(maxOutputDerivativeOrder is 0)");
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    fr_instance *inst = (fr_instance *)c;
    char msg[FR_MESSAGE];
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(inst, "fmi2DoStep", MODE_STEP_COMPLETE))
        return fmi2Error;
    if (!(isfinite(communicationStepSize) && communicationStepSize > 0.0)) {
        LOG_ERROR(inst, "fmi2DoStep: communication step %.17g s at t=%.17g s must be a "
                  "finite number > 0", communicationStepSize, currentCommunicationPoint);
        return fail(inst);
    }
    if (!isfinite(currentCommunicationPoint)) {
        LOG_ERROR(inst, "fmi2DoStep: communication point %.17g s is not finite",
                  currentCommunicationPoint);
        return fail(inst);
    }
    msg[0] = '\0';
    if (fr_model_do_step(&inst->data, currentCommunicationPoint, communicationStepSize, msg)) {
        LOG_ERROR(inst, "doStep at t=%.17g s: %s", currentCommunicationPoint, msg);
        return fail(inst);
    }
    inst->data.time = currentCommunicationPoint + communicationStepSize;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    LOG_ERROR((fr_instance *)c, "fmi2CancelStep: doStep never returns fmi2Pending");
    return fmi2Error;
}

static fmi2Status no_status(fmi2Component c, const char *function)
{
    LOG_ERROR((fr_instance *)c, "%s: doStep never returns fmi2Pending", function);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s; (void)value;
    return no_status(c, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    fr_instance *inst = (fr_instance *)c;
    if (inst && s == fmi2LastSuccessfulTime) {
        *value = inst->data.time;
        return fmi2OK;
    }
    return no_status(c, "fmi2GetRealStatus");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s; (void)value;
    return no_status(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    (void)s; (void)value;
    return no_status(c, "fmi2GetBooleanStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s; (void)value;
    return no_status(c, "fmi2GetStringStatus");
}

/* hooptruss-cosim's FMI 2.0 co-simulation binary: the fmi2* functions of an FMU whose model
 * is a Python slave (fmus/slave_template.py). Stage one (loader.h) finds a Python and the
 * bridge; every call is forwarded to the bridge (bridge.c). */
#include "loader.h"

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef struct {
    void *h;                    /* the bridge's instance */
    const cb_api *api;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    char *name;
    double time;                /* the time reached (fmi2GetRealStatus) */
    int terminated;
} comp;

/* The message as a format without arguments: '%' doubled (hosts that format it print it as is). */
static void fmu_log(void *ctx, int status, const char *category, const char *message) {
    comp *c = ctx;
    if (!c->logger) return;
    size_t n = strlen(message), extra = 0;
    for (size_t i = 0; i < n; i++) extra += message[i] == '%';
    char *m = malloc(n + extra + 1), *o = m;
    if (!m) return;
    for (size_t i = 0; i < n; i++) {
        *o++ = message[i];
        if (message[i] == '%') *o++ = '%';
    }
    *o = 0;
    c->logger(c->env, c->name, (fmi2Status)status, category, m);
    free(m);
}

#define C ((comp *)c)
#define CHECK(c) if (!(c) || !C->h) return fmi2Error;

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                     fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuGUID;
    comp *c = calloc(1, sizeof(comp));
    if (!c) return NULL;
    c->name = ld_strdup(instanceName);
    if (functions) { c->logger = functions->logger; c->env = functions->componentEnvironment; }
    if (fmuType != fmi2CoSimulation) {
        fmu_log(c, CB_ERROR, "logStatusError", "this FMU is for co-simulation only");
        goto fail;
    }
    char *res = ld_uri_path(fmuResourceLocation);
    if (!res) res = ld_resources_of_binary();
    if (!res) { fmu_log(c, CB_ERROR, "logStatusError", "fmuResourceLocation is not a file: URI"); goto fail; }
    ld_config cfg;
    const cb_api *api = ld_read_config(res, &cfg, fmu_log, c) ? ld_bridge(res, &cfg, fmu_log, c) : NULL;
    if (api) {
        c->api = api;
        c->h = api->instantiate(res, cfg.module, cfg.cls, c->name, visible, 2, fmu_log, c);
        if (c->h) api->set_logging(c->h, loggingOn);
    }
    free(res);
    if (c->h) return c;
fail:
    free(c->name);
    free(c);
    return NULL;
}

EXPORT void fmi2FreeInstance(fmi2Component c) {
    if (!c) return;
    if (C->h) C->api->free_instance(C->h);
    free(C->name);
    free(c);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String cats[]) {
    (void)n; (void)cats;
    CHECK(c);
    C->api->set_logging(C->h, loggingOn);
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                      fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    CHECK(c);
    C->time = startTime;
    return (fmi2Status)C->api->setup(C->h, startTime, stopTimeDefined, stopTime, toleranceDefined, tolerance);
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    CHECK(c);
    return (fmi2Status)C->api->call(C->h, "enter_initialization_mode");
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    CHECK(c);
    return (fmi2Status)C->api->call(C->h, "exit_initialization_mode");
}

EXPORT fmi2Status fmi2Terminate(fmi2Component c) {
    CHECK(c);
    C->terminated = 1;
    return (fmi2Status)C->api->call(C->h, "terminate");
}

EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    CHECK(c);
    C->terminated = 0;
    return (fmi2Status)C->api->reset(C->h);
}

#define GETSET(Type, ctype, kind)                                                                         \
    EXPORT fmi2Status fmi2Get##Type(fmi2Component c, const fmi2ValueReference vr[], size_t n, ctype v[]) { \
        CHECK(c);                                                                                         \
        return (fmi2Status)C->api->get(C->h, kind, vr, n, v, n);                                          \
    }                                                                                                     \
    EXPORT fmi2Status fmi2Set##Type(fmi2Component c, const fmi2ValueReference vr[], size_t n,             \
                                    const ctype v[]) {                                                    \
        CHECK(c);                                                                                         \
        return (fmi2Status)C->api->set(C->h, kind, vr, n, v, n);                                          \
    }
GETSET(Real, fmi2Real, CB_FLOAT64)
GETSET(Integer, fmi2Integer, CB_INT32)
GETSET(Boolean, fmi2Boolean, CB_BOOL32)

EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    CHECK(c);
    return (fmi2Status)C->api->get_string(C->h, vr, n, v, n);
}

EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    CHECK(c);
    return (fmi2Status)C->api->set_string(C->h, vr, n, v, n);
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK(c);
    double last = t;
    fmi2Status s = (fmi2Status)C->api->do_step(C->h, t, h, NULL, &last);
    if (s <= fmi2Warning) C->time = last;
    return s;
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c) {
    CHECK(c);
    fmu_log(c, CB_ERROR, "logStatusError", "fmi2CancelStep: steps are never asynchronous here");
    return fmi2Error;
}

/* -- FMU states ------------------------------------------------------------------------ */
EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    CHECK(c);
    if (!state) return fmi2Error;
    return (fmi2Status)C->api->state_get(C->h, state);
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    CHECK(c);
    return (fmi2Status)C->api->state_set(C->h, state);
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    CHECK(c);
    if (state && *state) { C->api->state_free(*state); *state = NULL; }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    CHECK(c);
    if (!size) return fmi2Error;
    return (fmi2Status)C->api->state_size(C->h, state, size);
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte out[], size_t size) {
    CHECK(c);
    return (fmi2Status)C->api->state_serialize(C->h, state, out, size);
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte in[], size_t size, fmi2FMUstate *state) {
    CHECK(c);
    if (!state) return fmi2Error;
    return (fmi2Status)C->api->state_deserialize(C->h, in, size, state);
}

/* -- input derivatives: the model's (the slave checks them: a model that does not interpolate
 *    its inputs, and so does not declare canInterpolateInputs, answers with an error status) ---- */
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer order[], const fmi2Real value[]) {
    CHECK(c);
    if (n && (!vr || !order || !value)) {
        fmu_log(c, CB_ERROR, "logStatusError", "fmi2SetRealInputDerivatives: a NULL array");
        return fmi2Error;
    }
    return (fmi2Status)C->api->set_input_derivatives(C->h, vr, n, order, value);
}

/* -- not declared by these FMUs (providesDirectionalDerivative false, maxOutputDerivativeOrder
 *    0): an error status with a message ------------------------------------------------------- */
static fmi2Status unsupported(fmi2Component c, const char *what) {
    CHECK(c);
    char msg[256];
    snprintf(msg, sizeof msg, "%s is not supported by this FMU (its modelDescription does not declare it)", what);
    fmu_log(c, CB_ERROR, "logStatusError", msg);
    return fmi2Error;
}

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                               fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}


EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

/* -- status ------------------------------------------------------------------------------ */
EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    CHECK(c);
    if (s == fmi2DoStepStatus && value) { *value = fmi2OK; return fmi2OK; }
    return fmi2Discard;
}

EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    CHECK(c);
    if (s == fmi2LastSuccessfulTime && value) { *value = C->time; return fmi2OK; }
    return fmi2Discard;
}

EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    CHECK(c);
    return fmi2Discard;
}

EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    CHECK(c);
    if (s == fmi2Terminated && value) { *value = C->terminated; return fmi2OK; }
    return fmi2Discard;
}

EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    CHECK(c);
    return fmi2Discard;
}

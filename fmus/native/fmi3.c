/* hooptruss-cosim's FMI 3.0 co-simulation binary: the fmi3* functions of an FMU whose model is
 * a Python slave (fmus/slave_template3.py). Stage one (loader.h) finds a Python and the bridge;
 * every call is forwarded to the bridge (bridge.c). Our FMUs have Float64, Int32, Boolean and
 * String variables; the other types' functions accept empty calls and refuse the rest. */
#include "loader.h"

#include <stdbool.h>
#include <stdint.h>

typedef void *fmi3Instance;
typedef void *fmi3InstanceEnvironment;
typedef void *fmi3FMUState;
typedef unsigned int fmi3ValueReference;
typedef bool fmi3Boolean;
typedef const char *fmi3String;
typedef uint8_t fmi3Byte;
typedef const fmi3Byte *fmi3Binary;
typedef bool fmi3Clock;
typedef int fmi3IntervalQualifier;
typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;
typedef void (*fmi3LogMessageCallback)(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String);
typedef void (*fmi3IntermediateUpdateCallback)(fmi3InstanceEnvironment, double, fmi3Boolean, fmi3Boolean,
                                               fmi3Boolean, fmi3Boolean, fmi3Boolean *, double *);

typedef struct {
    void *h;
    const cb_api *api;
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment env;
    char *name;
} inst3;

static void fmu_log(void *ctx, int status, const char *category, const char *message) {
    inst3 *c = ctx;
    if (c->logger) c->logger(c->env, (fmi3Status)status, category, message);
}

#define I ((inst3 *)c)
#define CHECK(c) if (!(c) || !I->h) return fmi3Error;

static fmi3Status refuse(fmi3Instance c, const char *what) {
    CHECK(c);
    char msg[256];
    snprintf(msg, sizeof msg, "%s is not supported by this FMU", what);
    fmu_log(c, CB_ERROR, "logStatusError", msg);
    return fmi3Error;
}

EXPORT const char *fmi3GetVersion(void) { return "3.0"; }

EXPORT fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t n, const fmi3String cats[]) {
    (void)n; (void)cats;
    CHECK(c);
    I->api->set_logging(I->h, loggingOn);
    return fmi3OK;
}

EXPORT fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources,
                                                 fmi3Boolean visible, fmi3Boolean loggingOn,
                                                 fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    (void)name; (void)token; (void)resources; (void)visible; (void)loggingOn;
    if (log) log(env, fmi3Error, "logStatusError", "this FMU is for co-simulation only");
    return NULL;
}

EXPORT fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resources,
                                                      fmi3Boolean visible, fmi3Boolean loggingOn,
                                                      fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                                      void *clockUpdate, void *lockPreemption,
                                                      void *unlockPreemption) {
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    return fmi3InstantiateModelExchange(name, token, resources, visible, loggingOn, env, log);
}

EXPORT fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                                fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                                fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                                const fmi3ValueReference required[], size_t nRequired,
                                                fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage,
                                                fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)instantiationToken; (void)earlyReturnAllowed; (void)required; (void)nRequired; (void)intermediateUpdate;
    inst3 *c = calloc(1, sizeof(inst3));
    if (!c) return NULL;
    c->name = ld_strdup(instanceName);
    c->logger = logMessage;
    c->env = env;
    if (eventModeUsed) {
        fmu_log(c, CB_ERROR, "logStatusError", "this FMU has no event mode (hasEventMode is false)");
        goto fail;
    }
    char *res = (resourcePath && *resourcePath) ? ld_uri_path(resourcePath) : ld_resources_of_binary();
    if (!res) { fmu_log(c, CB_ERROR, "logStatusError", "no resource path"); goto fail; }
    ld_config cfg;
    const cb_api *api = ld_read_config(res, &cfg, fmu_log, c) ? ld_bridge(res, &cfg, fmu_log, c) : NULL;
    if (api) {
        c->api = api;
        c->h = api->instantiate(res, cfg.module, cfg.cls, c->name, visible, 3, fmu_log, c);
        if (c->h) api->set_logging(c->h, loggingOn);
    }
    free(res);
    if (c->h) return c;
fail:
    free(c->name);
    free(c);
    return NULL;
}

EXPORT void fmi3FreeInstance(fmi3Instance c) {
    if (!c) return;
    if (I->h) I->api->free_instance(I->h);
    free(I->name);
    free(c);
}

EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined, double tolerance,
                                              double startTime, fmi3Boolean stopTimeDefined, double stopTime) {
    CHECK(c);
    int s = I->api->setup(I->h, startTime, stopTimeDefined, stopTime, toleranceDefined, tolerance);
    if (s >= CB_ERROR) return (fmi3Status)s;
    int e = I->api->call(I->h, "enter_initialization_mode");
    return (fmi3Status)(e > s ? e : s);
}

EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    CHECK(c);
    return (fmi3Status)I->api->call(I->h, "exit_initialization_mode");
}

EXPORT fmi3Status fmi3EnterEventMode(fmi3Instance c) { return refuse(c, "fmi3EnterEventMode"); }
EXPORT fmi3Status fmi3EnterStepMode(fmi3Instance c) { CHECK(c); return fmi3OK; }
EXPORT fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) { return refuse(c, "fmi3EnterConfigurationMode"); }
EXPORT fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) { return refuse(c, "fmi3ExitConfigurationMode"); }
EXPORT fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) { return refuse(c, "fmi3EvaluateDiscreteStates"); }

EXPORT fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *needUpdate, fmi3Boolean *terminate,
                                           fmi3Boolean *nominalsChanged, fmi3Boolean *valuesChanged,
                                           fmi3Boolean *nextDefined, double *next) {
    (void)needUpdate; (void)terminate; (void)nominalsChanged; (void)valuesChanged; (void)nextDefined; (void)next;
    return refuse(c, "fmi3UpdateDiscreteStates");
}

EXPORT fmi3Status fmi3Terminate(fmi3Instance c) {
    CHECK(c);
    return (fmi3Status)I->api->call(I->h, "terminate");
}

EXPORT fmi3Status fmi3Reset(fmi3Instance c) {
    CHECK(c);
    return (fmi3Status)I->api->reset(I->h);
}

/* -- values -------------------------------------------------------------------------------- */
#define GETSET(Type, ctype, kind)                                                                               \
    EXPORT fmi3Status fmi3Get##Type(fmi3Instance c, const fmi3ValueReference vr[], size_t n, ctype v[],          \
                                    size_t nValues) {                                                            \
        CHECK(c);                                                                                                \
        return (fmi3Status)I->api->get(I->h, kind, vr, n, v, nValues);                                           \
    }                                                                                                            \
    EXPORT fmi3Status fmi3Set##Type(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const ctype v[],    \
                                    size_t nValues) {                                                            \
        CHECK(c);                                                                                                \
        return (fmi3Status)I->api->set(I->h, kind, vr, n, v, nValues);                                           \
    }
GETSET(Float64, double, CB_FLOAT64)
GETSET(Int32, int32_t, CB_INT32)
GETSET(Boolean, fmi3Boolean, CB_BOOL8)

#define NOTYPE(Type, ctype)                                                                                     \
    EXPORT fmi3Status fmi3Get##Type(fmi3Instance c, const fmi3ValueReference vr[], size_t n, ctype v[],          \
                                    size_t nValues) {                                                            \
        (void)vr; (void)v; (void)nValues;                                                                        \
        CHECK(c);                                                                                                \
        return n ? refuse(c, "fmi3Get" #Type " (this FMU has no " #Type " variables)") : fmi3OK;                \
    }                                                                                                            \
    EXPORT fmi3Status fmi3Set##Type(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const ctype v[],    \
                                    size_t nValues) {                                                            \
        (void)vr; (void)v; (void)nValues;                                                                        \
        CHECK(c);                                                                                                \
        return n ? refuse(c, "fmi3Set" #Type " (this FMU has no " #Type " variables)") : fmi3OK;                \
    }
NOTYPE(Float32, float)
NOTYPE(Int8, int8_t)
NOTYPE(UInt8, uint8_t)
NOTYPE(Int16, int16_t)
NOTYPE(UInt16, uint16_t)
NOTYPE(UInt32, uint32_t)
NOTYPE(Int64, int64_t)
NOTYPE(UInt64, uint64_t)

EXPORT fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3String v[],
                                size_t nValues) {
    CHECK(c);
    return (fmi3Status)I->api->get_string(I->h, vr, n, v, nValues);
}

EXPORT fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3String v[],
                                size_t nValues) {
    CHECK(c);
    return (fmi3Status)I->api->set_string(I->h, vr, n, v, nValues);
}

EXPORT fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, size_t sizes[],
                                fmi3Binary v[], size_t nValues) {
    (void)vr; (void)sizes; (void)v; (void)nValues;
    CHECK(c);
    return n ? refuse(c, "fmi3GetBinary (this FMU has no Binary variables)") : fmi3OK;
}

EXPORT fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const size_t sizes[],
                                const fmi3Binary v[], size_t nValues) {
    (void)vr; (void)sizes; (void)v; (void)nValues;
    CHECK(c);
    return n ? refuse(c, "fmi3SetBinary (this FMU has no Binary variables)") : fmi3OK;
}

EXPORT fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Clock v[]) {
    (void)vr; (void)v;
    CHECK(c);
    return n ? refuse(c, "fmi3GetClock (this FMU has no clocks)") : fmi3OK;
}

EXPORT fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Clock v[]) {
    (void)vr; (void)v;
    CHECK(c);
    return n ? refuse(c, "fmi3SetClock (this FMU has no clocks)") : fmi3OK;
}

EXPORT fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t *n) {
    (void)vr; (void)n;
    return refuse(c, "fmi3GetNumberOfVariableDependencies");
}

EXPORT fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent, size_t e[],
                                              fmi3ValueReference i[], int kinds[], size_t n) {
    (void)dependent; (void)e; (void)i; (void)kinds; (void)n;
    return refuse(c, "fmi3GetVariableDependencies");
}

/* -- FMU states ----------------------------------------------------------------------------- */
EXPORT fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state) {
    CHECK(c);
    if (!state) return fmi3Error;
    return (fmi3Status)I->api->state_get(I->h, state);
}

EXPORT fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state) {
    CHECK(c);
    return (fmi3Status)I->api->state_set(I->h, state);
}

EXPORT fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state) {
    CHECK(c);
    if (state && *state) { I->api->state_free(*state); *state = NULL; }
    return fmi3OK;
}

EXPORT fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t *size) {
    CHECK(c);
    if (!size) return fmi3Error;
    return (fmi3Status)I->api->state_size(I->h, state, size);
}

EXPORT fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte out[], size_t size) {
    CHECK(c);
    return (fmi3Status)I->api->state_serialize(I->h, state, (char *)out, size);
}

EXPORT fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte in[], size_t size, fmi3FMUState *state) {
    CHECK(c);
    if (!state) return fmi3Error;
    return (fmi3Status)I->api->state_deserialize(I->h, (const char *)in, size, state);
}

/* -- derivatives, clocks: not declared by these FMUs ------------------------------------------ */
EXPORT fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu,
                                               const fmi3ValueReference k[], size_t nk, const double seed[],
                                               size_t ns, double sens[], size_t nsens) {
    (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)sens; (void)nsens;
    return refuse(c, "fmi3GetDirectionalDerivative");
}

EXPORT fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu,
                                           const fmi3ValueReference k[], size_t nk, const double seed[],
                                           size_t ns, double sens[], size_t nsens) {
    (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)sens; (void)nsens;
    return refuse(c, "fmi3GetAdjointDerivative");
}

EXPORT fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                           const int32_t orders[], double v[], size_t nValues) {
    (void)vr; (void)n; (void)orders; (void)v; (void)nValues;
    return refuse(c, "fmi3GetOutputDerivatives");
}

EXPORT fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, double iv[],
                                         fmi3IntervalQualifier q[]) {
    (void)vr; (void)n; (void)iv; (void)q;
    return refuse(c, "fmi3GetIntervalDecimal");
}
EXPORT fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, uint64_t cnt[],
                                          uint64_t res[], fmi3IntervalQualifier q[]) {
    (void)vr; (void)n; (void)cnt; (void)res; (void)q;
    return refuse(c, "fmi3GetIntervalFraction");
}
EXPORT fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, double s[]) {
    (void)vr; (void)n; (void)s;
    return refuse(c, "fmi3GetShiftDecimal");
}
EXPORT fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, uint64_t cnt[],
                                       uint64_t res[]) {
    (void)vr; (void)n; (void)cnt; (void)res;
    return refuse(c, "fmi3GetShiftFraction");
}
EXPORT fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const double iv[]) {
    (void)vr; (void)n; (void)iv;
    return refuse(c, "fmi3SetIntervalDecimal");
}
EXPORT fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                          const uint64_t cnt[], const uint64_t res[]) {
    (void)vr; (void)n; (void)cnt; (void)res;
    return refuse(c, "fmi3SetIntervalFraction");
}
EXPORT fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const double s[]) {
    (void)vr; (void)n; (void)s;
    return refuse(c, "fmi3SetShiftDecimal");
}
EXPORT fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const uint64_t cnt[],
                                       const uint64_t res[]) {
    (void)vr; (void)n; (void)cnt; (void)res;
    return refuse(c, "fmi3SetShiftFraction");
}

/* -- the step ----------------------------------------------------------------------------------- */
EXPORT fmi3Status fmi3DoStep(fmi3Instance c, double t, double h, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                             fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                             fmi3Boolean *earlyReturn, double *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentPoint;
    if (eventHandlingNeeded) *eventHandlingNeeded = false;
    if (terminateSimulation) *terminateSimulation = false;
    if (earlyReturn) *earlyReturn = false;
    if (lastSuccessfulTime) *lastSuccessfulTime = t;
    CHECK(c);
    int early = 0;
    double last = t;
    int s = I->api->do_step(I->h, t, h, &early, &last);
    if (lastSuccessfulTime) *lastSuccessfulTime = last;
    return (fmi3Status)s;
}

/* -- the functions of Model Exchange and Scheduled Execution (not these FMUs' interfaces):
 *    present for hosts that load every function, an error status if called --------------------- */
EXPORT fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clock, double t) {
    (void)clock; (void)t;
    return refuse(c, "fmi3ActivateModelPartition");
}
EXPORT fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { return refuse(c, "fmi3EnterContinuousTimeMode"); }
EXPORT fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSet, fmi3Boolean *enterEvent,
                                              fmi3Boolean *terminate) {
    (void)noSet; (void)enterEvent; (void)terminate;
    return refuse(c, "fmi3CompletedIntegratorStep");
}
EXPORT fmi3Status fmi3SetTime(fmi3Instance c, double t) { (void)t; return refuse(c, "fmi3SetTime"); }
#define STATES(name)                                                   \
    EXPORT fmi3Status name(fmi3Instance c, double v[], size_t n) {     \
        (void)v; (void)n;                                              \
        return refuse(c, #name);                                       \
    }
STATES(fmi3GetContinuousStateDerivatives)
STATES(fmi3GetEventIndicators)
STATES(fmi3GetContinuousStates)
STATES(fmi3GetNominalsOfContinuousStates)
EXPORT fmi3Status fmi3SetContinuousStates(fmi3Instance c, const double v[], size_t n) {
    (void)v; (void)n;
    return refuse(c, "fmi3SetContinuousStates");
}
EXPORT fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) {
    CHECK(c);
    if (n) *n = 0;
    return fmi3OK;
}
EXPORT fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) {
    CHECK(c);
    if (n) *n = 0;
    return fmi3OK;
}

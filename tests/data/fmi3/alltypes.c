/* AllTypes3: a small FMI 3.0 co-simulation FMU written for the tests of cosim.fmi3.
 *
 * Every FMI 3 variable type as an input and an output with direct feedthrough
 * (out = in, Booleans negated, Float32 and Float64 doubled / scaled by k), a
 * Float64 array input u[n] and output y = k u (n a structural parameter), a matrix
 * parameter A[2,3] with output Asum, a state x' = f64_in (explicit Euler over each
 * communication step, no feedthrough), a step counter, and a termination request:
 * terminateSimulation once t >= stop_after. Compiled by the tests with gcc against
 * fmpy's bundled FMI 3 headers (fmi3Functions.h); stubs.c holds the functions it
 * does not implement.
 */
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#define TOKEN "{a11e3c0d-7f3a-4b7e-9d2c-0c0ffee00003}"
#define N 3

typedef struct {
    double time, k, stop_after;
    uint64_t n;
    float f32; double f64; int8_t i8; uint8_t u8; int16_t i16; uint16_t u16;
    int32_t i32; uint32_t u32; int64_t i64; uint64_t u64; bool b; int64_t e;
    char s[256]; unsigned char bin[64]; size_t bin_len;
    double u[N]; double A[6];
    double x; int32_t counter;
    char s_out[260];
} State;

typedef struct {
    State st;
    fmi3LogMessageCallback log;
    fmi3InstanceEnvironment env;
    char name[128];
} Inst;

static void logf_(Inst *c, fmi3Status status, const char *msg) {
    if (c->log) c->log(c->env, status, "logStatusError", msg);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    (void)instance; (void)loggingOn; (void)nCategories; (void)categories;
    return fmi3OK;
}

static void reset_state(State *s) {
    memset(s, 0, sizeof(*s));
    s->k = 2.0; s->stop_after = 1e9; s->n = N;
    strcpy(s->s, "abc");
    s->bin[0] = 1; s->bin[1] = 2; s->bin_len = 2;
    s->u[0] = 1; s->u[1] = 2; s->u[2] = 3;
    for (int i = 0; i < 6; i++) s->A[i] = i + 1;
    s->e = 1;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
    fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath; (void)visible; (void)loggingOn; (void)eventModeUsed; (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    if (!instantiationToken || strcmp(instantiationToken, TOKEN) != 0) {
        if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "wrong instantiation token");
        return NULL;
    }
    Inst *c = calloc(1, sizeof(Inst));
    c->log = logMessage; c->env = instanceEnvironment;
    strncpy(c->name, instanceName ? instanceName : "", sizeof(c->name) - 1);
    reset_state(&c->st);
    return c;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
    fmi3Float64 tolerance, fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    ((Inst *)instance)->st.time = startTime;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) { (void)instance; return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance instance) { (void)instance; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance instance) { reset_state(&((Inst *)instance)->st); return fmi3OK; }

#define BAD_VR(c, vr) do { char m_[96]; snprintf(m_, sizeof m_, "unknown value reference %u", (unsigned)(vr)); \
    logf_(c, fmi3Error, m_); return fmi3Error; } while (0)

/* numbers: one getter/setter per type; vr -> field */
#define GETSET(T, CT, IN_VR, IN, OUT_VR, OUT_EXPR) \
fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, CT values[], size_t nValues) { \
    Inst *c = instance; State *s = &c->st; size_t k = 0; \
    for (size_t i = 0; i < nvr; i++) { \
        if (k >= nValues) { logf_(c, fmi3Error, "too few values"); return fmi3Error; } \
        if (vr[i] == IN_VR) values[k++] = s->IN; \
        else if (vr[i] == OUT_VR) values[k++] = (CT)(OUT_EXPR); \
        else if (!get_extra_##T(s, vr[i], values, &k, nValues)) BAD_VR(c, vr[i]); \
    } \
    return fmi3OK; } \
fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const CT values[], size_t nValues) { \
    Inst *c = instance; State *s = &c->st; size_t k = 0; \
    for (size_t i = 0; i < nvr; i++) { \
        if (k >= nValues) { logf_(c, fmi3Error, "too few values"); return fmi3Error; } \
        if (vr[i] == IN_VR) s->IN = values[k++]; \
        else if (!set_extra_##T(s, vr[i], values, &k, nValues)) { \
            char m_[96]; snprintf(m_, sizeof m_, "value reference %u is not settable", (unsigned)vr[i]); \
            logf_(c, fmi3Error, m_); return fmi3Error; } \
    } \
    return fmi3OK; }

#define NO_EXTRA(T, CT) \
static bool get_extra_##T(State *s, fmi3ValueReference vr, CT v[], size_t *k, size_t n) { (void)s; (void)vr; (void)v; (void)k; (void)n; return false; } \
static bool set_extra_##T(State *s, fmi3ValueReference vr, const CT v[], size_t *k, size_t n) { (void)s; (void)vr; (void)v; (void)k; (void)n; return false; }

NO_EXTRA(Float32, fmi3Float32)
NO_EXTRA(Int8, fmi3Int8)
NO_EXTRA(UInt8, fmi3UInt8)
NO_EXTRA(Int16, fmi3Int16)
NO_EXTRA(UInt16, fmi3UInt16)
NO_EXTRA(UInt32, fmi3UInt32)
NO_EXTRA(Boolean, fmi3Boolean)

/* Float64: time 0, k 1, stop_after 3, f64_in 5 / f64_out 21, u 18, A 19, y 34, x 35, Asum 37;
 * value reference 98 (not in the model description: the tests add it) is read and set with
 * fmi3OK, but logs an error each time, as FMUs built with pythonfmu do. State is the first
 * member of Inst, so s points at its instance too. */
static bool get_extra_Float64(State *s, fmi3ValueReference vr, fmi3Float64 v[], size_t *k, size_t n) {
    switch (vr) {
    case 98: logf_((Inst *)s, fmi3Error, "value reference 98 is read with fmi3OK but logs this error");
        v[(*k)++] = 0.0; return true;
    case 0: v[(*k)++] = s->time; return true;
    case 1: v[(*k)++] = s->k; return true;
    case 3: v[(*k)++] = s->stop_after; return true;
    case 18: if (*k + N > n) return false; for (int i = 0; i < N; i++) v[(*k)++] = s->u[i]; return true;
    case 19: if (*k + 6 > n) return false; for (int i = 0; i < 6; i++) v[(*k)++] = s->A[i]; return true;
    case 34: if (*k + N > n) return false; for (int i = 0; i < N; i++) v[(*k)++] = s->k * s->u[i]; return true;
    case 35: v[(*k)++] = s->x; return true;
    case 37: { double a = 0; for (int i = 0; i < 6; i++) a += s->A[i]; v[(*k)++] = a; return true; }
    }
    return false;
}
static bool set_extra_Float64(State *s, fmi3ValueReference vr, const fmi3Float64 v[], size_t *k, size_t n) {
    switch (vr) {
    case 98: logf_((Inst *)s, fmi3Error, "value reference 98 is set with fmi3OK but logs this error");
        (*k)++; return true;
    case 1: s->k = v[(*k)++]; return true;
    case 3: s->stop_after = v[(*k)++]; return true;
    case 18: if (*k + N > n) return false; for (int i = 0; i < N; i++) s->u[i] = v[(*k)++]; return true;
    case 19: if (*k + 6 > n) return false; for (int i = 0; i < 6; i++) s->A[i] = v[(*k)++]; return true;
    }
    return false;
}
/* Int32: i32_in 10 / i32_out 26, counter 36 */
static bool get_extra_Int32(State *s, fmi3ValueReference vr, fmi3Int32 v[], size_t *k, size_t n) {
    (void)n; if (vr == 36) { v[(*k)++] = s->counter; return true; } return false;
}
static bool set_extra_Int32(State *s, fmi3ValueReference vr, const fmi3Int32 v[], size_t *k, size_t n) {
    (void)s; (void)vr; (void)v; (void)k; (void)n; return false;
}
/* Int64: i64_in 12 / i64_out 28, Enumeration e_in 15 / e_out 31 (Enumerations move as Int64) */
static bool get_extra_Int64(State *s, fmi3ValueReference vr, fmi3Int64 v[], size_t *k, size_t n) {
    (void)n;
    if (vr == 15) { v[(*k)++] = s->e; return true; }
    if (vr == 31) { v[(*k)++] = s->e; return true; }
    return false;
}
static bool set_extra_Int64(State *s, fmi3ValueReference vr, const fmi3Int64 v[], size_t *k, size_t n) {
    (void)n;
    if (vr == 15) {
        if (v[*k] < 1 || v[*k] > 3) return false;
        s->e = v[(*k)++]; return true;
    }
    return false;
}
/* UInt64: n 2 (structural), u64_in 13 / u64_out 29 */
static bool get_extra_UInt64(State *s, fmi3ValueReference vr, fmi3UInt64 v[], size_t *k, size_t n) {
    (void)n; if (vr == 2) { v[(*k)++] = s->n; return true; } return false;
}
static bool set_extra_UInt64(State *s, fmi3ValueReference vr, const fmi3UInt64 v[], size_t *k, size_t n) {
    (void)n; if (vr == 2 && v[*k] == N) { s->n = v[(*k)++]; return true; } return false;
}

GETSET(Float32, fmi3Float32, 4, f32, 20, 2.0f * s->f32)
GETSET(Float64, fmi3Float64, 5, f64, 21, s->k * s->f64)
GETSET(Int8, fmi3Int8, 6, i8, 22, s->i8)
GETSET(UInt8, fmi3UInt8, 7, u8, 23, s->u8)
GETSET(Int16, fmi3Int16, 8, i16, 24, s->i16)
GETSET(UInt16, fmi3UInt16, 9, u16, 25, s->u16)
GETSET(Int32, fmi3Int32, 10, i32, 26, s->i32)
GETSET(UInt32, fmi3UInt32, 11, u32, 27, s->u32)
GETSET(Int64, fmi3Int64, 12, i64, 28, s->i64)
GETSET(UInt64, fmi3UInt64, 13, u64, 29, s->u64)
GETSET(Boolean, fmi3Boolean, 14, b, 30, !s->b)

/* String: s_in 16 / s_out 32 = s_in + "!" */
fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3String values[], size_t nValues) {
    Inst *c = instance; State *s = &c->st;
    for (size_t i = 0; i < nvr && i < nValues; i++) {
        if (vr[i] == 16) values[i] = s->s;
        else if (vr[i] == 32) { snprintf(s->s_out, sizeof s->s_out, "%s!", s->s); values[i] = s->s_out; }
        else BAD_VR(c, vr[i]);
    }
    return fmi3OK;
}
fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3String values[], size_t nValues) {
    Inst *c = instance; State *s = &c->st;
    for (size_t i = 0; i < nvr && i < nValues; i++) {
        if (vr[i] != 16) BAD_VR(c, vr[i]);
        strncpy(s->s, values[i] ? values[i] : "", sizeof(s->s) - 1);
    }
    return fmi3OK;
}
/* Binary: bin_in 17 / bin_out 33 (a copy) */
fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues) {
    Inst *c = instance; State *s = &c->st;
    for (size_t i = 0; i < nvr && i < nValues; i++) {
        if (vr[i] != 17 && vr[i] != 33) BAD_VR(c, vr[i]);
        values[i] = s->bin; valueSizes[i] = s->bin_len;
    }
    return fmi3OK;
}
fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    Inst *c = instance; State *s = &c->st;
    for (size_t i = 0; i < nvr && i < nValues; i++) {
        if (vr[i] != 17 || valueSizes[i] > sizeof s->bin) BAD_VR(c, vr[i]);
        memcpy(s->bin, values[i], valueSizes[i]); s->bin_len = valueSizes[i];
    }
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
    fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
    fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Inst *c = instance; State *s = &c->st;
    if (communicationStepSize <= 0) { logf_(c, fmi3Error, "step size must be > 0"); return fmi3Error; }
    s->x += communicationStepSize * s->f64;  /* x' = f64_in, inputs held over the step */
    s->time = currentCommunicationPoint + communicationStepSize;
    s->counter += 1;
    *eventHandlingNeeded = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = s->time;
    *terminateSimulation = s->time >= s->stop_after - 1e-12;
    if (*terminateSimulation) logf_(c, fmi3OK, "stop_after reached");
    return fmi3OK;
}

/* FMU state: the whole State struct */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    State *copy = *FMUState ? *FMUState : malloc(sizeof(State));
    memcpy(copy, &((Inst *)instance)->st, sizeof(State));
    *FMUState = copy;
    return fmi3OK;
}
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    memcpy(&((Inst *)instance)->st, FMUState, sizeof(State));
    return fmi3OK;
}
fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    (void)instance; free(*FMUState); *FMUState = NULL; return fmi3OK;
}
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    (void)instance; (void)FMUState; *size = sizeof(State); return fmi3OK;
}
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size) {
    (void)instance; if (size < sizeof(State)) return fmi3Error;
    memcpy(serializedState, FMUState, sizeof(State)); return fmi3OK;
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size, fmi3FMUState *FMUState) {
    (void)instance; if (size != sizeof(State)) return fmi3Error;
    State *copy = malloc(sizeof(State)); memcpy(copy, serializedState, sizeof(State));
    *FMUState = copy; return fmi3OK;
}

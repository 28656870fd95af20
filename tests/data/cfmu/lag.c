/* A third-party-style FMI 2.0 co-simulation FMU written in C, for the tests.
 *
 * First-order lag y' = k (u - y), stepped exactly with u held. Also:
 *   fail_time: doStep starting at t >= fail_time returns fmi2Error (logged);
 *   nan_time:  from t >= nan_time the output y is NaN;
 *   T_degC:    an input in degC (for the unit-mismatch check);
 *   count:     an Integer input (for the type-mismatch check);
 *   v[1], v[2]: a vector output (structured naming) = (y, 2 y).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

enum { VR_K, VR_U, VR_Y, VR_FAIL, VR_NAN, VR_TDEGC, VR_COUNT, VR_V1, VR_V2, VR_Y0, N_REAL = 10 };

typedef struct {
    fmi2Real r[N_REAL];
    fmi2Integer count;
    fmi2Real time;
    const fmi2CallbackFunctions *cb;
    char name[128];
} Lag;

static void update(Lag *c) {
    c->r[VR_V1] = c->r[VR_Y];
    c->r[VR_V2] = 2.0 * c->r[VR_Y];
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) { return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean vis, fmi2Boolean log) {
    if (type != fmi2CoSimulation) return NULL;
    Lag *c = (Lag *)calloc(1, sizeof(Lag));
    c->r[VR_K] = 1.0;
    c->r[VR_FAIL] = 1e300;
    c->r[VR_NAN] = 1e300;
    c->r[VR_Y0] = 0.0;
    c->cb = cb;
    strncpy(c->name, name ? name : "lag", sizeof(c->name) - 1);
    return c;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd, fmi2Real t1) {
    ((Lag *)c)->time = t0;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Lag *l = (Lag *)c;
    l->r[VR_Y] = l->r[VR_Y0];
    update(l);
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Lag *l = (Lag *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_REAL) return fmi2Error;
        v[i] = l->r[vr[i]];
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Lag *l = (Lag *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_REAL || vr[i] == VR_Y || vr[i] == VR_V1 || vr[i] == VR_V2) return fmi2Error;
        l->r[vr[i]] = v[i];
    }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    for (size_t i = 0; i < n; i++) { if (vr[i] != VR_COUNT) return fmi2Error; v[i] = ((Lag *)c)->count; }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    for (size_t i = 0; i < n; i++) { if (vr[i] != VR_COUNT) return fmi2Error; ((Lag *)c)->count = v[i]; }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { return n ? fmi2Error : fmi2OK; }

/* FMU state: a heap copy of the instance */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    Lag *copy = (Lag *)malloc(sizeof(Lag));
    memcpy(copy, c, sizeof(Lag));
    *s = copy;
    return fmi2OK;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { memcpy(c, s, sizeof(Lag)); return fmi2OK; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { free(*s); *s = NULL; return fmi2OK; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { *n = sizeof(Lag); return fmi2OK; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { memcpy(b, s, sizeof(Lag)); return fmi2OK; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    Lag *copy = (Lag *)malloc(sizeof(Lag));
    memcpy(copy, b, sizeof(Lag));
    copy->cb = ((Lag *)c)->cb;
    *s = copy;
    return fmi2OK;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference a[], size_t na,
                                        const fmi2ValueReference b[], size_t nb, const fmi2Real dv[], fmi2Real d[]) { return fmi2Error; }

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) { return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) { return fmi2Error; }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet) {
    Lag *l = (Lag *)c;
    if (t >= l->r[VR_FAIL]) {
        if (l->cb && l->cb->logger)
            l->cb->logger(l->cb->componentEnvironment, l->name, fmi2Error, "logStatusError",
                          "lag: deliberate failure (fail_time reached)");
        return fmi2Error;
    }
    double u = l->r[VR_U], k = l->r[VR_K];
    l->r[VR_Y] = u + (l->r[VR_Y] - u) * exp(-k * h);
    if (t + h >= l->r[VR_NAN]) l->r[VR_Y] = NAN;
    l->time = t + h;
    update(l);
    return fmi2OK;
}
fmi2Status fmi2CancelStep(fmi2Component c) { return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) { return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    if (k == fmi2LastSuccessfulTime) { *v = ((Lag *)c)->time; return fmi2OK; }
    return fmi2Discard;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) { return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) { return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) { return fmi2Discard; }

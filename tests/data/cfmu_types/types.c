/* An FMI 2.0 co-simulation FMU in C for the conformance tests.
 *
 *   y = k * u                 direct feedthrough (Real, no unit)
 *   x' = -x, x(0) = start     an output with initial="approx" (its start value can be set)
 *   count = steps taken + n + i_in   (Integer)
 *   colour = 1 + count % 3    (Enumeration red/green/blue)
 *   after_event               (Boolean) true from the time event at event_at (inside a step)
 *   s_out = label ":" count, or s_in when b_in is true (String)
 *   stop_at                   a doStep reaching past stop_at ends there with fmi2Discard and
 *                             fmi2Terminated = true (lastSuccessfulTime = stop_at), as the
 *                             Reference FMU Stair does
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

typedef struct {
    fmi2Real r[6];
    fmi2Integer i[4];
    fmi2Boolean b[2];
    char s[3][256];
    fmi2Real time;
    fmi2Integer steps;
    int terminated;
} M;

enum { K, STOP, EVENT, U, Y, X };

static void outputs(M *m) {
    m->r[Y] = m->r[K] * m->r[U];
    m->i[2] = m->steps + m->i[0] + m->i[1];
    m->i[3] = 1 + m->i[2] % 3;
    m->b[1] = m->time >= m->r[EVENT];
    if (m->b[0]) snprintf(m->s[2], sizeof m->s[2], "%s", m->s[1]);
    else snprintf(m->s[2], sizeof m->s[2], "%s:%d", m->s[0], (int)m->i[2]);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) { return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean vis, fmi2Boolean log) {
    if (type != fmi2CoSimulation) return NULL;
    M *m = (M *)calloc(1, sizeof(M));
    m->r[K] = 2; m->r[STOP] = 1e300; m->r[EVENT] = 0.55; m->r[X] = 1;
    m->i[0] = 3;
    strcpy(m->s[0], "step");
    outputs(m);
    return m;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd, fmi2Real t1) {
    ((M *)c)->time = t0;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { outputs((M *)c); return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { outputs((M *)c); return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return fmi2OK; }

#define CHECK_VR(vr, n) if ((vr) >= (n)) return fmi2Error
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    M *m = (M *)c; outputs(m);
    for (size_t k = 0; k < n; k++) { CHECK_VR(vr[k], 6); v[k] = m->r[vr[k]]; }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    M *m = (M *)c; outputs(m);
    for (size_t k = 0; k < n; k++) { CHECK_VR(vr[k], 4); v[k] = m->i[vr[k]]; }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    M *m = (M *)c; outputs(m);
    for (size_t k = 0; k < n; k++) { CHECK_VR(vr[k], 2); v[k] = m->b[vr[k]]; }
    return fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    M *m = (M *)c; outputs(m);
    for (size_t k = 0; k < n; k++) { CHECK_VR(vr[k], 3); v[k] = m->s[vr[k]]; }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    M *m = (M *)c;
    for (size_t k = 0; k < n; k++) { CHECK_VR(vr[k], 6); if (vr[k] == Y) return fmi2Error; m->r[vr[k]] = v[k]; }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    M *m = (M *)c;
    for (size_t k = 0; k < n; k++) { if (vr[k] > 1) return fmi2Error; m->i[vr[k]] = v[k]; }
    return fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    M *m = (M *)c;
    for (size_t k = 0; k < n; k++) { if (vr[k] > 0) return fmi2Error; m->b[vr[k]] = v[k]; }
    return fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    M *m = (M *)c;
    for (size_t k = 0; k < n; k++) { if (vr[k] > 1) return fmi2Error; snprintf(m->s[vr[k]], 256, "%s", v[k] ? v[k] : ""); }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    M *m = (M *)c;
    if (m->terminated) return fmi2Error;
    fmi2Real t1 = t + h;
    if (t1 > m->r[STOP] + 1e-12) {  /* the model requests termination at stop_at */
        m->r[X] *= exp(-(m->r[STOP] - t));
        m->time = m->r[STOP];
        m->steps += 1;
        m->terminated = 1;
        return fmi2Discard;
    }
    m->r[X] *= exp(-h);
    m->time = t1;
    m->steps += 1;
    return fmi2OK;
}
fmi2Status fmi2CancelStep(fmi2Component c) { return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((M *)c)->time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) { return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    if (s != fmi2Terminated) return fmi2Discard;
    *v = ((M *)c)->terminated;
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) { return fmi2Discard; }

/* not supported in co-simulation here */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference a[], size_t na,
                                        const fmi2ValueReference b[], size_t nb, const fmi2Real dv[], fmi2Real d[]) { return fmi2Error; }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) { return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) { return fmi2Error; }

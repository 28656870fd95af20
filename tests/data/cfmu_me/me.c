/* FMI 2.0 model-exchange FMUs written in C, for the tests (one source, three models by MODEL).
 *
 * Every variable is a Real in r[] (value reference = index); the continuous states are
 * r[0..NX-1], their derivatives r[NX..2 NX-1].
 *
 * MODEL 1, ball: h' = v, v' = -g; event indicator h; when h <= 0 with v < 0 the ball bounces,
 *   v = -e v, h = 0 (bounces counts them, t_bounce is the time of the last one).
 * MODEL 2, linear: x' = A x + (b u, 0), y = x1 + d u (direct feedthrough when d != 0).
 * MODEL 3, events: x' = rate, rate = r1 before t_switch and r2 from it on (a time event);
 *   at t_switch the event iteration runs `iterations` discrete-state updates (k counts them);
 *   terminate_at_switch > 0 asks to end the simulation there; step_time: completedIntegratorStep
 *   asks for event mode once t >= step_time (stepped counts it); chatter > 0: x' = -1 while
 *   x > 0, +1 otherwise, switched at the indicator x (a sliding mode: events chatter at x = 0);
 *   nan_time: the derivative is NaN from then on.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

#if MODEL == 1
enum { H, V, DH, DV, G, E, H0, BOUNCES, TBOUNCE, NR };
#define NX 2
#define NZ 1
#elif MODEL == 2
enum { X1, X2, DX1, DX2, A11, A12, A21, A22, B, D, X10, X20, U, Y, NR };
#define NX 2
#define NZ 0
#else
enum { X, DX, R1, R2, TSW, ITER, K, TERM, STEPT, STEPPED, CHAT, NANT, X0, NR };
#define NX 1
#define NZ 1
#endif

typedef struct {
    fmi2Real r[NR];
    fmi2Real time;
    int switched, step_done, sign;
    const fmi2CallbackFunctions *cb;
    char name[64];
} Model;

static void derivatives(Model *m) {
#if MODEL == 1
    m->r[DH] = m->r[V];
    m->r[DV] = -m->r[G];
#elif MODEL == 2
    m->r[DX1] = m->r[A11] * m->r[X1] + m->r[A12] * m->r[X2] + m->r[B] * m->r[U];
    m->r[DX2] = m->r[A21] * m->r[X1] + m->r[A22] * m->r[X2];
    m->r[Y] = m->r[X1] + m->r[D] * m->r[U];
#else
    if (m->r[CHAT] > 0) m->r[DX] = m->sign > 0 ? -1.0 : 1.0;
    else m->r[DX] = m->switched ? m->r[R2] : m->r[R1];
    if (m->time >= m->r[NANT]) m->r[DX] = NAN;
#endif
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) { return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean vis, fmi2Boolean log) {
    if (type != fmi2ModelExchange) return NULL;
    Model *m = (Model *)calloc(1, sizeof(Model));
#if MODEL == 1
    m->r[G] = 9.81; m->r[E] = 0.8; m->r[H0] = 1.0;
#elif MODEL == 2
    m->r[A11] = -1.0; m->r[A22] = -1.0; m->r[X10] = 1.0;
#else
    m->r[R1] = 1.0; m->r[R2] = -2.0; m->r[TSW] = 1.0 / 3.0; m->r[ITER] = 1; m->r[STEPT] = 1e300;
    m->r[NANT] = 1e300; m->r[X0] = 0.0;
#endif
    m->cb = cb;
    strncpy(m->name, name ? name : "me", sizeof(m->name) - 1);
    return m;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd, fmi2Real t1) {
    ((Model *)c)->time = t0;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Model *m = (Model *)c;
#if MODEL == 1
    m->r[H] = m->r[H0]; m->r[V] = 0.0;
#elif MODEL == 2
    m->r[X1] = m->r[X10]; m->r[X2] = m->r[X20];
#else
    m->r[X] = m->r[X0];
    m->sign = m->r[X] > 0 ? 1 : -1;
#endif
    derivatives(m);
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Model *m = (Model *)c;
    derivatives(m);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NR) return fmi2Error;
        v[i] = m->r[vr[i]];
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Model *m = (Model *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NR) return fmi2Error;
        m->r[vr[i]] = v[i];
    }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { return n ? fmi2Error : fmi2OK; }

/* FMU state: a heap copy of the instance */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    Model *copy = (Model *)malloc(sizeof(Model));
    memcpy(copy, c, sizeof(Model));
    *s = copy;
    return fmi2OK;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { memcpy(c, s, sizeof(Model)); return fmi2OK; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { free(*s); *s = NULL; return fmi2OK; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { *n = sizeof(Model); return fmi2OK; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { memcpy(b, s, sizeof(Model)); return fmi2OK; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    Model *copy = (Model *)malloc(sizeof(Model));
    memcpy(copy, b, sizeof(Model));
    copy->cb = ((Model *)c)->cb;
    *s = copy;
    return fmi2OK;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference a[], size_t na,
                                        const fmi2ValueReference b[], size_t nb, const fmi2Real dv[], fmi2Real d[]) { return fmi2Error; }

/* model exchange */
fmi2Status fmi2EnterEventMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    Model *m = (Model *)c;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
#if MODEL == 1
    if (m->r[H] <= 0 && m->r[V] < 0) {
        m->r[H] = 0.0;
        m->r[V] = -m->r[E] * m->r[V];
        m->r[BOUNCES] += 1;
        m->r[TBOUNCE] = m->time;
        info->valuesOfContinuousStatesChanged = fmi2True;
    }
#elif MODEL == 3
    if (m->r[CHAT] > 0) {
        m->sign = m->r[X] > 0 ? 1 : -1;
    } else if (!m->switched && m->time >= m->r[TSW]) {
        if (m->r[K] < m->r[ITER]) m->r[K] += 1;
        if (m->r[K] < m->r[ITER]) info->newDiscreteStatesNeeded = fmi2True;
        else m->switched = 1;
        if (m->r[TERM] > 0) info->terminateSimulation = fmi2True;
    }
    if (m->step_done == 1) { m->r[STEPPED] += 1; m->step_done = 2; }
    if (!m->switched && m->r[CHAT] <= 0) {
        info->nextEventTimeDefined = fmi2True;
        info->nextEventTime = m->r[TSW];
    }
#endif
    derivatives(m);
    return fmi2OK;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSet, fmi2Boolean *enter, fmi2Boolean *term) {
    Model *m = (Model *)c;
    *enter = fmi2False;
    *term = fmi2False;
#if MODEL == 3
    if (!m->step_done && m->time >= m->r[STEPT]) { m->step_done = 1; *enter = fmi2True; }
#endif
    return fmi2OK;
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { ((Model *)c)->time = t; return fmi2OK; }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Model *m = (Model *)c;
    if (nx != NX) return fmi2Error;
    for (size_t i = 0; i < nx; i++) m->r[i] = x[i];
    return fmi2OK;
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    Model *m = (Model *)c;
    if (nx != NX) return fmi2Error;
    derivatives(m);
    for (size_t i = 0; i < nx; i++) dx[i] = m->r[NX + i];
    return fmi2OK;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    Model *m = (Model *)c;
    if (nz != NZ) return fmi2Error;
#if MODEL == 1
    z[0] = m->r[H];
#elif MODEL == 3
    z[0] = m->r[CHAT] > 0 ? m->r[X] : 1.0;
#endif
    return fmi2OK;
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Model *m = (Model *)c;
    if (nx != NX) return fmi2Error;
    for (size_t i = 0; i < nx; i++) x[i] = m->r[i];
    return fmi2OK;
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    for (size_t i = 0; i < nx; i++) x[i] = 1.0;
    return fmi2OK;
}

/* A third-party-style FMI 1.0 model-exchange FMU written in C, for the tests.
 *
 * Bouncing ball: h' = v, v' = -g; the event indicator h; at a bounce (h crossing 0 downwards)
 * v := -e v and bounces += 1. A time event at t_kick adds kick to v. After stop_after bounces
 * the FMU asks to terminate (terminateSimulation). FMI 1.0 functions carry the model
 * identifier as a prefix (ball1_fmiGetDerivatives, ...).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "fmi1Functions.h"

#define ID(f) ball1_##f
#define EXPORT __attribute__((visibility("default")))

enum { VR_H, VR_V, VR_G, VR_E, VR_TK, VR_KICK, N_REAL };

typedef struct {
    fmi1Real r[N_REAL];
    fmi1Real time;
    fmi1Integer bounces, stop_after;
    int kicked;
    fmi1CallbackFunctions cb;
} Ball;

EXPORT const char *ID(fmiGetModelTypesPlatform)(void) { return "standard32"; }
EXPORT const char *ID(fmiGetVersion)(void) { return "1.0"; }
EXPORT fmi1Status ID(fmiSetDebugLogging)(fmi1Component c, fmi1Boolean on) { return fmi1OK; }

EXPORT fmi1Component ID(fmiInstantiateModel)(fmi1String name, fmi1String guid, fmi1CallbackFunctions cb,
                                             fmi1Boolean logging) {
    if (!guid || strcmp(guid, "{3f0a9c2e-7d41-4b6a-8e5f-1c2d3b4a5e61}") != 0) return NULL;
    Ball *b = (Ball *)calloc(1, sizeof(Ball));
    b->r[VR_H] = 1.0;
    b->r[VR_G] = 9.81;
    b->r[VR_E] = 0.7;
    b->r[VR_TK] = 1e300;
    b->stop_after = 1000000;
    b->cb = cb;
    return b;
}
EXPORT void ID(fmiFreeModelInstance)(fmi1Component c) { free(c); }
EXPORT fmi1Status ID(fmiSetTime)(fmi1Component c, fmi1Real t) { ((Ball *)c)->time = t; return fmi1OK; }
EXPORT fmi1Status ID(fmiSetContinuousStates)(fmi1Component c, const fmi1Real x[], size_t n) {
    if (n != 2) return fmi1Error;
    ((Ball *)c)->r[VR_H] = x[0];
    ((Ball *)c)->r[VR_V] = x[1];
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiCompletedIntegratorStep)(fmi1Component c, fmi1Boolean *callEventUpdate) {
    *callEventUpdate = fmi1False;
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiSetReal)(fmi1Component c, const fmi1ValueReference vr[], size_t n, const fmi1Real v[]) {
    for (size_t i = 0; i < n; i++) { if (vr[i] >= N_REAL) return fmi1Error; ((Ball *)c)->r[vr[i]] = v[i]; }
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiSetInteger)(fmi1Component c, const fmi1ValueReference vr[], size_t n, const fmi1Integer v[]) {
    for (size_t i = 0; i < n; i++) { if (vr[i] != 1) return fmi1Error; ((Ball *)c)->stop_after = v[i]; }
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiSetBoolean)(fmi1Component c, const fmi1ValueReference vr[], size_t n, const fmi1Boolean v[]) {
    return n ? fmi1Error : fmi1OK;
}
EXPORT fmi1Status ID(fmiSetString)(fmi1Component c, const fmi1ValueReference vr[], size_t n, const fmi1String v[]) {
    return n ? fmi1Error : fmi1OK;
}
static void time_event(Ball *b, fmi1EventInfo *info) {
    info->upcomingTimeEvent = !b->kicked && b->r[VR_TK] < 1e299;
    info->nextEventTime = info->upcomingTimeEvent ? b->r[VR_TK] : 0.0;
}
EXPORT fmi1Status ID(fmiInitialize)(fmi1Component c, fmi1Boolean tolControlled, fmi1Real relTol,
                                    fmi1EventInfo *info) {
    Ball *b = (Ball *)c;
    memset(info, 0, sizeof(*info));
    info->iterationConverged = fmi1True;
    time_event(b, info);
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiGetDerivatives)(fmi1Component c, fmi1Real dx[], size_t n) {
    Ball *b = (Ball *)c;
    if (n != 2) return fmi1Error;
    dx[0] = b->r[VR_V];
    dx[1] = -b->r[VR_G];
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiGetEventIndicators)(fmi1Component c, fmi1Real z[], size_t n) {
    if (n != 1) return fmi1Error;
    z[0] = ((Ball *)c)->r[VR_H];
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiGetReal)(fmi1Component c, const fmi1ValueReference vr[], size_t n, fmi1Real v[]) {
    for (size_t i = 0; i < n; i++) { if (vr[i] >= N_REAL) return fmi1Error; v[i] = ((Ball *)c)->r[vr[i]]; }
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiGetInteger)(fmi1Component c, const fmi1ValueReference vr[], size_t n, fmi1Integer v[]) {
    Ball *b = (Ball *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) v[i] = b->bounces;
        else if (vr[i] == 1) v[i] = b->stop_after;
        else return fmi1Error;
    }
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiGetBoolean)(fmi1Component c, const fmi1ValueReference vr[], size_t n, fmi1Boolean v[]) {
    return n ? fmi1Error : fmi1OK;
}
EXPORT fmi1Status ID(fmiGetString)(fmi1Component c, const fmi1ValueReference vr[], size_t n, fmi1String v[]) {
    return n ? fmi1Error : fmi1OK;
}
EXPORT fmi1Status ID(fmiEventUpdate)(fmi1Component c, fmi1Boolean intermediate, fmi1EventInfo *info) {
    Ball *b = (Ball *)c;
    memset(info, 0, sizeof(*info));
    info->iterationConverged = fmi1True;
    if (!b->kicked && b->time >= b->r[VR_TK]) {   /* the time event */
        b->kicked = 1;
        b->r[VR_V] += b->r[VR_KICK];
        info->stateValuesChanged = fmi1True;
    }
    if (b->r[VR_H] <= 0.0 && b->r[VR_V] < 0.0) {  /* the bounce */
        b->r[VR_H] = 0.0;
        b->r[VR_V] = -b->r[VR_E] * b->r[VR_V];
        b->bounces += 1;
        info->stateValuesChanged = fmi1True;
        if (b->bounces >= b->stop_after) info->terminateSimulation = fmi1True;
    }
    time_event(b, info);
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiGetContinuousStates)(fmi1Component c, fmi1Real x[], size_t n) {
    if (n != 2) return fmi1Error;
    x[0] = ((Ball *)c)->r[VR_H];
    x[1] = ((Ball *)c)->r[VR_V];
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiGetNominalContinuousStates)(fmi1Component c, fmi1Real x[], size_t n) {
    for (size_t i = 0; i < n; i++) x[i] = 1.0;
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiGetStateValueReferences)(fmi1Component c, fmi1ValueReference vr[], size_t n) {
    if (n != 2) return fmi1Error;
    vr[0] = VR_H;
    vr[1] = VR_V;
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiTerminate)(fmi1Component c) { return fmi1OK; }

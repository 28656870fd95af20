/* A third-party-style FMI 1.0 co-simulation FMU written in C, for the tests.
 *
 * First-order lag y' = k (u - y), stepped exactly with u held, from y(t0) = y0. Also:
 *   steps (Integer output): the number of steps taken;
 *   above (Boolean output): y > 0.5;
 *   gain (Integer parameter) and v[1], v[2] = (y, gain y): a vector output;
 *   fail_time: a step starting at t >= fail_time returns fmiError (logged);
 *   stop_at: a step ending after stop_at returns fmiDiscard with a terminated status (the
 *            FMI 1.0 way to end a run), its last successful time the step's start;
 *   label (String parameter).
 * FMI 1.0 functions carry the model identifier as a prefix (lag1_fmiDoStep, ...).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "fmi1Functions.h"

#define ID(f) lag1_##f
#define EXPORT __attribute__((visibility("default")))

enum { VR_K, VR_U, VR_Y, VR_Y0, VR_FAIL, VR_STOP, VR_V1, VR_V2, N_REAL };

typedef struct {
    fmi1Real r[N_REAL];
    fmi1Integer steps, gain;
    fmi1Real time;
    int terminated;
    char label[64];
    fmi1CallbackFunctions cb;
    char name[128];
} Lag1;

static void update(Lag1 *c) {
    c->r[VR_V1] = c->r[VR_Y];
    c->r[VR_V2] = c->gain * c->r[VR_Y];
}

EXPORT const char *ID(fmiGetTypesPlatform)(void) { return "standard32"; }
EXPORT const char *ID(fmiGetVersion)(void) { return "1.0"; }
EXPORT fmi1Status ID(fmiSetDebugLogging)(fmi1Component c, fmi1Boolean on) { return fmi1OK; }

EXPORT fmi1Component ID(fmiInstantiateSlave)(fmi1String name, fmi1String guid, fmi1String location, fmi1String mime,
                                             fmi1Real timeout, fmi1Boolean visible, fmi1Boolean interactive,
                                             fmi1CallbackFunctions cb, fmi1Boolean logging) {
    if (!guid || strcmp(guid, "{8c2f6a1e-4b3d-4e7a-9f10-2d6c5b4a3e21}") != 0) return NULL;
    Lag1 *c = (Lag1 *)calloc(1, sizeof(Lag1));
    c->r[VR_K] = 1.0;
    c->r[VR_FAIL] = 1e300;
    c->r[VR_STOP] = 1e300;
    c->gain = 2;
    strcpy(c->label, "lag");
    c->cb = cb;
    strncpy(c->name, name ? name : "lag1", sizeof(c->name) - 1);
    return c;
}
EXPORT fmi1Status ID(fmiInitializeSlave)(fmi1Component c, fmi1Real t0, fmi1Boolean stopDefined, fmi1Real t1) {
    Lag1 *l = (Lag1 *)c;
    l->time = t0;
    l->r[VR_Y] = l->r[VR_Y0];
    update(l);
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiTerminateSlave)(fmi1Component c) { return fmi1OK; }
EXPORT fmi1Status ID(fmiResetSlave)(fmi1Component c) { return fmi1Error; }
EXPORT void ID(fmiFreeSlaveInstance)(fmi1Component c) { free(c); }

EXPORT fmi1Status ID(fmiGetReal)(fmi1Component c, const fmi1ValueReference vr[], size_t n, fmi1Real v[]) {
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_REAL) return fmi1Error;
        v[i] = ((Lag1 *)c)->r[vr[i]];
    }
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiSetReal)(fmi1Component c, const fmi1ValueReference vr[], size_t n, const fmi1Real v[]) {
    Lag1 *l = (Lag1 *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_REAL || vr[i] == VR_Y || vr[i] == VR_V1 || vr[i] == VR_V2) return fmi1Error;
        l->r[vr[i]] = v[i];
    }
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiGetInteger)(fmi1Component c, const fmi1ValueReference vr[], size_t n, fmi1Integer v[]) {
    Lag1 *l = (Lag1 *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) v[i] = l->steps;
        else if (vr[i] == 1) v[i] = l->gain;
        else return fmi1Error;
    }
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiSetInteger)(fmi1Component c, const fmi1ValueReference vr[], size_t n, const fmi1Integer v[]) {
    for (size_t i = 0; i < n; i++) { if (vr[i] != 1) return fmi1Error; ((Lag1 *)c)->gain = v[i]; }
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiGetBoolean)(fmi1Component c, const fmi1ValueReference vr[], size_t n, fmi1Boolean v[]) {
    for (size_t i = 0; i < n; i++) { if (vr[i] != 0) return fmi1Error; v[i] = ((Lag1 *)c)->r[VR_Y] > 0.5; }
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiSetBoolean)(fmi1Component c, const fmi1ValueReference vr[], size_t n, const fmi1Boolean v[]) {
    return n ? fmi1Error : fmi1OK;
}
EXPORT fmi1Status ID(fmiGetString)(fmi1Component c, const fmi1ValueReference vr[], size_t n, fmi1String v[]) {
    for (size_t i = 0; i < n; i++) { if (vr[i] != 0) return fmi1Error; v[i] = ((Lag1 *)c)->label; }
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiSetString)(fmi1Component c, const fmi1ValueReference vr[], size_t n, const fmi1String v[]) {
    Lag1 *l = (Lag1 *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 0 || !v[i]) return fmi1Error;
        strncpy(l->label, v[i], sizeof(l->label) - 1);
    }
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiSetRealInputDerivatives)(fmi1Component c, const fmi1ValueReference vr[], size_t n,
                                                 const fmi1Integer o[], const fmi1Real v[]) { return fmi1Error; }
EXPORT fmi1Status ID(fmiGetRealOutputDerivatives)(fmi1Component c, const fmi1ValueReference vr[], size_t n,
                                                  const fmi1Integer o[], fmi1Real v[]) { return fmi1Error; }
EXPORT fmi1Status ID(fmiCancelStep)(fmi1Component c) { return fmi1Error; }

EXPORT fmi1Status ID(fmiDoStep)(fmi1Component c, fmi1Real t, fmi1Real h, fmi1Boolean newStep) {
    Lag1 *l = (Lag1 *)c;
    if (t >= l->r[VR_FAIL]) {
        if (l->cb.logger)
            l->cb.logger(c, l->name, fmi1Error, "error", "lag1: deliberate failure (fail_time reached)");
        return fmi1Error;
    }
    if (t + h > l->r[VR_STOP] + 1e-12) {
        l->terminated = 1;
        return fmi1Discard;
    }
    double u = l->r[VR_U], k = l->r[VR_K];
    l->r[VR_Y] = u + (l->r[VR_Y] - u) * exp(-k * h);
    l->time = t + h;
    l->steps += 1;
    update(l);
    return fmi1OK;
}
EXPORT fmi1Status ID(fmiGetStatus)(fmi1Component c, const fmi1StatusKind k, fmi1Status *v) { return fmi1Discard; }
EXPORT fmi1Status ID(fmiGetRealStatus)(fmi1Component c, const fmi1StatusKind k, fmi1Real *v) {
    if (k == fmi1LastSuccessfulTime) { *v = ((Lag1 *)c)->time; return fmi1OK; }
    return fmi1Discard;
}
EXPORT fmi1Status ID(fmiGetIntegerStatus)(fmi1Component c, const fmi1StatusKind k, fmi1Integer *v) { return fmi1Discard; }
EXPORT fmi1Status ID(fmiGetBooleanStatus)(fmi1Component c, const fmi1StatusKind k, fmi1Boolean *v) { return fmi1Discard; }
EXPORT fmi1Status ID(fmiGetStringStatus)(fmi1Component c, const fmi1StatusKind k, fmi1String *v) { return fmi1Discard; }

/* FMI 3.0 model-exchange FMUs for the tests: the models of ../cfmu_me/me.c (compiled in here with
 * the same MODEL number) behind the FMI 3.0 model-exchange interface. Each fmi3 function calls
 * its fmi2 counterpart, so both versions integrate the same equations; the independent variable
 * `time` has value reference TIME_VR. The FMI 3 functions no model exchange uses are in
 * stubs3.c. */
#include "../cfmu_me/me.c"
#include "fmi3Functions.h"

#define TIME_VR 1000

const char *fmi3GetVersion(void) { return fmi3Version; }
fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cat[]) { return fmi3OK; }

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String res, fmi3Boolean vis,
                                          fmi3Boolean log, fmi3InstanceEnvironment env, fmi3LogMessageCallback cb) {
    return fmi2Instantiate(name, fmi2ModelExchange, token, res, NULL, vis, log);
}
void fmi3FreeInstance(fmi3Instance c) { fmi2FreeInstance(c); }
fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean td, fmi3Float64 tol, fmi3Float64 t0,
                                       fmi3Boolean sd, fmi3Float64 t1) {
    fmi2SetupExperiment(c, td, tol, t0, sd, t1);
    return fmi3OK;
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance c) { return (fmi3Status)fmi2ExitInitializationMode(c); }
fmi3Status fmi3EnterEventMode(fmi3Instance c) { return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance c) { return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance c) { return fmi3OK; }

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv) {
    Model *m = (Model *)c;
    if (nv != n) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == TIME_VR) v[i] = m->time;
        else if (fmi2GetReal(c, &vr[i], 1, &v[i]) != fmi2OK) return fmi3Error;
    }
    return fmi3OK;
}
fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[], size_t nv) {
    if (nv != n) return fmi3Error;
    return (fmi3Status)fmi2SetReal(c, vr, n, v);
}

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *s) { return (fmi3Status)fmi2GetFMUstate(c, s); }
fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState s) { return (fmi3Status)fmi2SetFMUstate(c, s); }
fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *s) { return (fmi3Status)fmi2FreeFMUstate(c, s); }
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState s, size_t *n) {
    return (fmi3Status)fmi2SerializedFMUstateSize(c, s, n);
}
fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState s, fmi3Byte b[], size_t n) {
    return (fmi3Status)fmi2SerializeFMUstate(c, s, (fmi2Byte *)b, n);
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte b[], size_t n, fmi3FMUState *s) {
    return (fmi3Status)fmi2DeSerializeFMUstate(c, (const fmi2Byte *)b, n, s);
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *need, fmi3Boolean *term, fmi3Boolean *nominals,
                                    fmi3Boolean *values, fmi3Boolean *defined, fmi3Float64 *next) {
    fmi2EventInfo info;
    fmi2Status s = fmi2NewDiscreteStates(c, &info);
    *need = info.newDiscreteStatesNeeded != 0;
    *term = info.terminateSimulation != 0;
    *nominals = info.nominalsOfContinuousStatesChanged != 0;
    *values = info.valuesOfContinuousStatesChanged != 0;
    *defined = info.nextEventTimeDefined != 0;
    *next = info.nextEventTime;
    return (fmi3Status)s;
}
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { return fmi3OK; }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSet, fmi3Boolean *enter, fmi3Boolean *term) {
    fmi2Boolean e, t;
    fmi2Status s = fmi2CompletedIntegratorStep(c, noSet, &e, &t);
    *enter = e != 0;
    *term = t != 0;
    return (fmi3Status)s;
}
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { return (fmi3Status)fmi2SetTime(c, t); }
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t nx) {
    return (fmi3Status)fmi2SetContinuousStates(c, x, nx);
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t nx) {
    return (fmi3Status)fmi2GetDerivatives(c, dx, nx);
}
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t nz) {
    return (fmi3Status)fmi2GetEventIndicators(c, z, nz);
}
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx) {
    return (fmi3Status)fmi2GetContinuousStates(c, x, nx);
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx) {
    return (fmi3Status)fmi2GetNominalsOfContinuousStates(c, x, nx);
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *nz) { *nz = NZ; return fmi3OK; }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *nx) { *nx = NX; return fmi3OK; }

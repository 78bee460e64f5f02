/* Minimal FMI 2.0 co-simulation FMU for tfcosim's tests: counter and time
   outputs; at t >= stop_at the step is refused. mode 0: a terminate request
   (discard, fmi2Terminated true); mode 1: a plain discard with a message
   (fmi2Terminated false); mode 2: the step that reaches stop_at is completed
   (time, counter and last successful time advance) and then ends with a
   terminate request, as the Reference-FMUs' Stair does. */
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

typedef struct {
    fmi2CallbackFunctions cb; char* name;
    fmi2Real time, last_ok, stop_at; fmi2Integer counter, mode; fmi2Boolean terminated;
} Inst;

#define VR_Y 0
#define VR_STOP 1
#define VR_COUNT 2
#define VR_MODE 3

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) { return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type t, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions* cb, fmi2Boolean vis, fmi2Boolean log) {
    Inst* s = (Inst*)calloc(1, sizeof(Inst));
    s->cb = *cb; s->name = strdup(name);   /* the host's string need not outlive the call */ s->stop_at = 9.0; s->last_ok = 0.0;
    return s;
}
void fmi2FreeInstance(fmi2Component c) { free(((Inst*)c)->name); free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_def, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean stop_def, fmi2Real t1) {
    ((Inst*)c)->time = t0; ((Inst*)c)->last_ok = t0; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { Inst* s = c; s->time = 0; s->counter = 0; s->terminated = 0; return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Inst* s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_Y) v[i] = s->time; else if (vr[i] == VR_STOP) v[i] = s->stop_at; else return fmi2Error;
    }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Inst* s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_COUNT) v[i] = s->counter; else if (vr[i] == VR_MODE) v[i] = s->mode; else return fmi2Error;
    }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Inst* s = c;
    for (size_t i = 0; i < n; i++) { if (vr[i] == VR_STOP) s->stop_at = v[i]; else return fmi2Error; }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    Inst* s = c;
    for (size_t i = 0; i < n; i++) { if (vr[i] == VR_MODE) s->mode = v[i]; else return fmi2Error; }
    return fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { return n ? fmi2Error : fmi2OK; }

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* st) { return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate st) { return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* st) { return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate st, size_t* n) { return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate st, fmi2Byte b[], size_t n) { return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate* st) { return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) { return fmi2Error; }

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
        const fmi2Integer o[], const fmi2Real v[]) { return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
        const fmi2Integer o[], fmi2Real v[]) { return fmi2Error; }
fmi2Status fmi2CancelStep(fmi2Component c) { return fmi2Error; }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Inst* s = c;
    if (s->mode == 2 && t + h >= s->stop_at - 1e-9) {   /* completes the step, then asks to stop */
        s->time = t + h; s->last_ok = s->time; s->counter++; s->terminated = fmi2True;
        return fmi2Discard;
    }
    if (t + h > s->stop_at + 1e-9) {
        if (s->mode == 0) { s->terminated = fmi2True; return fmi2Discard; }
        s->cb.logger(s->cb.componentEnvironment, s->name, fmi2Discard, "logStatusDiscard",
                     "CStair: cannot step past stop_at");
        return fmi2Discard;
    }
    s->time = t + h; s->last_ok = s->time; s->counter++;
    return fmi2OK;
}
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status* v) { return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real* v) {
    if (k != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((Inst*)c)->last_ok; return fmi2OK; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer* v) { return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean* v) {
    if (k != fmi2Terminated) return fmi2Discard;
    *v = ((Inst*)c)->terminated; return fmi2OK; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String* v) { return fmi2Discard; }

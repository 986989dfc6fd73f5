/* A small FMI 2.0 Model Exchange framework for the tests' third-party
 * FMUs, written against the standard's headers (fmi2Functions.h, as FMPy
 * ships them). A model file defines its sizes, its variables' start
 * values and four functions, then includes this file:
 *
 *   #define MODEL_GUID "..."   N_REAL, N_INT, NX (states), NZ (indicators)
 *   static const unsigned int STATE_VR[], DER_VR[];  (Real VRs)
 *   static const double NOMINAL[];                          (per state)
 *   static void start(Model *m);     start values of r[] and i[]
 *   static void compute(Model *m);   derivatives and outputs from states
 *   static void indicators(Model *m, double *z);
 *   static void event(Model *m, EventInfo *info);  event update; on
 *       the first call after initialization m->initial is 1
 *
 * Every FMI 2.0 function is exported (FMPy binds them all); those the
 * model does not support (FMU state, directional derivatives, the
 * Co-Simulation ones) return fmi2Error with a message. Calls in the wrong
 * mode return fmi2Error too. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#if NX > 0
#define NX_ALLOC NX
#else
#define NX_ALLOC 1
#endif
#if NZ > 0
#define NZ_ALLOC NZ
#else
#define NZ_ALLOC 1
#endif
#if N_INT > 0
#define N_INT_ALLOC N_INT
#else
#define N_INT_ALLOC 1
#endif

typedef enum { INSTANTIATED, INITIALIZATION, EVENT, CONTINUOUS, TERMINATED } Mode;

/* What event() fills in (FMI 2.0's own struct). */
typedef fmi2EventInfo EventInfo;

typedef struct Model {
    double r[N_REAL];
    int i[N_INT_ALLOC];
    double time;
    Mode mode;
    int initial;
    /* Model-specific scratch (counts of calls and the like). */
    double aux[4];
    fmi2CallbackFunctions cb;
    char name[64];
} Model;

static void logf_(Model *m, fmi2Status s, const char *msg) {
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, s, "logStatusError", "%s", msg);
}

#define CHECK_MODE(m, cond, fn)                                                             \
    do {                                                                                    \
        if (!(cond)) {                                                                      \
            logf_(m, fmi2Error, fn " called in the wrong mode");                            \
            return fmi2Error;                                                               \
        }                                                                                   \
    } while (0)

#include "me_trace.h"

static void start(Model *m);
static void compute(Model *m);
static void indicators(Model *m, double *z);
static void event(Model *m, EventInfo *info);
#ifdef MODEL_DIRECTIONAL
/* A model built with MODEL_DIRECTIONAL gives its partial derivatives:
 * df = ∂(unknowns a)/∂(knowns b) · dv at the current values. */
static fmi2Status directional(Model *m, const fmi2ValueReference a[], size_t na, const fmi2ValueReference b[],
                              size_t nb, const fmi2Real dv[], fmi2Real df[]);
#endif

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                                           const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi2OK;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                          fmi2String resources,
                                          const fmi2CallbackFunctions *cb, fmi2Boolean visible,
                                          fmi2Boolean logging) {
    (void)resources; (void)visible; (void)logging;
    if (type != fmi2ModelExchange || !guid || strcmp(guid, MODEL_GUID) != 0 || !cb) return NULL;
    Model *m = calloc(1, sizeof(Model));
    if (!m) return NULL;
    m->cb = *cb;
    snprintf(m->name, sizeof m->name, "%s", name ? name : "?");
    m->mode = INSTANTIATED;
    start(m);
    return m;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) { free(c); }

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                                           fmi2Real t0, fmi2Boolean stopDefined, fmi2Real stop) {
    Model *m = c;
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    CHECK_MODE(m, m->mode == INSTANTIATED, "fmi2SetupExperiment");
    m->time = t0;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Model *m = c;
    CHECK_MODE(m, m->mode == INSTANTIATED, "fmi2EnterInitializationMode");
    m->mode = INITIALIZATION;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Model *m = c;
    CHECK_MODE(m, m->mode == INITIALIZATION, "fmi2ExitInitializationMode");
    m->mode = EVENT;
    m->initial = 1;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) {
    Model *m = c;
    m->mode = TERMINATED;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    Model *m = c;
    double t = m->time;
    memset(m->r, 0, sizeof m->r);
    memset(m->i, 0, sizeof m->i);
    m->time = t;
    m->mode = INSTANTIATED;
    start(m);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                   fmi2Real v[]) {
    Model *m = c;
    trace_("fmi2GetReal");
    if (n > 0 && m->mode != INSTANTIATED) compute(m);
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_REAL) { logf_(m, fmi2Error, "fmi2GetReal: unknown value reference"); return fmi2Error; }
        v[k] = m->r[vr[k]];
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      fmi2Integer v[]) {
    Model *m = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] < N_REAL || vr[k] >= N_REAL + N_INT) { logf_(m, fmi2Error, "fmi2GetInteger: unknown value reference"); return fmi2Error; }
        v[k] = m->i[vr[k] - N_REAL];
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      fmi2Boolean v[]) {
    (void)vr; (void)v;
    if (n > 0) { logf_(c, fmi2Error, "fmi2GetBoolean: no Boolean variables"); return fmi2Error; }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                     fmi2String v[]) {
    (void)vr; (void)v;
    if (n > 0) { logf_(c, fmi2Error, "fmi2GetString: no String variables"); return fmi2Error; }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                   const fmi2Real v[]) {
    Model *m = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_REAL) { logf_(m, fmi2Error, "fmi2SetReal: unknown value reference"); return fmi2Error; }
        m->r[vr[k]] = v[k];
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      const fmi2Integer v[]) {
    Model *m = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] < N_REAL || vr[k] >= N_REAL + N_INT) { logf_(m, fmi2Error, "fmi2SetInteger: unknown value reference"); return fmi2Error; }
        m->i[vr[k] - N_REAL] = v[k];
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      const fmi2Boolean v[]) {
    (void)vr; (void)v;
    if (n > 0) { logf_(c, fmi2Error, "fmi2SetBoolean: no Boolean variables"); return fmi2Error; }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                     const fmi2String v[]) {
    (void)vr; (void)v;
    if (n > 0) { logf_(c, fmi2Error, "fmi2SetString: no String variables"); return fmi2Error; }
    return fmi2OK;
}

static fmi2Status unsupported(fmi2Component c, const char *fn) {
    logf_(c, fmi2Error, fn);
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return unsupported(c, "fmi2GetFMUstate is not supported"); }
FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)s; return unsupported(c, "fmi2SetFMUstate is not supported"); }
FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return unsupported(c, "fmi2FreeFMUstate is not supported"); }
FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { (void)s; (void)n; return unsupported(c, "fmi2SerializedFMUstateSize is not supported"); }
FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { (void)s; (void)b; (void)n; return unsupported(c, "fmi2SerializeFMUstate is not supported"); }
FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { (void)s; (void)b; (void)n; return unsupported(c, "fmi2DeSerializeFMUstate is not supported"); }
FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference a[], size_t na, const fmi2ValueReference b[], size_t nb, const fmi2Real dv[], fmi2Real df[]) {
#ifdef MODEL_DIRECTIONAL
    Model *m = c;
    trace_("fmi2GetDirectionalDerivative");
    CHECK_MODE(m, m->mode != INSTANTIATED, "fmi2GetDirectionalDerivative");
    if ((na && (!a || !df)) || (nb && (!b || !dv))) {
        logf_(m, fmi2Error, "fmi2GetDirectionalDerivative: a NULL array");
        return fmi2Error;
    }
    return directional(m, a, na, b, nb, dv, df);
#else
    (void)a; (void)na; (void)b; (void)nb; (void)dv; (void)df;
    return unsupported(c, "fmi2GetDirectionalDerivative is not supported");
#endif
}

FMI2_Export fmi2Status fmi2EnterEventMode(fmi2Component c) {
    Model *m = c;
    trace_("fmi2EnterEventMode");
    CHECK_MODE(m, m->mode == CONTINUOUS || m->mode == EVENT, "fmi2EnterEventMode");
    m->mode = EVENT;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    Model *m = c;
    trace_("fmi2NewDiscreteStates");
    CHECK_MODE(m, m->mode == EVENT, "fmi2NewDiscreteStates");
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    compute(m);
    event(m, info);
    m->initial = 0;
    compute(m);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    Model *m = c;
    trace_("fmi2EnterContinuousTimeMode");
    CHECK_MODE(m, m->mode == EVENT, "fmi2EnterContinuousTimeMode");
    m->mode = CONTINUOUS;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSet,
                                                   fmi2Boolean *enterEventMode,
                                                   fmi2Boolean *terminate) {
    Model *m = c;
    trace_("fmi2CompletedIntegratorStep");
    (void)noSet;
    CHECK_MODE(m, m->mode == CONTINUOUS, "fmi2CompletedIntegratorStep");
    *enterEventMode = fmi2False;
    *terminate = fmi2False;
#ifdef STEP_EVENT
    if (step_event(m)) *enterEventMode = fmi2True;
#endif
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) {
    Model *m = c;
    CHECK_MODE(m, m->mode == CONTINUOUS || m->mode == EVENT, "fmi2SetTime");
    m->time = t;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n) {
    Model *m = c;
    trace_("fmi2SetContinuousStates");
    CHECK_MODE(m, m->mode == CONTINUOUS, "fmi2SetContinuousStates");
    if (n != NX) { logf_(m, fmi2Error, "fmi2SetContinuousStates: wrong number of states"); return fmi2Error; }
    for (size_t k = 0; k < n; k++) m->r[STATE_VR[k]] = x[k];
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t n) {
    Model *m = c;
#ifdef LIE_STATUS
    {
        int lie;
        if (lie_status(m, &lie)) return (fmi2Status)lie;
    }
#endif
    if (n != NX) { logf_(m, fmi2Error, "fmi2GetDerivatives: wrong number of states"); return fmi2Error; }
    compute(m);
    for (size_t k = 0; k < n; k++) dx[k] = m->r[DER_VR[k]];
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n) {
    Model *m = c;
    double zz[NZ_ALLOC];
    if (n != NZ) { logf_(m, fmi2Error, "fmi2GetEventIndicators: wrong number of indicators"); return fmi2Error; }
    compute(m);
    indicators(m, zz);
    for (size_t k = 0; k < n; k++) z[k] = zz[k];
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    Model *m = c;
    if (n != NX) { logf_(m, fmi2Error, "fmi2GetContinuousStates: wrong number of states"); return fmi2Error; }
    for (size_t k = 0; k < n; k++) x[k] = m->r[STATE_VR[k]];
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    Model *m = c;
    if (n != NX) { logf_(m, fmi2Error, "fmi2GetNominalsOfContinuousStates: wrong number of states"); return fmi2Error; }
    for (size_t k = 0; k < n; k++) x[k] = NOMINAL[k];
    return fmi2OK;
}

/* Co-Simulation: not this FMU's interface. */
FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) { (void)vr; (void)n; (void)o; (void)v; return unsupported(c, "Model Exchange only"); }
FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) { (void)vr; (void)n; (void)o; (void)v; return unsupported(c, "Model Exchange only"); }
FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean nsp) { (void)t; (void)h; (void)nsp; return unsupported(c, "Model Exchange only"); }
FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "Model Exchange only"); }
FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) { (void)k; (void)v; return unsupported(c, "Model Exchange only"); }
FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) { (void)k; (void)v; return unsupported(c, "Model Exchange only"); }
FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) { (void)k; (void)v; return unsupported(c, "Model Exchange only"); }
FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) { (void)k; (void)v; return unsupported(c, "Model Exchange only"); }
FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) { (void)k; (void)v; return unsupported(c, "Model Exchange only"); }

/* A small third-party-style FMI 2.0 Co-Simulation FMU written in C, for the
 * master's tests: y = k * u (direct feedthrough). Parameter `mode` makes it
 * misbehave from t >= fail_time: 1 = fmi2DoStep returns fmi2Error, 2 = the
 * output becomes NaN, 3 = fmi2DoStep returns fmi2Fatal, 4 = fmi2DoStep never
 * returns. Build with
 * -DOMIT_DOSTEP to get a library that lacks fmi2DoStep. It logs through the
 * importer's printf-style logger with real format arguments. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#ifndef GUID
#define GUID "{3rd-party-gain-0001}"
#endif

typedef struct {
    double u, k, fail_time, time;
    int mode;
    fmi2CallbackFunctions cb;
    char name[64];
} Gain;

#define EXPORT __attribute__((visibility("default")))

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi2OK;
}

EXPORT fmi2Component fmi2Instantiate(fmi2String name, int type, fmi2String guid, fmi2String res,
                                     const fmi2CallbackFunctions *cb, fmi2Boolean visible,
                                     fmi2Boolean logging) {
    (void)res; (void)visible; (void)logging;
    if (!cb || type != 1) return NULL;
    if (!guid || strcmp(guid, GUID) != 0) {
        if (cb->logger)
            cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                       "wrong GUID %s, expected %s", guid ? guid : "(null)", GUID);
        return NULL;
    }
    Gain *g = (Gain *)calloc(1, sizeof(Gain));
    g->k = 2.0;
    g->fail_time = 1.0;
    g->cb = *cb;
    strncpy(g->name, name ? name : "gain", sizeof g->name - 1);
    return g;
}

EXPORT void fmi2FreeInstance(fmi2Component c) { free(c); }

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0,
                                      fmi2Boolean sd, fmi2Real t1) {
    (void)td; (void)tol; (void)sd; (void)t1;
    ((Gain *)c)->time = t0;
    return fmi2OK;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2OK; }

static double output(const Gain *g) {
    if (g->mode == 2 && g->time >= g->fail_time) return NAN;
    return g->k * g->u;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Gain *g = (Gain *)c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: v[i] = g->u; break;
        case 1: v[i] = output(g); break;
        case 2: v[i] = g->k; break;
        case 3: v[i] = g->fail_time; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Gain *g = (Gain *)c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: g->u = v[i]; break;
        case 2: g->k = v[i]; break;
        case 3: g->fail_time = v[i]; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 4) return fmi2Error;
        v[i] = ((Gain *)c)->mode;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 4) return fmi2Error;
        ((Gain *)c)->mode = v[i];
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v;
    return n == 0 ? fmi2OK : fmi2Error;
}
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v;
    return n == 0 ? fmi2OK : fmi2Error;
}
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)c; (void)vr; (void)v;
    return n == 0 ? fmi2OK : fmi2Error;
}
EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)c; (void)vr; (void)v;
    return n == 0 ? fmi2OK : fmi2Error;
}

#ifndef OMIT_DOSTEP
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Gain *g = (Gain *)c;
    (void)no_prior;
    if (g->mode == 1 && t + 0.5 * h >= g->fail_time) {
        g->cb.logger(g->cb.componentEnvironment, g->name, fmi2Error, "logStatusError",
                     "step at t = %g failed on purpose (mode %d, fail_time %g)", t, g->mode, g->fail_time);
        return fmi2Error;
    }
    if (g->mode == 4 && t + 0.5 * h >= g->fail_time) {
        volatile int spin = 1;
        while (spin) {
        }
    }
    if (g->mode == 3 && t + 0.5 * h >= g->fail_time) {
        g->cb.logger(g->cb.componentEnvironment, g->name, fmi2Fatal, "logStatusFatal",
                     "fatal at t = %g", t);
        return fmi2Fatal;
    }
    g->time = t + h;
    return fmi2OK;
}
#endif

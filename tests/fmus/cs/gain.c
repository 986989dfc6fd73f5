/* A small third-party-style FMI 2.0 Co-Simulation FMU written in C, for the
 * master's tests: y = k * u (direct feedthrough). Parameter `mode` makes it
 * misbehave from t >= fail_time: 1 = fmi2DoStep returns fmi2Error, 2 = the
 * output becomes NaN, 3 = fmi2DoStep returns fmi2Fatal (and any later call
 * on the instance is written to $GAIN_AFTER_FATAL), 4 = fmi2DoStep never
 * returns, 5 = the FMU finishes: fmi2DoStep returns fmi2Discard halfway
 * through the step and fmi2GetBooleanStatus(fmi2Terminated) says true (as
 * the Reference-FMUs' Stair does), 6 = fmi2Discard without terminating,
 * 7 = fmi2Discard without terminating for every step longer than fail_time
 * (seconds here), the others taken. fmi2GetFMUstate / fmi2SetFMUstate /
 * fmi2FreeFMUstate copy the whole instance (gain.xml leaves
 * canGetAndSetFMUstate out: a test that rolls back declares it).
 * Strings: parameter `label` and output `label_out` (= label), input
 * `text_in` and output `echo` (= text_in, direct feedthrough); a local
 * `steps` counts the steps; the Enumeration parameter `scale` (VR 10, items
 * single = 1, double = 2) multiplies y. Build with -DOMIT_DOSTEP to get a library that
 * lacks fmi2DoStep, -DNULL_VERSION / -DNULL_PLATFORM for one whose
 * fmi2GetVersion / fmi2GetTypesPlatform returns NULL. It logs through the
 * importer's printf-style logger with real format arguments. */
#include <math.h>
#include <stdio.h>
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
    int mode, terminated, steps, fatal, scale;
    fmi2CallbackFunctions cb;
    char name[64];
    char label[64];
    char text_in[64];
} Gain;

#define EXPORT __attribute__((visibility("default")))

/* After fmi2Fatal the standard allows no further call on the instance, not
 * even fmi2FreeInstance: each one is appended to the file $GAIN_AFTER_FATAL
 * names, so a test sees a master that calls on. */
static void after_fatal(fmi2Component c, const char *fn) {
    const char *path;
    FILE *f;
    if (!c || !((Gain *)c)->fatal || !(path = getenv("GAIN_AFTER_FATAL"))) return;
    if ((f = fopen(path, "a"))) {
        fprintf(f, "%s\n", fn);
        fclose(f);
    }
}
#define CALLED(c) after_fatal((c), __func__)

#ifdef NULL_PLATFORM
EXPORT const char *fmi2GetTypesPlatform(void) { return NULL; }
#else
EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
#endif
#ifdef NULL_VERSION
EXPORT const char *fmi2GetVersion(void) { return NULL; }
#else
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }
#endif

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) { CALLED(c);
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
    g->scale = 1;
    g->fail_time = 1.0;
    strcpy(g->label, "gain");
    g->cb = *cb;
    strncpy(g->name, name ? name : "gain", sizeof g->name - 1);
    return g;
}

EXPORT void fmi2FreeInstance(fmi2Component c) { CALLED(c); free(c); }

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0,
                                      fmi2Boolean sd, fmi2Real t1) { CALLED(c);
    (void)td; (void)tol; (void)sd; (void)t1;
    ((Gain *)c)->time = t0;
    return fmi2OK;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { CALLED(c); (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) { CALLED(c); (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { CALLED(c); (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2Reset(fmi2Component c) { CALLED(c); (void)c; return fmi2OK; }

static double output(const Gain *g) {
    if (g->mode == 2 && g->time >= g->fail_time) return NAN;
    return g->k * g->u * g->scale;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) { CALLED(c);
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

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) { CALLED(c);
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

EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) { CALLED(c);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 4) v[i] = ((Gain *)c)->mode;
        else if (vr[i] == 9) v[i] = ((Gain *)c)->steps;
        else if (vr[i] == 10) v[i] = ((Gain *)c)->scale;
        else return fmi2Error;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) { CALLED(c);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 4) ((Gain *)c)->mode = v[i];
        else if (vr[i] == 10 && (v[i] == 1 || v[i] == 2)) ((Gain *)c)->scale = v[i];
        else return fmi2Error;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) { CALLED(c);
    (void)c; (void)vr; (void)v;
    return n == 0 ? fmi2OK : fmi2Error;
}
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) { CALLED(c);
    (void)c; (void)vr; (void)v;
    return n == 0 ? fmi2OK : fmi2Error;
}
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { CALLED(c);
    Gain *g = (Gain *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 5 || vr[i] == 6) v[i] = g->label;
        else if (vr[i] == 7 || vr[i] == 8) v[i] = g->text_in;
        else return fmi2Error;
    }
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { CALLED(c);
    Gain *g = (Gain *)c;
    for (size_t i = 0; i < n; i++) {
        if (!v[i]) return fmi2Error;
        if (vr[i] == 5) { strncpy(g->label, v[i], sizeof g->label - 1); }
        else if (vr[i] == 7) { strncpy(g->text_in, v[i], sizeof g->text_in - 1); }
        else return fmi2Error;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { CALLED(c);
    if (!s) return fmi2Error;
    if (!*s) *s = malloc(sizeof(Gain));
    if (!*s) return fmi2Error;
    memcpy(*s, c, sizeof(Gain));
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { CALLED(c);
    if (!s) return fmi2Error;
    memcpy(c, s, sizeof(Gain));
    return fmi2OK;
}
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { CALLED(c);
    (void)c;
    if (s) { free(*s); *s = NULL; }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, int kind, fmi2Boolean *v) { CALLED(c);
    if (kind != 3) return fmi2Discard;
    *v = ((Gain *)c)->terminated;
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, int kind, fmi2Real *v) { CALLED(c);
    if (kind != 2) return fmi2Discard;
    *v = ((Gain *)c)->time;
    return fmi2OK;
}

#ifndef OMIT_DOSTEP
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) { CALLED(c);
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
        g->fatal = 1;
        return fmi2Fatal;
    }
    if (g->mode == 7 && h > g->fail_time * (1 + 1e-12)) {
        g->time = t;
        return fmi2Discard;
    }
    if ((g->mode == 5 || g->mode == 6) && t + 0.5 * h >= g->fail_time) {
        g->time = t + 0.5 * h;
        g->terminated = g->mode == 5;
        return fmi2Discard;
    }
    g->time = t + h;
    g->steps++;
    return fmi2OK;
}
#endif

/* One mass of the two-mass oscillator split force–displacement, an FMI 2.0
 * Co-Simulation FMU written in C for the master's coupling tests
 * (tests/test_oscillator.py, variables and model description in
 * tests/oscillator.py):
 *
 *     m·a = −k·x − d·v + F_in − F_out,   F_out = kc·(x − x_in) + dc·(v − v_in)
 *
 * F_out is the force of a spring–damper from this mass to a neighbour whose
 * displacement and velocity are the inputs x_in, v_in (direct feedthrough);
 * F_in is a force from outside. The left mass has kc = dc = 0 and takes the
 * right mass's F_out as F_in; the right mass takes the left's x, v.
 *
 * Each fmi2DoStep integrates with classical Runge–Kutta, N_SUB substeps,
 * the inputs held — or ramped, u + u̇·(t − t_k), when
 * fmi2SetRealInputDerivatives gave a first derivative for this step
 * (canInterpolateInputs; the rates hold for one step). The outputs' first
 * time derivatives come from fmi2GetRealOutputDerivatives; the FMU state
 * (fmi2Get/Set/FreeFMUstate) is a copy of the instance. Every call checks
 * its mode and value references and refuses non-finite values. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define GUID "{cs-oscillator-1}"
#define N_SUB 20

/* Real value references, in the order of tests/oscillator.py's table. */
enum { X, V, F_OUT, F_IN, X_IN, V_IN, M, K, D, KC, DC, X0, V0, N_REAL };

typedef enum { INSTANTIATED, INITIALIZATION, STEP, TERMINATED } Mode;

typedef struct {
    double r[N_REAL];
    double rate[N_REAL]; /* first derivatives of the inputs, this step only */
    double time;
    Mode mode;
    fmi2CallbackFunctions cb;
    char name[64];
} Osc;

static void say(Osc *o, fmi2Status s, const char *msg) {
    if (o->cb.logger) o->cb.logger(o->cb.componentEnvironment, o->name, s, "logStatusError", "%s", msg);
}

static fmi2Status fail(Osc *o, const char *msg) {
    say(o, fmi2Error, msg);
    return fmi2Error;
}

static int is_input(fmi2ValueReference vr) { return vr == F_IN || vr == X_IN || vr == V_IN; }
static int is_parameter(fmi2ValueReference vr) { return vr >= M && vr < N_REAL; }

static void start(Osc *o) {
    memset(o->r, 0, sizeof o->r);
    memset(o->rate, 0, sizeof o->rate);
    o->r[M] = 1.0;
    o->r[K] = 10.0;
    o->r[D] = 0.1;
}

/* The coupling force at offset tau into the step, with the states given. */
static double coupling(const Osc *o, double x, double v, double tau) {
    double x_in = o->r[X_IN] + o->rate[X_IN] * tau, v_in = o->r[V_IN] + o->rate[V_IN] * tau;
    return o->r[KC] * (x - x_in) + o->r[DC] * (v - v_in);
}

static double accel(const Osc *o, double x, double v, double tau) {
    double f_in = o->r[F_IN] + o->rate[F_IN] * tau;
    return (-o->r[K] * x - o->r[D] * v + f_in - coupling(o, x, v, tau)) / o->r[M];
}

static void outputs(Osc *o) { o->r[F_OUT] = coupling(o, o->r[X], o->r[V], 0.0); }

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi2OK;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                                          const fmi2CallbackFunctions *cb, fmi2Boolean visible,
                                          fmi2Boolean logging) {
    (void)res; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || !guid || strcmp(guid, GUID) != 0 || !cb) return NULL;
    Osc *o = calloc(1, sizeof(Osc));
    if (!o) return NULL;
    o->cb = *cb;
    snprintf(o->name, sizeof o->name, "%s", name ? name : "?");
    o->mode = INSTANTIATED;
    start(o);
    return o;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) { free(c); }

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real t0,
                                           fmi2Boolean stop_defined, fmi2Real stop) {
    Osc *o = c;
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    if (o->mode != INSTANTIATED) return fail(o, "fmi2SetupExperiment called in the wrong mode");
    if (!isfinite(t0)) return fail(o, "fmi2SetupExperiment: the start time is not finite");
    o->time = t0;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Osc *o = c;
    if (o->mode != INSTANTIATED) return fail(o, "fmi2EnterInitializationMode called in the wrong mode");
    o->mode = INITIALIZATION;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Osc *o = c;
    if (o->mode != INITIALIZATION) return fail(o, "fmi2ExitInitializationMode called in the wrong mode");
    if (!(o->r[M] > 0.0)) return fail(o, "fmi2ExitInitializationMode: the mass m must be positive");
    o->r[X] = o->r[X0];
    o->r[V] = o->r[V0];
    o->mode = STEP;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) {
    ((Osc *)c)->mode = TERMINATED;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    Osc *o = c;
    start(o);
    o->time = 0.0;
    o->mode = INSTANTIATED;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Osc *o = c;
    if (o->mode == INSTANTIATED || o->mode == INITIALIZATION) {
        o->r[X] = o->r[X0];
        o->r[V] = o->r[V0];
    }
    outputs(o);
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_REAL) return fail(o, "fmi2GetReal: unknown value reference");
        v[k] = o->r[vr[k]];
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Osc *o = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_REAL || !(is_input(vr[k]) || is_parameter(vr[k])))
            return fail(o, "fmi2SetReal: not an input or parameter value reference");
        if (is_parameter(vr[k]) && o->mode != INSTANTIATED && o->mode != INITIALIZATION)
            return fail(o, "fmi2SetReal: a parameter set after initialization");
        if (!isfinite(v[k])) return fail(o, "fmi2SetReal: the value is not finite");
    }
    for (size_t k = 0; k < n; k++) o->r[vr[k]] = v[k];
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                                   const fmi2Integer order[], const fmi2Real v[]) {
    Osc *o = c;
    if (o->mode != STEP && o->mode != INITIALIZATION)
        return fail(o, "fmi2SetRealInputDerivatives called in the wrong mode");
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_REAL || !is_input(vr[k])) return fail(o, "fmi2SetRealInputDerivatives: not an input");
        if (order[k] != 1) return fail(o, "fmi2SetRealInputDerivatives: only order 1 is supported");
        if (!isfinite(v[k])) return fail(o, "fmi2SetRealInputDerivatives: the value is not finite");
    }
    for (size_t k = 0; k < n; k++) o->rate[vr[k]] = v[k];
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                                    const fmi2Integer order[], fmi2Real v[]) {
    Osc *o = c;
    if (o->mode != STEP) return fail(o, "fmi2GetRealOutputDerivatives called in the wrong mode");
    double x = o->r[X], vel = o->r[V], a = accel(o, x, vel, 0.0);
    for (size_t k = 0; k < n; k++) {
        if (order[k] != 1) return fail(o, "fmi2GetRealOutputDerivatives: only order 1 is supported");
        switch (vr[k]) {
        case X: v[k] = vel; break;
        case V: v[k] = a; break;
        case F_OUT: v[k] = o->r[KC] * (vel - o->rate[X_IN]) + o->r[DC] * (a - o->rate[V_IN]); break;
        default: return fail(o, "fmi2GetRealOutputDerivatives: not an output");
        }
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Osc *o = c;
    (void)no_prior;
    if (o->mode != STEP) return fail(o, "fmi2DoStep called in the wrong mode");
    if (!(h > 0.0) || !isfinite(h) || fabs(t - o->time) > 1e-9 * fmax(1.0, fabs(t)))
        return fail(o, "fmi2DoStep: the step does not start at the FMU's time or is not positive");
    double x = o->r[X], v = o->r[V], dt = h / N_SUB;
    for (int s = 0; s < N_SUB; s++) {
        double tau = s * dt;
        double k1x = v, k1v = accel(o, x, v, tau);
        double k2x = v + 0.5 * dt * k1v, k2v = accel(o, x + 0.5 * dt * k1x, k2x, tau + 0.5 * dt);
        double k3x = v + 0.5 * dt * k2v, k3v = accel(o, x + 0.5 * dt * k2x, k3x, tau + 0.5 * dt);
        double k4x = v + dt * k3v, k4v = accel(o, x + dt * k3x, k4x, tau + dt);
        x += dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
    o->r[X] = x;
    o->r[V] = v;
    o->time = t + h;
    memset(o->rate, 0, sizeof o->rate);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    Osc *o = c;
    if (!s) return fail(o, "fmi2GetFMUstate: no state pointer");
    if (!*s) *s = malloc(sizeof(Osc));
    if (!*s) return fail(o, "fmi2GetFMUstate: out of memory");
    memcpy(*s, o, sizeof(Osc));
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    Osc *o = c;
    if (!s) return fail(o, "fmi2SetFMUstate: no state");
    fmi2CallbackFunctions cb = o->cb;
    memcpy(o, s, sizeof(Osc));
    o->cb = cb;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)c;
    if (s) {
        free(*s);
        *s = NULL;
    }
    return fmi2OK;
}

static fmi2Status unsupported(fmi2Component c, const char *fn) { return fail(c, fn); }

/* No Integer, Boolean or String variables. */
FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) { (void)vr; (void)v; return n ? unsupported(c, "fmi2GetInteger: no Integer variables") : fmi2OK; }
FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) { (void)vr; (void)v; return n ? unsupported(c, "fmi2GetBoolean: no Boolean variables") : fmi2OK; }
FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { (void)vr; (void)v; return n ? unsupported(c, "fmi2GetString: no String variables") : fmi2OK; }
FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) { (void)vr; (void)v; return n ? unsupported(c, "fmi2SetInteger: no Integer variables") : fmi2OK; }
FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) { (void)vr; (void)v; return n ? unsupported(c, "fmi2SetBoolean: no Boolean variables") : fmi2OK; }
FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { (void)vr; (void)v; return n ? unsupported(c, "fmi2SetString: no String variables") : fmi2OK; }
FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { (void)s; (void)n; return unsupported(c, "fmi2SerializedFMUstateSize is not supported"); }
FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { (void)s; (void)b; (void)n; return unsupported(c, "fmi2SerializeFMUstate is not supported"); }
FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { (void)b; (void)n; (void)s; return unsupported(c, "fmi2DeSerializeFMUstate is not supported"); }
FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference a[], size_t na, const fmi2ValueReference b[], size_t nb, const fmi2Real dv[], fmi2Real df[]) { (void)a; (void)na; (void)b; (void)nb; (void)dv; (void)df; return unsupported(c, "fmi2GetDirectionalDerivative is not supported"); }
FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep: steps are synchronous"); }
FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) { (void)k; (void)v; return unsupported(c, "fmi2GetStatus: steps are synchronous"); }
FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) { (void)k; (void)v; return unsupported(c, "fmi2GetRealStatus: steps are synchronous"); }
FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) { (void)k; (void)v; return unsupported(c, "fmi2GetIntegerStatus: steps are synchronous"); }
FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) { (void)k; (void)v; return unsupported(c, "fmi2GetBooleanStatus: steps are synchronous"); }
FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) { (void)k; (void)v; return unsupported(c, "fmi2GetStringStatus: steps are synchronous"); }

/* Model Exchange: not this FMU's interface. */
FMI2_Export fmi2Status fmi2EnterEventMode(fmi2Component c) { return unsupported(c, "Co-Simulation only"); }
FMI2_Export fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *i) { (void)i; return unsupported(c, "Co-Simulation only"); }
FMI2_Export fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { return unsupported(c, "Co-Simulation only"); }
FMI2_Export fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean n, fmi2Boolean *e, fmi2Boolean *t) { (void)n; (void)e; (void)t; return unsupported(c, "Co-Simulation only"); }
FMI2_Export fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { (void)t; return unsupported(c, "Co-Simulation only"); }
FMI2_Export fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n) { (void)x; (void)n; return unsupported(c, "Co-Simulation only"); }
FMI2_Export fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real d[], size_t n) { (void)d; (void)n; return unsupported(c, "Co-Simulation only"); }
FMI2_Export fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n) { (void)z; (void)n; return unsupported(c, "Co-Simulation only"); }
FMI2_Export fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n) { (void)x; (void)n; return unsupported(c, "Co-Simulation only"); }
FMI2_Export fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n) { (void)x; (void)n; return unsupported(c, "Co-Simulation only"); }

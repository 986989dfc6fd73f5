/* An FMI 3.0 framework for the tests' FMUs of every type and of arrays,
 * Co-Simulation and Model Exchange, written against the standard's
 * fmi3Functions.h as FMPy ships it. A model file defines its variable
 * table VARS (value reference, type, settable, and a size: fixed, or the
 * value of a UInt64 structural parameter), NX states (the elements of
 * STATE_VR, whose derivatives are DER_VR), includes this, and defines
 *   start(m)        start values (also after fmi3Reset),
 *   compute(m)      outputs and derivatives from inputs, parameters, states,
 * Co-Simulation integrates the states with classical Runge-Kutta
 * (N_SUB substeps per fmi3DoStep). Each call checks its value references,
 * their types and the number of values against the table, and refuses a
 * set of anything but inputs and parameters. fmi3GetFMUState and
 * fmi3SetFMUState copy the instance. The functions not written
 * here are generated as stubs returning fmi3Error (types_fmus.py). */
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

typedef enum { F32, F64, I8, U8, I16, U16, I32, U32, I64, U64, BOOL, STR, BIN, ENUM } Ty;

/* One variable: fixed size `n`, or (n == 0) as many elements as the UInt64
 * structural parameter with value reference `dim_vr` says. */
typedef struct {
    fmi3ValueReference vr;
    Ty ty;
    int settable;
    size_t n;
    fmi3ValueReference dim_vr;
} Var;

/* The model's table, written by types_fmus.py. */
#include "vars_table.h"

#define MAXN 64
#define MAXTEXT 128

typedef union {
    double f64;
    int64_t i64;
    uint64_t u64;
} Cell;

typedef enum { INSTANTIATED, CONFIGURATION, INITIALIZATION, STEP, EVENT, CONTINUOUS, TERMINATED } Mode;

typedef struct Model {
    Cell v[N_VARS][MAXN];
    char text[N_VARS][MAXTEXT];
    size_t text_len[N_VARS];
    double time;
    Mode mode;
    int cs;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} Model;

static void logf_(Model *m, fmi3Status s, const char *msg) {
    if (m && m->log) m->log(m->env, s, "logStatusError", msg);
}

static int find(fmi3ValueReference vr) {
    for (int k = 0; k < N_VARS; k++)
        if (VARS[k].vr == vr) return k;
    return -1;
}

static size_t size_of(Model *m, int k) {
    if (VARS[k].n) return VARS[k].n;
    int d = find(VARS[k].dim_vr);
    return d < 0 ? 0 : (size_t)m->v[d][0].u64;
}

/* The value of element e of variable vr (must exist). */
#define VAL(m, vr, e) ((m)->v[find(vr)][(e)])

static void start(Model *m);
static void compute(Model *m);

/* The states and derivatives as flat vectors (the elements of STATE_VR /
 * DER_VR in order). */
static size_t nx(Model *m) {
    size_t n = 0;
    for (size_t j = 0; j < sizeof STATE_VR / sizeof STATE_VR[0]; j++) n += size_of(m, find(STATE_VR[j]));
    return NX_ENABLED ? n : 0;
}

static void states(Model *m, double *x, int get, const fmi3ValueReference *vrs) {
    size_t at = 0;
    for (size_t j = 0; j < sizeof STATE_VR / sizeof STATE_VR[0]; j++) {
        int k = find(vrs[j]);
        for (size_t e = 0; e < size_of(m, k); e++, at++) {
            if (get)
                x[at] = m->v[k][e].f64;
            else
                m->v[k][e].f64 = x[at];
        }
    }
}

/* Which modes a call is allowed in. */
#define CHECK(m, cond, fn)                                          \
    do {                                                            \
        if (!(cond)) {                                              \
            logf_(m, fmi3Error, fn " called in the wrong mode");    \
            return fmi3Error;                                       \
        }                                                           \
    } while (0)

static fmi3Instance instantiate(fmi3String token, fmi3InstanceEnvironment env, fmi3LogMessageCallback log, int cs) {
    Model *m = calloc(1, sizeof(Model));
    if (!m) return NULL;
    m->env = env;
    m->log = log;
    m->cs = cs;
    if (!token || strcmp(token, MODEL_GUID) != 0) {
        logf_(m, fmi3Error, "wrong instantiation token");
        free(m);
        return NULL;
    }
    start(m);
    m->mode = INSTANTIATED;
    return m;
}

FMI3_Export const char *fmi3GetVersion(void) { return fmi3Version; }

FMI3_Export fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi3OK;
}

FMI3_Export fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String res,
                                                      fmi3Boolean visible, fmi3Boolean logging,
                                                      fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    (void)name; (void)res; (void)visible; (void)logging;
    return instantiate(token, env, log, 0);
}

FMI3_Export fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String res,
                                                     fmi3Boolean visible, fmi3Boolean logging,
                                                     fmi3Boolean event_mode, fmi3Boolean early,
                                                     const fmi3ValueReference req[], size_t n_req,
                                                     fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                                     fmi3IntermediateUpdateCallback upd) {
    (void)name; (void)res; (void)visible; (void)logging; (void)event_mode; (void)early; (void)req;
    (void)n_req; (void)upd;
    return instantiate(token, env, log, 1);
}

FMI3_Export fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String res,
                                                          fmi3Boolean visible, fmi3Boolean logging,
                                                          fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                                          fmi3ClockUpdateCallback clock,
                                                          fmi3LockPreemptionCallback lock,
                                                          fmi3UnlockPreemptionCallback unlock) {
    (void)name; (void)token; (void)res; (void)visible; (void)logging; (void)env; (void)log; (void)clock;
    (void)lock; (void)unlock;
    return NULL;
}

FMI3_Export void fmi3FreeInstance(fmi3Instance c) { free(c); }

/* The FMU state is a copy of the whole instance (it holds no pointers of
 * its own: the environment and logger stay the importer's). A model
 * declares canGetAndSetFMUState only where a test builds it so
 * (types_fmus.build(…, rollback=True)). */
FMI3_Export fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state) {
    Model *m = c;
    if (!m || !state) return fmi3Error;
    Model *s = *state ? (Model *)*state : malloc(sizeof(Model));
    if (!s) {
        logf_(m, fmi3Error, "fmi3GetFMUState: out of memory");
        return fmi3Error;
    }
    memcpy(s, m, sizeof(Model));
    *state = s;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state) {
    Model *m = c;
    if (!m) return fmi3Error;
    if (!state) {
        logf_(m, fmi3Error, "fmi3SetFMUState: the state is NULL");
        return fmi3Error;
    }
    fmi3InstanceEnvironment env = m->env;
    fmi3LogMessageCallback log = m->log;
    memcpy(m, state, sizeof(Model));
    m->env = env;
    m->log = log;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state) {
    (void)c;
    if (state) {
        free(*state);
        *state = NULL;
    }
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) {
    Model *m = c;
    CHECK(m, m->mode == INSTANTIATED, "fmi3EnterConfigurationMode");
    m->mode = CONFIGURATION;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) {
    Model *m = c;
    CHECK(m, m->mode == CONFIGURATION, "fmi3ExitConfigurationMode");
    for (int k = 0; k < N_VARS; k++)
        if (size_of(m, k) > MAXN) {
            logf_(m, fmi3Error, "an array would have more than 64 elements");
            return fmi3Error;
        }
    m->mode = INSTANTIATED;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tol_def, fmi3Float64 tol,
                                                   fmi3Float64 t0, fmi3Boolean stop_def, fmi3Float64 stop) {
    Model *m = c;
    (void)tol_def; (void)tol; (void)stop_def; (void)stop;
    CHECK(m, m->mode == INSTANTIATED, "fmi3EnterInitializationMode");
    m->time = t0;
    m->mode = INITIALIZATION;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    Model *m = c;
    CHECK(m, m->mode == INITIALIZATION, "fmi3ExitInitializationMode");
    compute(m);
    m->mode = m->cs ? STEP : EVENT;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3Terminate(fmi3Instance c) {
    ((Model *)c)->mode = TERMINATED;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3Reset(fmi3Instance c) {
    Model *m = c;
    start(m);
    m->mode = INSTANTIATED;
    return fmi3OK;
}

/* Check a get or set of nvr value references of type ty with nv values. */
static fmi3Status check_call(Model *m, const fmi3ValueReference vr[], size_t nvr, size_t nv, Ty ty, int set,
                             const char *fn) {
    size_t total = 0;
    char msg[160];
    if (set && m->mode == TERMINATED) {
        snprintf(msg, sizeof msg, "%s called after fmi3Terminate", fn);
        logf_(m, fmi3Error, msg);
        return fmi3Error;
    }
    for (size_t j = 0; j < nvr; j++) {
        int k = find(vr[j]);
        if (k < 0 || VARS[k].ty != ty) {
            snprintf(msg, sizeof msg, "%s: value reference %u is not a variable of this type", fn, vr[j]);
            logf_(m, fmi3Error, msg);
            return fmi3Error;
        }
        if (set && !VARS[k].settable) {
            snprintf(msg, sizeof msg, "%s: value reference %u cannot be set", fn, vr[j]);
            logf_(m, fmi3Error, msg);
            return fmi3Error;
        }
        if (set && VARS[k].settable == 2 && m->mode != CONFIGURATION && m->mode != INSTANTIATED) {
            snprintf(msg, sizeof msg, "%s: structural parameter %u is set before the initialization only", fn, vr[j]);
            logf_(m, fmi3Error, msg);
            return fmi3Error;
        }
        total += size_of(m, k);
    }
    if (total != nv) {
        snprintf(msg, sizeof msg, "%s: %zu values for %zu elements", fn, nv, total);
        logf_(m, fmi3Error, msg);
        return fmi3Error;
    }
    return fmi3OK;
}

/* Getters and setters of the numeric types: the cell's field F as C type T. */
#define NUMERIC(NAME, T, TY, F)                                                                          \
    FMI3_Export fmi3Status fmi3Get##NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,     \
                                         T values[], size_t nv) {                                       \
        Model *m = c;                                                                                   \
        if (check_call(m, vr, nvr, nv, TY, 0, "fmi3Get" #NAME) != fmi3OK) return fmi3Error;             \
        if (m->mode != INSTANTIATED && m->mode != CONFIGURATION && m->mode != TERMINATED) compute(m);         \
        size_t at = 0;                                                                                  \
        for (size_t j = 0; j < nvr; j++) {                                                              \
            int k = find(vr[j]);                                                                        \
            for (size_t e = 0; e < size_of(m, k); e++) values[at++] = (T)m->v[k][e].F;                  \
        }                                                                                               \
        return fmi3OK;                                                                                  \
    }                                                                                                   \
    FMI3_Export fmi3Status fmi3Set##NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,     \
                                         const T values[], size_t nv) {                                 \
        Model *m = c;                                                                                   \
        if (check_call(m, vr, nvr, nv, TY, 1, "fmi3Set" #NAME) != fmi3OK) return fmi3Error;             \
        size_t at = 0;                                                                                  \
        for (size_t j = 0; j < nvr; j++) {                                                              \
            int k = find(vr[j]);                                                                        \
            for (size_t e = 0; e < size_of(m, k); e++) m->v[k][e].F = values[at++];                     \
        }                                                                                               \
        return fmi3OK;                                                                                  \
    }

NUMERIC(Float32, fmi3Float32, F32, f64)
NUMERIC(Float64, fmi3Float64, F64, f64)
NUMERIC(Int8, fmi3Int8, I8, i64)
NUMERIC(UInt8, fmi3UInt8, U8, u64)
NUMERIC(Int16, fmi3Int16, I16, i64)
NUMERIC(UInt16, fmi3UInt16, U16, u64)
NUMERIC(Int32, fmi3Int32, I32, i64)
NUMERIC(UInt32, fmi3UInt32, U32, u64)
NUMERIC(UInt64, fmi3UInt64, U64, u64)
NUMERIC(Boolean, fmi3Boolean, BOOL, u64)

/* Int64 serves Int64 and Enumeration variables. */
FMI3_Export fmi3Status fmi3GetInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Int64 values[],
                                    size_t nv) {
    Model *m = c;
    size_t at = 0;
    for (size_t j = 0; j < nvr; j++) {
        int k = find(vr[j]);
        Ty ty = k < 0 ? I64 : VARS[k].ty;
        if (check_call(m, &vr[j], 1, k < 0 ? 0 : size_of(m, k), ty == ENUM ? ENUM : I64, 0, "fmi3GetInt64"))
            return fmi3Error;
        if (m->mode != INSTANTIATED && m->mode != CONFIGURATION && m->mode != TERMINATED) compute(m);
        for (size_t e = 0; e < size_of(m, k); e++) {
            if (at >= nv) return fmi3Error;
            values[at++] = m->v[k][e].i64;
        }
    }
    return at == nv ? fmi3OK : fmi3Error;
}

FMI3_Export fmi3Status fmi3SetInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int64 values[], size_t nv) {
    Model *m = c;
    size_t at = 0;
    for (size_t j = 0; j < nvr; j++) {
        int k = find(vr[j]);
        Ty ty = k < 0 ? I64 : VARS[k].ty;
        if (check_call(m, &vr[j], 1, k < 0 ? 0 : size_of(m, k), ty == ENUM ? ENUM : I64, 1, "fmi3SetInt64"))
            return fmi3Error;
        for (size_t e = 0; e < size_of(m, k); e++) {
            if (at >= nv) return fmi3Error;
            m->v[k][e].i64 = values[at++];
        }
    }
    return at == nv ? fmi3OK : fmi3Error;
}

FMI3_Export fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                     fmi3String values[], size_t nv) {
    Model *m = c;
    if (check_call(m, vr, nvr, nv, STR, 0, "fmi3GetString") != fmi3OK) return fmi3Error;
    if (m->mode != INSTANTIATED && m->mode != CONFIGURATION && m->mode != TERMINATED) compute(m);
    for (size_t j = 0; j < nvr; j++) values[j] = m->text[find(vr[j])];
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                     const fmi3String values[], size_t nv) {
    Model *m = c;
    if (check_call(m, vr, nvr, nv, STR, 1, "fmi3SetString") != fmi3OK) return fmi3Error;
    for (size_t j = 0; j < nvr; j++) {
        if (!values[j] || strlen(values[j]) >= MAXTEXT) return fmi3Error;
        strcpy(m->text[find(vr[j])], values[j]);
    }
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t sizes[],
                                     fmi3Binary values[], size_t nv) {
    Model *m = c;
    if (check_call(m, vr, nvr, nv, BIN, 0, "fmi3GetBinary") != fmi3OK) return fmi3Error;
    if (m->mode != INSTANTIATED && m->mode != CONFIGURATION && m->mode != TERMINATED) compute(m);
    for (size_t j = 0; j < nvr; j++) {
        int k = find(vr[j]);
        values[j] = (fmi3Binary)m->text[k];
        sizes[j] = m->text_len[k];
    }
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                     const size_t sizes[], const fmi3Binary values[], size_t nv) {
    Model *m = c;
    if (check_call(m, vr, nvr, nv, BIN, 1, "fmi3SetBinary") != fmi3OK) return fmi3Error;
    for (size_t j = 0; j < nvr; j++) {
        int k = find(vr[j]);
        if (sizes[j] > MAXTEXT || (sizes[j] && !values[j])) return fmi3Error;
        if (sizes[j]) memcpy(m->text[k], values[j], sizes[j]);
        m->text_len[k] = sizes[j];
    }
    return fmi3OK;
}

/* ---- Co-Simulation: RK4 on the states, N_SUB substeps per step. ---- */

static void derivatives(Model *m, const double *x, double *dx) {
    states(m, (double *)x, 0, STATE_VR);
    compute(m);
    states(m, dx, 1, DER_VR);
}

FMI3_Export fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_prior,
                                  fmi3Boolean *event, fmi3Boolean *terminate, fmi3Boolean *early,
                                  fmi3Float64 *last) {
    Model *m = c;
    (void)no_prior;
    CHECK(m, m->cs && m->mode == STEP, "fmi3DoStep");
    if (fabs(t - m->time) > 1e-9 * (1.0 + fabs(t)) || !(h > 0)) {
        logf_(m, fmi3Error, "fmi3DoStep: the step does not start at the FMU's time or is not positive");
        return fmi3Error;
    }
    size_t n = nx(m);
    double x[MAXN], k1[MAXN], k2[MAXN], k3[MAXN], k4[MAXN], y[MAXN];
    double dt = h / N_SUB;
    for (int s = 0; s < N_SUB; s++) {
        double t0 = t + s * dt;
        states(m, x, 1, STATE_VR);
        m->time = t0;
        derivatives(m, x, k1);
        for (size_t i = 0; i < n; i++) y[i] = x[i] + 0.5 * dt * k1[i];
        m->time = t0 + 0.5 * dt;
        derivatives(m, y, k2);
        for (size_t i = 0; i < n; i++) y[i] = x[i] + 0.5 * dt * k2[i];
        derivatives(m, y, k3);
        for (size_t i = 0; i < n; i++) y[i] = x[i] + dt * k3[i];
        m->time = t0 + dt;
        derivatives(m, y, k4);
        for (size_t i = 0; i < n; i++) x[i] += dt / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
        states(m, x, 0, STATE_VR);
    }
    m->time = t + h;
    compute(m);
    *event = fmi3False;
    *terminate = fmi3False;
    *early = fmi3False;
    *last = m->time;
    return fmi3OK;
}

/* ---- Model Exchange. ---- */

FMI3_Export fmi3Status fmi3EnterEventMode(fmi3Instance c) {
    Model *m = c;
    CHECK(m, !m->cs && (m->mode == CONTINUOUS || m->mode == EVENT), "fmi3EnterEventMode");
    m->mode = EVENT;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) {
    Model *m = c;
    CHECK(m, !m->cs && m->mode == EVENT, "fmi3EnterContinuousTimeMode");
    m->mode = CONTINUOUS;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *need, fmi3Boolean *term,
                                                fmi3Boolean *nominals, fmi3Boolean *values,
                                                fmi3Boolean *next_defined, fmi3Float64 *next) {
    Model *m = c;
    CHECK(m, !m->cs && m->mode == EVENT, "fmi3UpdateDiscreteStates");
    compute(m);
    *need = fmi3False;
    *term = fmi3False;
    *nominals = fmi3False;
    *values = fmi3False;
    *next_defined = fmi3False;
    *next = 0.0;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean no_set, fmi3Boolean *enter,
                                                   fmi3Boolean *term) {
    (void)c; (void)no_set;
    *enter = fmi3False;
    *term = fmi3False;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) {
    ((Model *)c)->time = t;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t n) {
    Model *m = c;
    if (n != nx(m)) return fmi3Error;
    states(m, (double *)x, 0, STATE_VR);
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n) {
    Model *m = c;
    if (n != nx(m)) return fmi3Error;
    states(m, x, 1, STATE_VR);
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t n) {
    Model *m = c;
    if (n != nx(m)) return fmi3Error;
    compute(m);
    states(m, dx, 1, DER_VR);
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n) {
    Model *m = c;
    if (n != nx(m)) return fmi3Error;
    for (size_t i = 0; i < n; i++) x[i] = 1.0;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t n) {
    (void)c; (void)z;
    return n == 0 ? fmi3OK : fmi3Error;
}

FMI3_Export fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) {
    *n = nx((Model *)c);
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) {
    (void)c;
    *n = 0;
    return fmi3OK;
}

/* A Model Exchange FMU that lies to its importer, one lie per value of the
 * Integer parameter `mode` (FMI 2.0 and 3.0; the size lies exist in FMI 3.0
 * only, where the importer asks for the sizes):
 *   1  fmi3GetNumberOfContinuousStates returns -1 and writes nothing
 *   2  it reports 2^40 continuous states
 *   3  fmi3GetNumberOfEventIndicators reports 2^40 indicators
 *   4  from t >= t_fail the derivative call returns the status 7
 *   5  from t >= t_fail the derivative call returns the status -3
 *   6  at t >= t_fail it logs once with a NULL category and a NULL message
 *   7  at t >= t_fail it logs once a message full of '%' (to be shown as is)
 *   8  at t >= t_fail it logs once 70000 bytes with no terminating NUL
 *      (FMI 3.0; FMI 2.0 formats messages with printf, so cannot be read
 *      safely whatever the importer does)
 *   9  it logs a line at every evaluation (a chatty FMU: the importer's
 *      output may be a pipe that closes)
 *  10  (FMI 3.0 Co-Simulation) from t >= t_fail fmi3DoStep sets
 *      eventHandlingNeeded, although the importer uses no Event Mode
 *  11  (FMI 3.0 Co-Simulation) from t >= t_fail fmi3DoStep returns early
 *      (earlyReturn, lastSuccessfulTime halfway), although not allowed
 *  12  (FMI 3.0 Co-Simulation) from t >= t_fail fmi3DoStep returns
 *      fmi3Discard without terminateSimulation
 *  13  (FMI 3.0 Co-Simulation) at t >= t_fail fmi3DoStep sets
 *      terminateSimulation (it has finished)
 * x' = -x otherwise (x(0) = 1). VRs: 0 x, 1 der(x), 2 t_fail, 3 mode
 * (Integer), 4 logged (Integer: the one message has been logged). */
#define MODEL_GUID "{me-liar-1}"
#define N_REAL 3
#define N_INT 2
#define NX 1
#define NZ 0
#define LIE_STATUS
#ifdef FMI3
#define LIE_SIZES
#define CO_SIMULATION
#define DO_STEP_STATUS
#endif
static const unsigned int STATE_VR[NX] = {0};
static const unsigned int DER_VR[NX] = {1};
static const double NOMINAL[NX] = {1.0};
#include <stddef.h>
struct Model;
static int lie_status(struct Model *m, int *status);
#ifdef LIE_SIZES
static int lie_states(void *c, size_t *n, int *status);
static int lie_indicators(void *c, size_t *n);
#endif
#include "me_framework.h"

static const char *PERCENT = "progress 100% %s %d %n %% done";

static void start(Model *m) {
    m->r[0] = 1.0;
    m->r[2] = 0.5;
    m->i[0] = 0;
    m->i[1] = 0;
}

static void say(Model *m, const char *category, const char *message) {
#ifdef FMI3
    if (m->log) m->log(m->env, fmi3OK, category, message);
#else
    if (m->cb.logger) {
        if (message) m->cb.logger(m->cb.componentEnvironment, m->name, fmi2OK, category, "%s", message);
        else m->cb.logger(m->cb.componentEnvironment, m->name, fmi2OK, category, NULL);
    }
#endif
}

static void compute(Model *m) {
    m->r[1] = -m->r[0];
    if (m->i[0] == 9) say(m, "logAll", "evaluated the derivative");
    if (m->time < m->r[2] || m->i[1]) return;
    switch (m->i[0]) {
    case 6: m->i[1] = 1; say(m, NULL, NULL); break;
    case 7: m->i[1] = 1; say(m, "logAll", PERCENT); break;
    case 8:
#ifdef FMI3
        m->i[1] = 1;
        {
            char *long_text = malloc(70000);
            if (long_text) {
                memset(long_text, 'A', 70000);
                say(m, "logAll", long_text);
                free(long_text);
            }
        }
#endif
        break;
    default: break;
    }
}

static void indicators(Model *m, double *z) { (void)m; (void)z; }

static void event(Model *m, EventInfo *info) { (void)m; (void)info; }

static int lie_status(struct Model *m, int *status) {
    if (m->time < m->r[2]) return 0;
    if (m->i[0] == 4) { *status = 7; return 1; }
    if (m->i[0] == 5) { *status = -3; return 1; }
    return 0;
}

#ifdef LIE_SIZES
static int lie_states(void *c, size_t *n, int *status) {
    Model *m = c;
    if (m->i[0] == 1) { *status = -1; return 1; }
    if (m->i[0] == 2) { *n = (size_t)1 << 40; *status = 0; return 1; }
    return 0;
}

static int lie_indicators(void *c, size_t *n) {
    Model *m = c;
    if (m->i[0] == 3) { *n = (size_t)1 << 40; return 1; }
    return 0;
}
#endif

#ifdef CO_SIMULATION
static fmi3Status do_step_status(Model *m, fmi3Float64 t, fmi3Boolean *terminate) {
    if (t < m->r[2]) return fmi3OK;
    if (m->i[0] == 12) return fmi3Discard;
    if (m->i[0] == 13) *terminate = true;
    return fmi3OK;
}

static void do_step_flags(Model *m, fmi3Float64 t, fmi3Float64 h, fmi3Boolean *event,
                          fmi3Boolean *early, fmi3Float64 *last) {
    if (t < m->r[2]) return;
    if (m->i[0] == 10) *event = true;
    if (m->i[0] == 11) {
        *early = true;
        *last = t + 0.5 * h;
    }
}
#endif

/* A stair (Model Exchange, FMI 2.0 and 3.0, third-party style): no continuous
 * states; the Integer output `counter` steps up by one at every multiple
 * of `period` (time events through nextEventTime). VRs: 0 period,
 * 1 counter (Integer). */
#define MODEL_GUID "{me-stair-1}"
#define N_REAL 1
#define N_INT 1
#define NX 0
#define NZ 0
static const unsigned int STATE_VR[1] = {0};
static const unsigned int DER_VR[1] = {0};
static const double NOMINAL[1] = {1.0};
#include "me_framework.h"

static void start(Model *m) {
    m->r[0] = 1.0;
    m->i[0] = 1;
}

static void compute(Model *m) { (void)m; }
static void indicators(Model *m, double *z) { (void)m; (void)z; }

/* aux[0]: the next step's time. */
static void event(Model *m, EventInfo *info) {
    if (m->initial) {
        m->aux[0] = m->time + m->r[0];
    } else if (m->time >= m->aux[0] - 1e-12) {
        m->i[0] += 1;
        m->aux[0] += m->r[0];
    }
    info->nextEventTimeDefined = 1;
    info->nextEventTime = m->aux[0];
}

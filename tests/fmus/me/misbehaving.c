/* A Model Exchange FMU that misbehaves on purpose from t >= t_fail,
 * chosen by the Integer parameter `mode` (FMI 2.0 and 3.0, third-party style):
 *   1  the derivative becomes NaN
 *   2  event storm: a time event at t_fail after which the event iteration
 *      never ends (newDiscreteStatesNeeded stays true)
 *   3  chattering: x' = -1 above zero, +1 below, the switch made at events
 *      only: at x = 0 every event makes the indicator change sign again
 *      at once (a state event that never converges)
 *   4  an erratic right-hand side (+-1e8 on alternate calls): no
 *      integrator can meet its tolerance
 *   5  a time event at t_fail that asks to terminate
 *   6  at the time event at t_fail, the next one announced at NaN
 *   7  a step event: the first completed integrator step at t >= t_fail
 *      asks for Event Mode (once)
 *   8  at the time event at t_fail, the next one announced in the past
 *      (at t_fail - 0.1)
 * x' = -x otherwise (x(0) = 1). VRs: 0 x, 1 der(x), 2 t_fail, 3 mode
 * (Integer), 4 above (Integer, the chattering switch). */
#define MODEL_GUID "{me-misbehaving-1}"
#define N_REAL 3
#define N_INT 2
#define NX 1
#define NZ 1
static const unsigned int STATE_VR[NX] = {0};
static const unsigned int DER_VR[NX] = {1};
static const double NOMINAL[NX] = {1.0};
#define STEP_EVENT
struct Model;
static int step_event(struct Model *m);
#include "me_framework.h"

static int step_event(Model *m) {
    if (m->i[0] != 7 || m->time < m->r[2] || m->aux[2] != 0.0) return 0;
    m->aux[2] = 1.0;
    return 1;
}

static void start(Model *m) {
    m->r[0] = 1.0;
    m->r[2] = 0.5;
    m->i[0] = 0;
    m->i[1] = 1;
}

static void compute(Model *m) {
    double x = m->r[0], t = m->time;
    switch (m->i[0]) {
    case 1: m->r[1] = t >= m->r[2] ? NAN : -x; break;
    case 3: m->r[1] = m->i[1] ? -1.0 : 1.0; break;
    case 4:
        m->aux[1] += 1.0;
        m->r[1] = t >= m->r[2] ? (fmod(m->aux[1], 2.0) < 1.0 ? 1e8 : -1e8) : -x;
        break;
    default: m->r[1] = -x;
    }
}

static void indicators(Model *m, double *z) { z[0] = m->i[0] == 3 ? m->r[0] : 1.0; }

static void event(Model *m, EventInfo *info) {
    int mode = m->i[0];
    if (mode == 3) {
        m->i[1] = m->r[0] > 0.0;
        return;
    }
    if (mode != 2 && mode != 5 && mode != 6 && mode != 8) return;
    if (m->initial) {
        info->nextEventTimeDefined = 1;
        info->nextEventTime = m->r[2];
        return;
    }
    if (m->time >= m->r[2]) {
        if (mode == 2) info->newDiscreteStatesNeeded = 1;
        if (mode == 5) info->terminateSimulation = 1;
        if (mode == 6) {
            info->nextEventTimeDefined = 1;
            info->nextEventTime = NAN;
        }
        if (mode == 8) {
            info->nextEventTimeDefined = 1;
            info->nextEventTime = m->r[2] - 0.1;
        }
    }
}

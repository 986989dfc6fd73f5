/* Bouncing ball (Model Exchange, FMI 2.0 and 3.0, written by the tests
 * as a third-party FMU): h' = v, v' = -g; when h crosses 0 falling, v := -e v;
 * once the ball leaves the ground slower than v_min it is at rest and the
 * FMU asks to terminate. VRs: 0 h, 1 der(h), 2 v, 3 der(v), 4 g, 5 e,
 * 6 v_min, 7 bounces (Integer). */
#define MODEL_GUID "{me-bouncing-ball-1}"
#define N_REAL 7
#define N_INT 1
#define NX 2
#define NZ 1
static const unsigned int STATE_VR[NX] = {0, 2};
static const unsigned int DER_VR[NX] = {1, 3};
static const double NOMINAL[NX] = {1.0, 1.0};
#include "me_framework.h"

static void start(Model *m) {
    m->r[0] = 1.0;
    m->r[2] = 0.0;
    m->r[4] = 9.81;
    m->r[5] = 0.7;
    m->r[6] = 0.1;
    m->i[0] = 0;
}

static void compute(Model *m) {
    m->r[1] = m->r[2];
    m->r[3] = -m->r[4];
}

static void indicators(Model *m, double *z) { z[0] = m->r[0]; }

static void event(Model *m, EventInfo *info) {
    if (m->initial) return;
    if (m->r[0] <= 0.0 && m->r[2] < 0.0) {
        m->r[0] = 0.0;
        m->r[2] = -m->r[5] * m->r[2];
        m->i[0] += 1;
        info->valuesOfContinuousStatesChanged = 1;
        if (m->r[2] < m->r[6]) {
            m->r[2] = 0.0;
            info->terminateSimulation = 1;
        }
    }
}

/* Van der Pol oscillator (Model Exchange, FMI 2.0 and 3.0, third-party style):
 * x0' = x1, x1' = mu (1 - x0^2) x1 - x0. VRs: 0 x0, 1 der(x0), 2 x1,
 * 3 der(x1), 4 mu. */
#define MODEL_GUID "{me-van-der-pol-1}"
#define N_REAL 5
#define N_INT 0
#define NX 2
#define NZ 0
static const unsigned int STATE_VR[NX] = {0, 2};
static const unsigned int DER_VR[NX] = {1, 3};
static const double NOMINAL[NX] = {1.0, 1.0};
#include "me_framework.h"

static void start(Model *m) {
    m->r[0] = 2.0;
    m->r[2] = 0.0;
    m->r[4] = 1.0;
}

static void compute(Model *m) {
    double x0 = m->r[0], x1 = m->r[2], mu = m->r[4];
    m->r[1] = x1;
    m->r[3] = mu * (1.0 - x0 * x0) * x1 - x0;
}

static void indicators(Model *m, double *z) { (void)m; (void)z; }
static void event(Model *m, EventInfo *info) { (void)m; (void)info; }

/* Robertson's chemical kinetics, the classic stiff system (Model
 * Exchange, FMI 2.0 and 3.0, third-party style): y1' = -k1 y1 + k3 y2 y3,
 * y2' = k1 y1 - k3 y2 y3 - k2 y2^2, y3' = k2 y2^2 with k1 = 0.04,
 * k2 = 3e7, k3 = 1e4. y2 stays near 1e-5: its nominal is 1e-4, so that
 * the error norm weighs it at its own scale. VRs: 0 y1, 1 der(y1), 2 y2,
 * 3 der(y2), 4 y3, 5 der(y3). */
#define MODEL_GUID "{me-robertson-1}"
#define N_REAL 6
#define N_INT 0
#define NX 3
#define NZ 0
static const unsigned int STATE_VR[NX] = {0, 2, 4};
static const unsigned int DER_VR[NX] = {1, 3, 5};
static const double NOMINAL[NX] = {1.0, 1e-4, 1.0};
#include "me_framework.h"

static void start(Model *m) {
    m->r[0] = 1.0;
    m->r[2] = 0.0;
    m->r[4] = 0.0;
}

static void compute(Model *m) {
    double y1 = m->r[0], y2 = m->r[2], y3 = m->r[4];
    m->r[1] = -0.04 * y1 + 1e4 * y2 * y3;
    m->r[3] = 0.04 * y1 - 1e4 * y2 * y3 - 3e7 * y2 * y2;
    m->r[5] = 3e7 * y2 * y2;
}

static void indicators(Model *m, double *z) { (void)m; (void)z; }
static void event(Model *m, EventInfo *info) { (void)m; (void)info; }

/* y = k u + x + n with x' = n - x (Model Exchange, FMI 2.0 and 3.0,
 * third-party style): an output with direct feedthrough from its input, for
 * the master's algebraic-loop check inside a Model Exchange group and for
 * coupling tests; the discrete Integer input n (0 unless set) is for held
 * input signals, which change only at events. VRs: 0 u (input), 1 y
 * (output), 2 k, 3 x, 4 der(x), 5 n (input). */
#define MODEL_GUID "{me-gain-1}"
#define N_REAL 5
#define N_INT 1
#define NX 1
#define NZ 0
static const unsigned int STATE_VR[NX] = {3};
static const unsigned int DER_VR[NX] = {4};
static const double NOMINAL[NX] = {1.0};
#include "me_framework.h"

static void start(Model *m) {
    m->r[0] = 0.0;
    m->r[2] = 0.5;
    m->r[3] = 1.0;
    m->i[0] = 0;
}

static void compute(Model *m) {
    m->r[1] = m->r[2] * m->r[0] + m->r[3] + m->i[0];
    m->r[4] = m->i[0] - m->r[3];
}

static void indicators(Model *m, double *z) { (void)m; (void)z; }
static void event(Model *m, EventInfo *info) { (void)m; (void)info; }

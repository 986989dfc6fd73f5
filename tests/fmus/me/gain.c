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

#ifdef MODEL_DIRECTIONAL
/* ∂y/∂u = k, ∂y/∂x = 1, ∂der(x)/∂x = −1 (∂y/∂n, an Integer, is not a
 * derivative): me_fmus.build("gain", …, directional=True) declares them. */
static fmi2Status directional(Model *m, const fmi2ValueReference a[], size_t na, const fmi2ValueReference b[],
                              size_t nb, const fmi2Real dv[], fmi2Real df[]) {
    for (size_t i = 0; i < na; i++) {
        if (a[i] != 1 && a[i] != 4) {
            logf_(m, fmi2Error, "fmi2GetDirectionalDerivative: an unknown other than y or der(x)");
            return fmi2Error;
        }
        double s = 0.0;
        for (size_t k = 0; k < nb; k++) {
            double p;
            if (b[k] == 0) {
                p = a[i] == 1 ? m->r[2] : 0.0;
            } else if (b[k] == 3) {
                p = a[i] == 1 ? 1.0 : -1.0;
            } else {
                logf_(m, fmi2Error, "fmi2GetDirectionalDerivative: a known other than u or x");
                return fmi2Error;
            }
            s += p * dv[k];
        }
        df[i] = s;
    }
    return fmi2OK;
}
#endif

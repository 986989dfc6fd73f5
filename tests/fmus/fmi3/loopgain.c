/* A feedthrough gain for algebraic loops: y = a·((1 − nl)·u + nl·tanh(u))
 * + b + sin(w·time) — linear (nl = 0) or not (nl = 1), driven in time
 * by w. No states. The variable table and start values are generated from
 * types_fmus.py. */
#define N_SUB 1
#define NX_ENABLED 0
#include "vars.h"
#include "typed.h"
#include "start.h"

static void compute(Model *m) {
    VAL(m, 0, 0).f64 = m->time;
    double u = VAL(m, 1, 0).f64, a = VAL(m, 3, 0).f64, b = VAL(m, 4, 0).f64;
    double w = VAL(m, 5, 0).f64, nl = VAL(m, 6, 0).f64;
    VAL(m, 2, 0).f64 = a * ((1.0 - nl) * u + nl * tanh(u)) + b + sin(w * m->time);
}

/* ∂y/∂u = a·((1 − nl) + nl·(1 − tanh²(u))): the only partial the
 * ModelStructure declares (y on u). A build that declares
 * providesDirectionalDerivatives (types_fmus.build(…, directional=True))
 * lets the master's loop solver take its Jacobian from it; with
 * DD_WRONG defined it answers twice the derivative (a wrong Jacobian
 * slows Newton's method down, Broyden's update mends it, and the answer,
 * judged by its residual, stays the same). */
FMI3_Export fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[],
                                                    size_t n_unknowns, const fmi3ValueReference knowns[],
                                                    size_t n_knowns, const fmi3Float64 seed[], size_t n_seed,
                                                    fmi3Float64 sensitivity[], size_t n_sensitivity) {
    Model *m = c;
    if (!m || n_seed != n_knowns || n_sensitivity != n_unknowns) {
        logf_(m, fmi3Error, "fmi3GetDirectionalDerivative: sizes do not match");
        return fmi3Error;
    }
    CHECK(m, m->mode == STEP || m->mode == CONTINUOUS || m->mode == EVENT || m->mode == INITIALIZATION,
          "fmi3GetDirectionalDerivative");
    double u = VAL(m, 1, 0).f64, a = VAL(m, 3, 0).f64, nl = VAL(m, 6, 0).f64;
    double th = tanh(u);
    double dydu = a * ((1.0 - nl) + nl * (1.0 - th * th));
#ifdef DD_WRONG
    dydu *= 2.0;
#endif
    for (size_t i = 0; i < n_unknowns; i++) {
        if (unknowns[i] != 2) {
            logf_(m, fmi3Error, "fmi3GetDirectionalDerivative: an unknown other than y");
            return fmi3Error;
        }
        double s = 0.0;
        for (size_t k = 0; k < n_knowns; k++) {
            if (knowns[k] != 1) {
                logf_(m, fmi3Error, "fmi3GetDirectionalDerivative: a known other than u");
                return fmi3Error;
            }
            s += dydu * seed[k];
        }
        sensitivity[i] = s;
    }
    return fmi3OK;
}

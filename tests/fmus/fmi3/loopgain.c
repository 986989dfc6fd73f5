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

/* A linear state-space model with array states: x' = A x + B u,
 * y = x[1], with x (2 states), A (2×2) and B (2) arrays. Co-Simulation
 * integrates with classical Runge-Kutta, 10 substeps per step. The
 * variable table and start values are generated from types_fmus.py. */
#define N_SUB 10
#define NX_ENABLED 1
#include "vars.h"
#include "typed.h"
#include "start.h"

static void compute(Model *m) {
    VAL(m, 0, 0).f64 = m->time;
    int x = find(1), dx = find(2), a = find(3), b = find(4);
    double u = VAL(m, 5, 0).f64;
    for (int i = 0; i < 2; i++) {
        double s = m->v[b][i].f64 * u;
        for (int j = 0; j < 2; j++) s += m->v[a][2 * i + j].f64 * m->v[x][j].f64;
        m->v[dx][i].f64 = s;
    }
    VAL(m, 6, 0).f64 = m->v[x][0].f64;
}

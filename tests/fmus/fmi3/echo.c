/* Echo: every FMI 3.0 type outside clocks in and straight out again
 * (Float32 … UInt64, Boolean, String, Binary, Enumeration, and an Int16
 * 2×3 array), and an array output `ramp` of as many elements as the
 * structural parameter n says, ramp[i] = i·time. No states. The variable
 * table and start values are generated from types_fmus.py. */
#define N_SUB 1
#define NX_ENABLED 0
#include "vars.h"
#include "typed.h"
#include "start.h"

static void compute(Model *m) {
    VAL(m, 0, 0).f64 = m->time;
    /* Inputs 10, 12, … 36 feed outputs 11, 13, … 37; 40 feeds 41. */
    for (fmi3ValueReference vr = 10; vr <= 36; vr += 2) {
        int in = find(vr), out = find(vr + 1);
        memcpy(m->v[out], m->v[in], sizeof m->v[in]);
        memcpy(m->text[out], m->text[in], sizeof m->text[in]);
        m->text_len[out] = m->text_len[in];
    }
    memcpy(m->v[find(41)], m->v[find(40)], sizeof m->v[0]);
    int ramp = find(2);
    for (size_t e = 0; e < size_of(m, ramp); e++) m->v[ramp][e].f64 = (double)(e + 1) * m->time;
}

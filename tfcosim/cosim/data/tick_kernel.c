/* The gauss-seidel tick loop of the tfcosim master, in C (tfcosim/cosim/tickloop.py).
 *
 * The Python master (tfcosim/cosim/algorithms.py, GaussSeidel.step) prepares, once
 * per run, every call of a tick: per component the gathers of its inputs
 * from the value arrays, its fmi2SetReal/Integer/Boolean calls, fmi2DoStep
 * and its fmi2GetReal/Integer/Boolean calls into the value arrays. This file
 * makes exactly those calls, in the same order, with the same arguments, for
 * a chunk of ticks (with the input-table values written before each tick),
 * and copies the value arrays into the recorder's staging
 * rows after each tick -- what the Python loop does, without one ctypes call
 * (and its argument conversion) per FMI call.
 *
 * It knows nothing of FMI beyond the C signatures of those functions: the
 * function pointers are the FMUs' own (from their shared libraries), the
 * component handles the ones fmi2Instantiate returned.
 *
 * Time: tick n (n1 = n + 1) steps the components due in phase n1 % period,
 * a component of ratio r over [t0 + (n1 - r) * dt, + h]: the same double
 * operations as the Python expression (compiled without contraction, so no
 * fused multiply-add). A call that returns more than fmi2Warning stops the
 * loop: tk_run returns the tick and fills in which call of which component
 * failed with which status; the Python side raises the error as its own loop
 * would (repeating a failed set or get through Python for the FMU's message).
 *
 * The GIL: called through ctypes.CDLL, so the GIL is released; an FMU that
 * runs Python (pythonfmu) takes it in its own calls, as it does when each
 * call comes from ctypes.
 */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#define TK_VERSION 1

typedef int (*tk_set_fn)(void *c, const unsigned int vr[], size_t n, const void *values);
typedef int (*tk_get_fn)(void *c, const unsigned int vr[], size_t n, void *values);
typedef int (*tk_step_fn)(void *c, double t, double h, int no_prior);

/* one fmi2Set*/ /* fmi2Get* call: fn(component, vr, n, values) */
struct tk_call {
    void *fn;
    const unsigned int *vr;
    size_t n;
    void *values;
};

/* dst[i] = src[idx[i]] for i < n, elements of `size` bytes (8: Real, 4: Int) */
struct tk_gather {
    const char *src;
    const intptr_t *idx;
    size_t n;
    char *dst;
    size_t size;
};

struct tk_plan {
    void *component;
    tk_step_fn do_step;
    int32_t ratio;
    int32_t n_gathers, n_sets, n_gets;
    double h;
    const struct tk_gather *gathers;
    const struct tk_call *sets;
    const struct tk_call *gets;
};

/* a value array copied into the staging rows after each tick */
struct tk_stage {
    const char *src;       /* the value array */
    char *rows;            /* CHUNK rows of `row_bytes` */
    size_t row_bytes;
};

/* input-table values written into a value array before tick n: row n of `table` */
struct tk_feed {
    char *dst;
    const char *table;
    size_t row_bytes;
};

struct tk_loop {
    int32_t version;
    int32_t period;
    double t0, dt;
    const int32_t *cycle_start;   /* phase k: plans cycle_plan[cycle_start[k] .. cycle_start[k + 1]) */
    const int32_t *cycle_plan;
    const struct tk_plan *plans;
    int32_t n_stages;
    int32_t n_feeds;
    const struct tk_stage *stages;
    const struct tk_feed *feeds;
    /* filled in when a call failed */
    int64_t fail_tick;
    int32_t fail_plan;
    int32_t fail_what;      /* 1: a set, 2: fmi2DoStep, 3: a get */
    int32_t fail_status;
    int32_t fail_index;     /* which set or get of the plan */
    double fail_t;          /* the step's start time */
};

#define TK_OK_OR_WARNING 1

__attribute__((visibility("default"))) int tk_version(void) { return TK_VERSION; }

/* Ticks k0 .. k1-1; staging row of tick n is n - k0. Returns k1, or the
 * tick at which a call failed (see struct tk_loop). */
__attribute__((visibility("default"))) int64_t tk_run(struct tk_loop *L, int64_t k0, int64_t k1)
{
    const double t0 = L->t0, dt = L->dt;
    const int64_t period = L->period;
    for (int64_t n = k0; n < k1; n++) {
        const int64_t n1 = n + 1;
        const int64_t phase = n1 % period;
        for (int32_t f = 0; f < L->n_feeds; f++) {
            const struct tk_feed *F = &L->feeds[f];
            memcpy(F->dst, F->table + (size_t)n * F->row_bytes, F->row_bytes);
        }
        for (int32_t j = L->cycle_start[phase]; j < L->cycle_start[phase + 1]; j++) {
            const struct tk_plan *p = &L->plans[L->cycle_plan[j]];
            const double t = t0 + (double)(n1 - p->ratio) * dt;
            int st;
            for (int32_t g = 0; g < p->n_gathers; g++) {
                const struct tk_gather *G = &p->gathers[g];
                if (G->size == 8) {
                    const double *src = (const double *)G->src;
                    double *dst = (double *)G->dst;
                    for (size_t i = 0; i < G->n; i++) dst[i] = src[G->idx[i]];
                } else {
                    for (size_t i = 0; i < G->n; i++) memcpy(G->dst + i * G->size, G->src + G->idx[i] * G->size, G->size);
                }
            }
            for (int32_t s = 0; s < p->n_sets; s++) {
                const struct tk_call *C = &p->sets[s];
                st = ((tk_set_fn)C->fn)(p->component, C->vr, C->n, C->values);
                if (st > TK_OK_OR_WARNING) { L->fail_what = 1; L->fail_index = s; goto failed; }
            }
            st = p->do_step(p->component, t, p->h, 1);
            if (st > TK_OK_OR_WARNING) { L->fail_what = 2; L->fail_index = 0; goto failed; }
            for (int32_t s = 0; s < p->n_gets; s++) {
                const struct tk_call *C = &p->gets[s];
                st = ((tk_get_fn)C->fn)(p->component, C->vr, C->n, C->values);
                if (st > TK_OK_OR_WARNING) { L->fail_what = 3; L->fail_index = s; goto failed; }
            }
            continue;
        failed:
            L->fail_tick = n;
            L->fail_plan = L->cycle_plan[j];
            L->fail_status = st;
            L->fail_t = t;
            return n;
        }
        for (int32_t s = 0; s < L->n_stages; s++) {
            const struct tk_stage *S = &L->stages[s];
            memcpy(S->rows + (size_t)(n - k0) * S->row_bytes, S->src, S->row_bytes);
        }
    }
    return k1;
}

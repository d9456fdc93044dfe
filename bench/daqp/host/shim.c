/* A small C face of DAQP for the host benchmark (src/main.rs): one handle per
   (H, A), set up once; per QP only f and b are updated and solved. Compiled
   twice by build.rs: in double precision, and in single precision with every
   global symbol renamed daqp32_* (DAQP's c_float is one type per build). */
#include <stdlib.h>
#include <string.h>

#include "api.h"
#include "constants.h"
#include "utils.h"

struct bq {
    DAQPProblem qp;
    DAQPWorkspace work;
    DAQPSettings settings;
    c_float *f, *bu, *bl;
};

/* Set up from H (n x n), A (m x n, row-major), f and b (A z <= b); NULL and
   the (negative) flag of setup_daqp in *flag on a failure. primal_tol <= 0
   keeps DAQP's default. */
struct bq *bq_new(int n, int m, const c_float *H, const c_float *A, const c_float *f, const c_float *b,
                  double primal_tol, int *flag) {
    struct bq *h = calloc(1, sizeof *h);
    if (h == NULL) return NULL;
    h->f = malloc(n * sizeof(c_float));
    h->bu = malloc(m * sizeof(c_float));
    h->bl = malloc(m * sizeof(c_float));
    c_float *Hc = malloc((size_t)n * n * sizeof(c_float));
    c_float *Ac = malloc((size_t)m * n * sizeof(c_float));
    memcpy(Hc, H, (size_t)n * n * sizeof(c_float));
    memcpy(Ac, A, (size_t)m * n * sizeof(c_float));
    memcpy(h->f, f, n * sizeof(c_float));
    memcpy(h->bu, b, m * sizeof(c_float));
    for (int i = 0; i < m; i++) h->bl[i] = -DAQP_INF;
    daqp_default_settings(&h->settings);
    if (primal_tol > 0) h->settings.primal_tol = (c_float)primal_tol;
    h->qp.n = n;
    h->qp.m = m;
    h->qp.ms = 0;
    h->qp.H = Hc;
    h->qp.f = h->f;
    h->qp.A = Ac;
    h->qp.bupper = h->bu;
    h->qp.blower = h->bl;
    h->qp.sense = NULL;
    h->work.settings = &h->settings;
    *flag = setup_daqp(&h->qp, &h->work, NULL);
    if (*flag < 0) {
        free(h);
        return NULL;
    }
    return h;
}

/* Empty the working set (the next solve is a cold start). */
void bq_cold(struct bq *h) { daqp_deactivate_constraints(&h->work); }

/* Update f and b, solve; x receives the solution, *iter DAQP's iterations.
   Returns DAQP's exit flag. */
int bq_solve(struct bq *h, const c_float *f, const c_float *b, c_float *x, int *iter) {
    memcpy(h->f, f, h->qp.n * sizeof(c_float));
    memcpy(h->bu, b, h->qp.m * sizeof(c_float));
    int flag = daqp_update_ldp(DAQP_UPDATE_v | DAQP_UPDATE_d, &h->work, &h->qp);
    if (flag < 0) return flag;
    DAQPResult res;
    memset(&res, 0, sizeof res);
    res.x = x;
    res.lam = NULL;
    daqp_solve(&res, &h->work);
    *iter = res.iter;
    return res.exitflag;
}

/* Free a handle of bq_new. */
void bq_free(struct bq *h) {
    if (h == NULL) return;
    free(h->qp.H);
    free(h->qp.A);
    h->work.settings = NULL; /* ours, not DAQP's */
    free_daqp_workspace(&h->work);
    free_daqp_ldp(&h->work);
    free(h->f);
    free(h->bu);
    free(h->bl);
    free(h);
}

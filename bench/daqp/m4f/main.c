/* DAQP on the kernel's QPs on the emulated Cortex-M4F (MPS2-AN386 under
   qemu-system-arm -icount shift=0), in single precision.

   The QPs come from a dump of the host simulator (bench/daqp/qps_to_c.py
   writes QP_HEADER). DAQP's best footing: one workspace per distinct (H, A),
   i.e. per (subsystem, mode, delta), set up the first time that key is met
   (setup_daqp: Cholesky factor of H, R^-1, M = A R^-1, row normalization;
   timed, but printed on its own `daqp-setup` line and not counted in the
   solve); per QP only f and b are updated (daqp_update_ldp with
   DAQP_UPDATE_v | DAQP_UPDATE_d) and solved (daqp_solve), and that is what
   is timed.

   Two passes over the QPs, in the order of the dump (time, then node):
     `daqp`      warm: each workspace keeps the working set (and its LDL'
                 factor) of its own previous solve, which daqp_update_ldp
                 leaves in place when only f and b change; the first solve
                 of a workspace starts from the empty set.
     `daqp-cold` cold: the working set is emptied before each solve
                 (daqp_deactivate_constraints, not timed).

   Timing as firmware/src/main.rs: SysTick on the core clock, 24-bit down
   counter; under -icount shift=0 one tick is 40 instructions, which the
   calibration line (a loop of a known instruction count) confirms.

   Output (semihosting stdout):
     calibration instructions=<n> systick=<ticks>
     daqp-setup example=<e> key=<k> node=<s> mode=<m> delta=<d> rows=<m> instructions=<n> t=<t>
     daqp example=<e> t=<t> node=<s> instructions=<n> iterations=<n> exitflag=<f> match=<0|1> dz=<max |z - z_kernel|> key=<k> kernel_iterations=<n>
     daqp-cold ... (the same fields)
     daqp-heap example=<e> workspaces=<k> bytes=<heap taken by DAQP's setups>
     DONE example=<e> qps=<n> mismatches=<n> maxdz=<..>
   Exit status 0, or 1 if a status or a solution disagrees with the kernel's. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api.h"
#include "constants.h"
#include "utils.h"

#include QP_HEADER

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

#define CALIBRATION_ITERATIONS 100000u
#define CALIBRATION_INSNS (2u * CALIBRATION_ITERATIONS)

/* |z - z_kernel| <= ZTOL (1 + |z_kernel|): both solves are in f32 */
#define ZTOL 1e-3f

unsigned long heap_used(void);

static inline uint32_t ticks(uint32_t before, uint32_t after) { return (before - after) & 0x00FFFFFFu; }

static void calibration_loop(void) {
    uint32_t n = CALIBRATION_ITERATIONS;
    __asm volatile("1:\n\tsubs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
}

static DAQPSettings settings;
static DAQPWorkspace work[QP_NKEY];
static DAQPProblem prob[QP_NKEY];
static int ready[QP_NKEY];
static float blower[QP_MMAX];
static float xbuf[QP_N];

static int setup_key(int k, const struct qp_rec *r, uint32_t per) {
    const struct qp_key *key = &qp_keys[k];
    DAQPProblem *p = &prob[k];
    memset(p, 0, sizeof *p);
    p->n = QP_N;
    p->m = key->m;
    p->ms = 0;
    p->H = (c_float *)qp_H[key->sub];
    p->f = (c_float *)r->f;
    p->A = (c_float *)key->A;
    p->bupper = (c_float *)r->b;
    p->blower = blower;
    p->sense = NULL;
    memset(&work[k], 0, sizeof work[k]);
    work[k].settings = &settings;
    uint32_t t0 = SYST_CVR;
    int flag = setup_daqp(p, &work[k], NULL);
    uint32_t t1 = SYST_CVR;
    printf("daqp-setup example=%d key=%d node=%d mode=%d delta=%d rows=%d instructions=%lu t=%d\n", QP_EXAMPLE, k,
           qp_sub_id[key->sub], key->mode, key->delta, key->m, (unsigned long)(ticks(t0, t1) * per), r->t);
    if (flag < 0) {
        printf("FAIL daqp-setup key=%d flag=%d\n", k, flag);
        return 0;
    }
    ready[k] = 1;
    return 1;
}

static int mismatches = 0;
static float maxdz = 0;

static void pass(const char *tag, int cold, uint32_t per) {
    for (int j = 0; j < QP_COUNT; j++) {
        const struct qp_rec *r = &qp_recs[j];
        int k = r->key;
        if (!ready[k] && !setup_key(k, r, per)) {
            mismatches++;
            continue;
        }
        DAQPWorkspace *w = &work[k];
        DAQPProblem *p = &prob[k];
        if (cold) daqp_deactivate_constraints(w);
        DAQPResult res;
        memset(&res, 0, sizeof res);
        res.x = xbuf;
        res.lam = NULL;
        uint32_t t0 = SYST_CVR;
        p->f = (c_float *)r->f;
        p->bupper = (c_float *)r->b;
        int flag = daqp_update_ldp(DAQP_UPDATE_v | DAQP_UPDATE_d, w, p);
        if (flag >= 0)
            daqp_solve(&res, w);
        else
            res.exitflag = flag;
        uint32_t t1 = SYST_CVR;
        /* the kernel's Optimal is DAQP's 1 (optimal) or 2 (soft optimal, no soft rows here);
           its Infeasible is DAQP's -1 */
        int daqp_opt = res.exitflag == DAQP_EXIT_OPTIMAL || res.exitflag == DAQP_EXIT_SOFT_OPTIMAL;
        int ok;
        float dz = 0;
        if (r->status == 0) {
            ok = daqp_opt;
            for (int i = 0; i < QP_N; i++) {
                float d = fabsf(xbuf[i] - r->z[i]);
                if (d > dz) dz = d;
                if (!(d <= ZTOL * (1.0f + fabsf(r->z[i])))) ok = 0;
            }
            if (daqp_opt && dz > maxdz) maxdz = dz;
        } else if (r->status == 2) {
            ok = res.exitflag == DAQP_EXIT_INFEASIBLE;
        } else {
            ok = 1; /* an iteration cap or bad input of the kernel has no reference answer */
        }
        if (!ok) mismatches++;
        printf("%s example=%d t=%d node=%d instructions=%lu iterations=%d exitflag=%d match=%d dz=%.3e key=%d "
               "kernel_iterations=%d\n",
               tag, QP_EXAMPLE, r->t, r->node, (unsigned long)(ticks(t0, t1) * per), res.iter, res.exitflag, ok,
               (double)dz, k, r->iterations);
    }
}

int main(void) {
    SYST_RVR = 0x00FFFFFFu;
    SYST_CVR = 0;
    SYST_CSR = 0x5u; /* enable, core clock, no interrupt */

    uint32_t c0 = SYST_CVR;
    calibration_loop();
    uint32_t c1 = SYST_CVR;
    uint32_t cal = ticks(c0, c1);
    printf("calibration instructions=%u systick=%lu\n", CALIBRATION_INSNS, (unsigned long)cal);
    uint32_t per = cal ? (CALIBRATION_INSNS + cal / 2) / cal : 0;
    if (per != 40) printf("WARN calibration: %lu instructions per SysTick tick, expected 40\n", (unsigned long)per);

    daqp_default_settings(&settings);
    for (int i = 0; i < QP_MMAX; i++) blower[i] = -DAQP_INF;

    pass("daqp", 0, per);
    pass("daqp-cold", 1, per);
    printf("daqp-heap example=%d workspaces=%d bytes=%lu\n", QP_EXAMPLE, QP_NKEY, heap_used());
    printf("DONE example=%d qps=%d mismatches=%d maxdz=%.3e\n", QP_EXAMPLE, QP_COUNT, mismatches, (double)maxdz);
    return mismatches ? 1 : 0;
}

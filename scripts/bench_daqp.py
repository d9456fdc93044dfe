#!/usr/bin/env python3
"""DAQP on the kernel's QP instances (written by `cargo bench --bench qp`).

Reads target/qp-instances.jsonl (one QP per line: minimize 0.5 z'Hz + f'z
subject to A z <= b, with the kernel's z, status, iterations, solve_ns (mean
time of the kernel's f64 solve on the same dense rows) and rows_ns (the same
solve reading the rows the controller generates from its tables, the kernel as
it runs)), solves each with DAQP (`daqp.solve(H, f, A, bupper, blower, sense)`:
one-sided rows, so blower = -inf and sense 0 = plain inequality), checks DAQP's
answer against the kernel's (z to 1e-6 where the kernel found an optimum,
exitflag -1 where it found the QP infeasible) and compares DAQP's own
solve_time (from its info dict, the time inside the C solver without the setup)
and setup_time + solve_time with the kernel's times. DAQP's setup normalizes
the rows and, it appears, checks the unconstrained minimum: its solve_time of
QPs with no active constraint is a few tens of nanoseconds.

Timing: per instance one untimed call, then --reps calls; the instance's time is
the mean of their solve_time (the kernel's solve_ns is also a mean of
back-to-back solves); statistics are over instances. Exits 1 if any answer
differs.
"""

import argparse
import importlib.metadata
import json
import sys
from collections import defaultdict

import daqp
import numpy as np

DAQP_OPTIMAL = (1, 2)  # 1 optimal, 2 optimal (soft constraints)
DAQP_INFEASIBLE = -1


def stats(v):
    a = np.asarray(v, dtype=np.float64)
    if a.size == 0:
        return (float("nan"),) * 3
    s = np.sort(a)
    k = lambda p: s[min(len(s) - 1, int(round((len(s) - 1) * p)))]  # noqa: E731
    return float(a.mean()), float(k(0.5)), float(k(0.99))


def load(path):
    with open(path) as fh:
        for line in fh:
            if line.strip():
                yield json.loads(line)


def solve(rec, reps, primal_tol):
    n = len(rec["f"])
    H = np.ascontiguousarray(rec["H"], dtype=np.float64).reshape(n, n)
    f = np.ascontiguousarray(rec["f"], dtype=np.float64)
    A = np.ascontiguousarray(rec["A"], dtype=np.float64).reshape(-1, n)
    bupper = np.ascontiguousarray(rec["b"], dtype=np.float64)
    blower = np.full(bupper.shape, -np.inf, dtype=np.float64)
    sense = np.zeros(bupper.shape, dtype=np.intc)
    x, _, exitflag, info = daqp.solve(H, f, A, bupper, blower, sense, primal_tol=primal_tol)
    solve_t, setup_t = [], []
    for _ in range(reps):
        _, _, _, inf = daqp.solve(H, f, A, bupper, blower, sense, primal_tol=primal_tol)
        solve_t.append(inf["solve_time"])
        setup_t.append(inf["setup_time"])
    return (
        np.asarray(x, dtype=np.float64).copy(),
        exitflag,
        info["iterations"],
        1e9 * float(np.mean(solve_t)),
        1e9 * float(np.mean(setup_t)),
    )


def us(v):
    return "-" if v != v else f"{v / 1000:.3f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("path", nargs="?", default="target/qp-instances.jsonl")
    ap.add_argument("--reps", type=int, default=50, help="timed DAQP calls per instance")
    ap.add_argument("--tol", type=float, default=1e-6, help="max |z_daqp - z_kernel|")
    ap.add_argument(
        "--primal-tol",
        type=float,
        default=1e-10,
        help="DAQP's primal_tol (its default 1e-6 leaves rows violated by up to 1e-6, "
        "which moves z by up to ~3e-5 here; the kernel's f64 tolerance is 1e-10)",
    )
    args = ap.parse_args()

    groups = defaultdict(list)  # example -> feasible rows
    infeasible = defaultdict(list)
    mismatches = []
    worst = 0.0
    count = 0
    for rec in load(args.path):
        count += 1
        ex = rec.get("extra", {}).get("example", "?")
        x, flag, it, solve_ns, setup_ns = solve(rec, max(1, args.reps), args.primal_tol)
        status = rec["status"]
        if status == "Optimal":
            if flag not in DAQP_OPTIMAL:
                mismatches.append(f"{ex} #{count}: kernel optimal, DAQP exitflag {flag}")
                continue
            dev = float(np.max(np.abs(x - np.asarray(rec["z"]))))
            worst = max(worst, dev)
            if dev > args.tol:
                mismatches.append(f"{ex} #{count}: |z_daqp - z_kernel| = {dev:.3e}")
            groups[ex].append(
                (rec["solve_ns"], solve_ns, setup_ns, rec["iterations"], it, rec.get("rows_ns", float("nan")))
            )
        elif status == "Infeasible":
            if flag != DAQP_INFEASIBLE:
                mismatches.append(f"{ex} #{count}: kernel infeasible, DAQP exitflag {flag}")
            infeasible[ex].append((rec["solve_ns"], solve_ns))
        # iteration-cap and bad-input records have no reference answer

    print(
        f"DAQP {importlib.metadata.version('daqp')} on {count} QPs from {args.path}: "
        f"primal_tol {args.primal_tol:g}, mean of {args.reps} timed calls per instance "
        f"(solve_time from DAQP's info, setup excluded), statistics over instances"
    )
    print(f"max |z_daqp - z_kernel| on the feasible ones: {worst:.2e}; mismatches: {len(mismatches)}")
    for m in mismatches[:20]:
        print("  " + m)
    allrows = [r for ex in sorted(groups) for r in groups[ex]]
    blocks = [(ex, groups[ex]) for ex in sorted(groups)]
    blocks.append(("overall", allrows))
    # most QPs have a feasible unconstrained minimum: the others, on their own
    blocks.append(("overall, QPs with >= 1 kernel active-set change", [r for r in allrows if r[3] > 0]))
    for ex, rows in blocks:
        if not rows:
            continue
        kern = stats([r[0] for r in rows])
        dq = stats([r[1] for r in rows])
        dqs = stats([r[1] + r[2] for r in rows])
        ratio = stats([r[1] / r[0] for r in rows])
        print(f"\n{ex}: {len(rows)} feasible instances")
        print(f"  {'time per solve (us)':36} {'mean':>10} {'median':>10} {'p99':>10}")
        kr = stats([r[5] for r in rows])
        print(f"  {'kernel f64 solve, dense rows':36} {us(kern[0]):>10} {us(kern[1]):>10} {us(kern[2]):>10}")
        print(f"  {'kernel f64 solve, generated rows':36} {us(kr[0]):>10} {us(kr[1]):>10} {us(kr[2]):>10}")
        print(f"  {'DAQP solve_time':36} {us(dq[0]):>10} {us(dq[1]):>10} {us(dq[2]):>10}")
        print(f"  {'DAQP setup_time + solve_time':36} {us(dqs[0]):>10} {us(dqs[1]):>10} {us(dqs[2]):>10}")
        print(
            f"  {'kernel (dense) / DAQP solve_time':36} {kern[0] / dq[0]:>9.2f}x {kern[1] / dq[1]:>9.2f}x "
            f"{kern[2] / dq[2]:>9.2f}x"
        )
        print(
            f"  {'kernel (generated) / DAQP solve_time':36} {kr[0] / dq[0]:>9.2f}x {kr[1] / dq[1]:>9.2f}x "
            f"{kr[2] / dq[2]:>9.2f}x"
        )
        print(
            f"  {'kernel (generated) / DAQP setup+solve':36} {kr[0] / dqs[0]:>9.2f}x {kr[1] / dqs[1]:>9.2f}x "
            f"{kr[2] / dqs[2]:>9.2f}x"
        )
        print(
            f"  per-instance DAQP/kernel time ratio: mean {ratio[0]:.2f}, median {ratio[1]:.2f}, "
            f"p99 {ratio[2]:.2f}"
        )
        print(
            f"  iterations: kernel max {max(r[3] for r in rows)} mean {np.mean([r[3] for r in rows]):.2f}; "
            f"DAQP max {max(r[4] for r in rows)} mean {np.mean([r[4] for r in rows]):.2f}"
        )
    inf_rows = [r for ex in infeasible for r in infeasible[ex]]
    if inf_rows:
        k, d = stats([r[0] for r in inf_rows]), stats([r[1] for r in inf_rows])
        print(
            f"\ninfeasible ({len(inf_rows)}): kernel mean {us(k[0])} median {us(k[1])} us; "
            f"DAQP solve_time mean {us(d[0])} median {us(d[1])} us"
        )
    return 1 if mismatches else 0


if __name__ == "__main__":
    sys.exit(main())

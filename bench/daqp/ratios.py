#!/usr/bin/env python3
"""Kernel/DAQP instruction ratios on the emulated Cortex-M4F, joined by (t, node).

  ratios.py EXAMPLE DAQP_LOG KERNEL_LOG [EXAMPLE DAQP_LOG KERNEL_LOG ...]
  ratios.py --from-selftest SELFTEST_LOG OUT_LOG

DAQP_LOG is the output of bench/daqp/m4f (lines `daqp example=.. t=.. node=..
instructions=.. iterations=..`, `daqp-cold ...`, `daqp-setup ...`).
KERNEL_LOG `-`: DAQP's figures alone. Otherwise KERNEL_LOG is the firmware's replay of the same QPs, lines
`replay t=<t> node=<i> instructions=<n> iterations=<n> status=<StepStatus> match=<0|1>`
(the instructions of the node's poll: the whole controller step, of which the
QP is a part).

--from-selftest writes such a log from the self-test's `step t=.. node=..
systick=..` lines (instructions = systick times the calibration line's
instructions per tick, match=1): the self-test runs Example 1's closed loop on
the target, not a replay of the dumped QPs, so a join with it only tests the
join (its QPs are the same only as far as the two closed loops agree).

Prints per example the kernel's and DAQP's median and worst, the ratio of the
medians, the ratio of the worsts and the median of the per-QP ratios. Exits 1
if a (t, node) of one log is missing in the other, or a line says match=0.
"""

import statistics
import sys


def fields(line):
    out = {}
    for tok in line.split()[1:]:
        k, sep, v = tok.partition("=")
        if sep:
            out[k] = v
    return out


def read(path, tag):
    rows = {}
    with open(path) as fh:
        for line in fh:
            if line.split(" ", 1)[0] == tag:
                f = fields(line)
                if "t" not in f or "node" not in f:
                    continue  # e.g. `replay recording ...`
                rows[(int(f["t"]), int(f["node"]))] = f
    return rows


def from_selftest(src, out):
    per = None
    lines = []
    with open(src) as fh:
        for line in fh:
            if line.startswith("calibration "):
                f = fields(line)
                per = int(f["instructions"]) / int(f["systick"])
            elif line.startswith("step "):
                if per is None:
                    sys.exit(f"ratios: {src}: a step line before the calibration line")
                f = fields(line)
                lines.append(
                    f"replay t={f['t']} node={f['node']} instructions={round(int(f['systick']) * per)} "
                    f"iterations={f['iterations']} status={f['status']} match=1"
                )
    if not lines:
        sys.exit(f"ratios: no step lines in {src}")
    with open(out, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print(f"ratios: {out}: {len(lines)} replay lines from {src} (systick x {per:g})")


def stats(v):
    return statistics.median(v), max(v)


def daqp_only(example, daqp_log):
    out = [f"Example {example}: DAQP {daqp_log} (no kernel log to join)"]
    for tag, label in (("daqp", "DAQP, warm working set"), ("daqp-cold", "DAQP, cold")):
        dq = read(daqp_log, tag)
        if dq:
            m, w = stats([int(f["instructions"]) for f in dq.values()])
            out.append(f"  {label}: {len(dq)} QPs, instructions median {m:.0f}, worst {w}")
    return out


def table(example, daqp_log, kernel_log):
    if kernel_log == "-":
        out = daqp_only(example, daqp_log)
        kern, bad = {}, []
    else:
        kern = read(kernel_log, "replay")
        bad = []
        if not kern:
            return [f"ratios: no replay lines in {kernel_log}"]
        out = [f"Example {example}: kernel {kernel_log}, DAQP {daqp_log}"]
    nomatch = [k for k, f in kern.items() if f.get("match") != "1"]
    if nomatch:
        bad.append(f"  {len(nomatch)} replay lines with match=0, e.g. (t, node) = {sorted(nomatch)[:3]}")
    for tag, label in (("daqp", "DAQP, warm working set"), ("daqp-cold", "DAQP, cold")):
        dq = read(daqp_log, tag)
        if not kern:
            break
        if not dq:
            bad.append(f"  no `{tag}` lines in {daqp_log}")
            continue
        keys = sorted(set(kern) & set(dq))
        miss_k = sorted(set(dq) - set(kern))
        miss_d = sorted(set(kern) - set(dq))
        if miss_k or miss_d:
            bad.append(
                f"  {tag}: {len(miss_k)} (t, node) without a replay line {miss_k[:3]}, "
                f"{len(miss_d)} replay lines without a DAQP line {miss_d[:3]}"
            )
        nomatch = [k for k in keys if dq[k].get("match") != "1"]
        if nomatch:
            bad.append(f"  {tag}: {len(nomatch)} DAQP solutions differ from the kernel's, e.g. {nomatch[:3]}")
        if not keys:
            continue
        ki = [int(kern[k]["instructions"]) for k in keys]
        di = [int(dq[k]["instructions"]) for k in keys]
        km, kw = stats(ki)
        dm, dw = stats(di)
        per_qp = statistics.median(a / b for a, b in zip(ki, di))
        out.append(f"  {label}: {len(keys)} QPs joined by (t, node)")
        out.append(f"    {'instructions':34} {'median':>9} {'worst':>9}")
        out.append(f"    {'kernel (node poll, replay)':34} {km:>9.0f} {kw:>9}")
        out.append(f"    {'DAQP (update f, b + solve)':34} {dm:>9.0f} {dw:>9}")
        out.append(f"    {'kernel / DAQP':34} {km / dm:>8.2f}x {kw / dw:>8.2f}x")
        out.append(f"    {'median of per-QP kernel / DAQP':34} {per_qp:>8.2f}x")
        differ = [k for k in keys if "kernel_iterations" in dq[k] and dq[k]["kernel_iterations"] != kern[k]["iterations"]]
        if differ and tag == "daqp":
            out.append(
                f"    note: at {len(differ)} of {len(keys)} (t, node) the kernel's iterations in the two logs differ "
                f"(e.g. {differ[:3]}): there the two runs did not solve the same QP"
            )
            same = [i for i, k in enumerate(keys) if k not in set(differ)]
            ks, ds = [ki[i] for i in same], [di[i] for i in same]
            out.append(
                f"    without them ({len(same)} QPs): kernel median {statistics.median(ks):.0f} worst {max(ks)}, "
                f"DAQP median {statistics.median(ds):.0f} worst {max(ds)}; kernel / DAQP "
                f"{statistics.median(ks) / statistics.median(ds):.2f}x at the median, {max(ks) / max(ds):.2f}x at worst, "
                f"{statistics.median(a / b for a, b in zip(ks, ds)):.2f}x median per QP"
            )
        kit = [int(kern[k]["iterations"]) for k in keys]
        dit = [int(dq[k]["iterations"]) for k in keys]
        out.append(
            f"    iterations: kernel median {statistics.median(kit):g} max {max(kit)}, "
            f"DAQP median {statistics.median(dit):g} max {max(dit)}"
        )
    setups = []
    with open(daqp_log) as fh:
        for line in fh:
            if line.startswith("daqp-setup "):
                setups.append(int(fields(line)["instructions"]))
    if setups:
        sm, sw = stats(setups)
        out.append(
            f"  DAQP setup (once per (subsystem, mode, delta), not in the figures above): "
            f"{len(setups)} setups, median {sm:.0f}, worst {sw} instructions"
        )
    if bad:
        out.append("  PROBLEMS:")
        out.extend(bad)
    return out, not bad


def main():
    args = sys.argv[1:]
    if args[:1] == ["--from-selftest"] and len(args) == 3:
        from_selftest(args[1], args[2])
        return 0
    if not args or len(args) % 3:
        sys.exit(__doc__)
    ok = True
    for i in range(0, len(args), 3):
        res = table(*args[i : i + 3])
        if isinstance(res, list):
            print("\n".join(res))
            ok = False
            continue
        lines, good = res
        print("\n".join(lines))
        ok &= good
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

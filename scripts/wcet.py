#!/usr/bin/env python3
"""The worst-case bound of the node step, from QEMU's instruction trace of a
replay image (docs/wcet.md).

    python3 scripts/wcet.py IMAGE.elf [--json OUT] [--name NAME]

IMAGE is a replay image (firmware/src/bin/replay.rs, built by
scripts/firmware.sh): it replays a recorded closed loop through every node
and then runs the worst-case probes (firmware/src/bin/replay/wcet.rs). This
script runs it once under qemu-system-arm with -icount shift=0, one
instruction per translation block and QEMU's `exec` log, and counts, for
every call of the functions below, the instructions from its entry to its
return (its callees included):

- `timed_poll`: a node's poll (the figure the replay reports per step);
- `QpSolver::solve_warm`: a QP solve; `Controller::lemma_start`'s solve (the
  re-plan's start projection) is counted apart;
- inside a solve: the scan (`most_violated` of Eq. 35's rows), the build of
  the row moved toward (`Constraints::row`) and each inner step
  (`QpSolver::change`), and the solve's own instructions between them;
- the probes' `ScanProbe::run`, `RowProbe::run` and `ChangeProbe::run`, which
  call the same functions on their longest paths.

The bound of node i's step poll, for a QP capped at K active-set changes (the
tables' `max_iterations`), is

    B = F + G0 + (K + 1) (S + R + Gs + Gr) + K (C + Gc)

- S: the scan on its longest path (the scan probe), the largest over i's
  modes and remaining dwell times; a solve scans at most K + 1 times (each
  scan but the last is followed by an addition, an iteration);
- R: the largest row build over every row of every mode (the row probes);
  once per scan at most;
- C: the inner step at its worst over the active-set sizes q = 0..n (the
  change probes): max(add-every(q), drop-first(q) + (q - 1) e,
  dual-drop-first(n) + (n - 1) e), e the extra of a pass of the dual step
  length's loop that replaces t1 (from add-every - add-once); at most K;
- G0, Gs, Gr, Gc: the solve's own instructions before its first call and
  after a scan, a row build or an inner step up to the next call or its
  return, each the largest seen in the replay and in the solve probes (a
  solve capped at 0, whose exit after a row build no replay at the tables'
  caps takes; straight-line code);
- F: the poll without its solve (the step's set-up and finish, the frames),
  the largest seen for node i in the replay.

S, R and C are the functions' longest paths, which the probes force; the
composition follows the solver's loop structure. F and the G terms are
measured maxima of code without data-dependent loops: evidence, not proof.
Checks that could fail: every probe took its path (and a scan probe's judge
ran once per row it announced); every scan, row build and inner step seen
in the replay is at most S, R and C; every poll is at most its node's B.
The last is a weak test of the bound at the tables' caps (the polls are a
few per cent of it); the capped replay of scripts/firmware.sh (K = 2) comes
to about a third.

Figures in instructions and in microseconds at 170 MHz (one instruction per
cycle: the STM32G474's core at its top clock; loads, divisions and square
roots take more cycles than one, so this is the instruction budget, not a
cycle count). Prints a table; exits 1 if a check fails.
"""

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile

BOARD_MHZ = 170

KINDS = {
    "poll": re.compile(r"10timed_poll17h"),
    "step": re.compile(r"Controller.*\$GT\$4step17h"),
    "solve": re.compile(r"QpSolver.*10solve_warm17h"),
    "lemma": re.compile(r"11lemma_start17h"),
    "scan": re.compile(r"Eq35.*13most_violated17h"),
    "judge": re.compile(r"Eq35.*9judge_row17h"),
    "row": re.compile(r"constraints.*Eq35.*3row17h"),
    "change": re.compile(r"QpSolver.*6change17h"),
    "probe_scan": re.compile(r"ScanProbe.*3run17h"),
    "probe_row": re.compile(r"RowProbe.*3run17h"),
    "probe_change": re.compile(r"ChangeProbe.*3run17h"),
}


def tool(name):
    sysroot = subprocess.run(["rustc", "--print", "sysroot"], capture_output=True,
                             text=True, check=True).stdout.strip()
    host = re.search(r"host: (\S+)", subprocess.run(
        ["rustc", "-vV"], capture_output=True, text=True, check=True).stdout).group(1)
    return os.path.join(sysroot, "lib", "rustlib", host, "bin", name)


def symbols(elf):
    """Entry address -> kind, for the functions above (each must be there)."""
    out = subprocess.run([tool("llvm-nm"), "-S", elf], capture_output=True,
                         text=True, check=True).stdout
    entries = {}
    found = {k: 0 for k in KINDS}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) != 4 or parts[2] not in "tT":
            continue
        for kind, rx in KINDS.items():
            if rx.search(parts[3]):
                entries[int(parts[0], 16)] = kind
                found[kind] += 1
    missing = [k for k, n in found.items() if n == 0 and k != "lemma"]
    if missing:
        sys.exit(f"wcet: {elf}: no symbol for {', '.join(missing)} (not a replay image "
                 "with its probes, or a function was inlined)")
    return entries


class Frame:
    __slots__ = ("kind", "start", "ret", "children", "parent")

    def __init__(self, kind, start, ret, parent):
        self.kind, self.start, self.ret, self.parent = kind, start, ret, parent
        self.children = []  # (kind, cost, start, end) of the tracked callees


def one_instruction_per_block():
    """QEMU's option for one instruction per translation block (so that the
    exec log has a line per instruction): -singlestep before 8.1."""
    out = subprocess.run(["qemu-system-arm", "--version"], capture_output=True, text=True,
                         check=True).stdout
    major, minor = map(int, re.search(r"version (\d+)\.(\d+)", out).groups())
    if (major, minor) >= (8, 1):
        return ["-accel", "tcg,one-insn-per-tb=on"]
    return ["-singlestep"]


def return_sites(elf, entries):
    """Tracked function -> the return addresses of its calls (each a bl,
    4 bytes): while a call runs, the caller's code does not, so the first of
    them the trace reaches is the return."""
    out = subprocess.run([tool("llvm-objdump"), "-d", "--no-show-raw-insn", elf],
                         capture_output=True, text=True, check=True).stdout
    rets = {a: set() for a in entries}
    for m in re.finditer(r"^\s*([0-9a-f]+):\s+bl\s+0x([0-9a-f]+)\b", out, re.M):
        target = int(m.group(2), 16)
        if target in entries:
            rets[target].add(int(m.group(1), 16) + 4)
    return rets


def trace(elf, console):
    """Run the image; the tracked calls in the order they return, as (kind,
    cost, frame), and QEMU's exit status.

    QEMU logs one line per instruction; grep keeps the lines of the tracked
    functions' entries and of their return addresses (and every line that
    is not an instruction, to keep the count), so that Python reads a few
    thousand lines, not millions."""
    entries = symbols(elf)
    rets = return_sites(elf, entries)
    every = set(entries).union(*rets.values())
    # fixed strings (Aho-Corasick: as fast as reading the log); the lines
    # that are not instructions are QEMU's icount notes, these two kinds
    patterns = [f"/{a:08x}/" for a in sorted(every)]
    patterns += ["cpu_io_recompile", "Stopped execution"]
    with tempfile.TemporaryDirectory() as tmp:
        fifo = os.path.join(tmp, "exec.log")
        os.mkfifo(fifo)
        qemu = subprocess.Popen(
            ["qemu-system-arm", "-cpu", "cortex-m4", "-machine", "mps2-an386",
             "-nographic", "-semihosting-config", "enable=on,target=native",
             "-icount", "shift=0", *one_instruction_per_block(), "-d", "exec,nochain",
             "-D", fifo, "-kernel", elf],
            stdin=subprocess.DEVNULL, stdout=console, stderr=subprocess.STDOUT)
        listed = os.path.join(tmp, "patterns")
        with open(listed, "w") as f:
            f.write("\n".join(patterns) + "\n")
        grep = subprocess.Popen(["grep", "-n", "-F", "-f", listed, fifo],
                                stdout=subprocess.PIPE, text=True)
        calls = []
        other = 0  # lines before this one that are not executed instructions
        stack = []
        last = (None, None)  # (line number, undo) of the last line acted on
        for line in grep.stdout:
            number, _, text = line.partition(":")
            number = int(number)
            if not text.startswith("Trace"):
                # QEMU's icount notes: the instruction logged on the line
                # before was not executed (rewound, or stopped before), and
                # is logged again when it is
                other += 2
                if last[0] == number - 1:
                    last[1]()
                last = (None, None)
                continue
            # "Trace 0: 0x... [00800408/0000e936/00000110/ff020201] symbol"
            b = text.index("/") + 1
            pc = int(text[b:b + 8], 16)
            count = number - other  # instructions up to this one
            popped = []
            while stack and pc in stack[-1].ret:
                f = stack.pop()
                cost = count - 1 - f.start
                calls.append((f.kind, cost, f))
                if stack:
                    stack[-1].children.append((f.kind, cost, f.start, count - 1))
                popped.append(f)
            kind = entries.get(pc)
            pushed = None
            if kind is not None:
                pushed = Frame(kind, count - 1, rets[pc], stack[-1] if stack else None)
                stack.append(pushed)
            if popped or pushed:
                def undo(popped=popped, pushed=pushed):
                    if pushed is not None:
                        stack.pop()
                    for f in reversed(popped):
                        calls.pop()
                        if stack:
                            stack[-1].children.pop()
                        stack.append(f)
                last = (number, undo)
        grep.wait()
        rc = qemu.wait()
    if stack:
        sys.exit(f"wcet: {elf}: calls of {[f.kind for f in stack]} never returned in the "
                 "trace (entered by a tail call?)")
    return calls, rc


def solve_parts(frame, cost):
    """A solve's own instructions between its calls: each segment charged to
    the call before it (or to the start)."""
    segs = {"start": 0, "scan": 0, "row": 0, "change": 0}
    last, at = "start", frame.start
    for kind, _, s, e in frame.children:
        segs[last] = max(segs[last], s - at)
        if kind in segs:
            last = kind
        at = e
    segs[last] = max(segs[last], frame.start + cost - at)
    return segs


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("elf")
    ap.add_argument("--json", help="write the figures as JSON to this file")
    ap.add_argument("--name", help="the example's name in the table")
    ap.add_argument("--console", help="keep the image's console output in this file")
    ap.add_argument("--markdown", action="store_true",
                    help="also print the table in markdown (docs/benchmarks.md)")
    ap.add_argument("--steps", action="store_true",
                    help="also print each step's poll split into its parts")
    args = ap.parse_args()
    name = args.name or os.path.basename(args.elf)

    console_path = args.console
    if console_path is None:
        with tempfile.NamedTemporaryFile("w+", suffix=".log", delete=False) as con:
            console_path = con.name
    with open(console_path, "w") as console:
        print(f"wcet: {name}: tracing {args.elf} under qemu-system-arm", file=sys.stderr,
              flush=True)
        calls, rc = trace(args.elf, console)
    lines = open(console_path).read().splitlines()
    failures = []
    if rc != 0:
        failures.append(f"the image exited with status {rc} (console: {console_path})")

    # the replay's step lines (one per poll that stepped) and the probe lines
    steps = [dict(kv.split("=") for kv in l.split()[1:]) for l in lines
             if l.startswith("replay t=")]
    nodes = {}
    probe_lines = []
    for l in lines:
        if l.startswith("wcet node="):
            d = dict(kv.split("=") for kv in l.split()[1:])
            nodes[int(d["node"])] = {k: int(v) for k, v in d.items()}
        elif l.startswith("wcet probe "):
            probe_lines.append(dict(kv.split("=") for kv in l.split()[2:]))

    # polls with a step, in order: their cost and their solve's parts
    polls = [(c, f) for k, c, f in calls if k == "poll"]
    # the polls that stepped: the ancestors of the steps
    step_polls = set()
    for k, c, f in calls:
        if k == "step":
            p = f.parent
            while p is not None and p.kind != "poll":
                p = p.parent
            if p is not None:
                step_polls.add(id(p))
    stepping = [(c, f) for c, f in polls if id(f) in step_polls]
    if len(stepping) != len(steps):
        failures.append(f"{len(stepping)} polls with a step in the trace, "
                        f"{len(steps)} step lines on the console")

    def ancestor(f, kind):
        p = f.parent
        while p is not None:
            if p.kind == kind:
                return p
            p = p.parent
        return None

    # every solve, scan, row and change of the replay (not of the probes)
    seen = {"scan": 0, "row": 0, "change": 0}
    glue = {"start": 0, "scan": 0, "row": 0, "change": 0}
    solve_of_poll = {}
    lemma_of_poll = {}
    for k, c, f in calls:
        poll = ancestor(f, "poll")
        in_lemma = ancestor(f, "lemma") is not None
        if k == "solve" and not in_lemma:
            # the solve's own instructions, in the replay and in the solve
            # probes (a capped solve's exit)
            segs = solve_parts(f, c)
            for s, v in segs.items():
                glue[s] = max(glue[s], v)
        if poll is None:
            continue
        if k in seen and not in_lemma:
            seen[k] = max(seen[k], c)
        if k == "solve":
            if in_lemma:
                lemma_of_poll[id(poll)] = lemma_of_poll.get(id(poll), 0) + c
                continue
            solve_of_poll[id(poll)] = solve_of_poll.get(id(poll), 0) + c

    # the probes, in the order of their lines
    probe_calls = [(k, c, f) for k, c, f in calls if k.startswith("probe_")]
    inner = {"probe_scan": "scan", "probe_row": "row", "probe_change": "change"}
    # rows judged inside each probe's scan (the judge's calls below it)
    judged_in = {}
    for k, c, f in calls:
        if k == "judge":
            probe = ancestor(f, "probe_scan")
            if probe is not None:
                judged_in[id(probe)] = judged_in.get(id(probe), 0) + 1
    costs = []
    for k, c, f in probe_calls:
        sub = [ch for ch in f.children if ch[0] == inner[k]]
        costs.append((k, sub[0][1] if sub else None, judged_in.get(id(f), 0)))
    scan_worst, row_worst, change = {}, {}, {}
    ci = 0
    for p in probe_lines:
        node = int(p["node"])
        if p.get("ok") != "1":
            failures.append(f"probe {p} did not take its path")
        if p["kind"] == "solve":
            continue  # its segments are in the solves' own instructions above
        want = "probe_" + p["kind"]
        n_calls = int(p["rows"]) if p["kind"] == "row" else 1
        got = costs[ci:ci + n_calls]
        ci += n_calls
        if len(got) != n_calls or any(k != want or c is None for k, c, _ in got):
            failures.append(f"probe {p}: its calls are not in the trace")
            continue
        worst = max(c for _, c, _ in got)
        # the scan's longest path judges every row in excess: as many calls
        # of the judge as the probe announced (a group skipped by its ball
        # test, or a row not judged, would show as fewer)
        if p["kind"] == "scan" and got[0][2] != int(p["judged"]):
            failures.append(f"probe {p}: the scan judged {got[0][2]} rows, not "
                            f"{p['judged']}")
        if p["kind"] == "scan":
            scan_worst[node] = max(scan_worst.get(node, 0), worst)
        elif p["kind"] == "row":
            row_worst[node] = max(row_worst.get(node, 0), worst)
        else:
            change.setdefault(node, {})[(int(p["q"]), p["path"])] = worst
    if ci != len(costs):
        failures.append(f"{len(costs)} probe calls in the trace, {ci} announced")

    # the inner step's worst per node: the add paths as they are, the drops
    # with every pass of t1's loop charged its replacement (e per pass)
    change_worst = {}
    for node, c in change.items():
        n = nodes[node]["nz"]
        e = 0.0
        for q in range(2, n):
            if (q, "add-every") in c and (q, "add-once") in c:
                e = max(e, (c[(q, "add-every")] - c[(q, "add-once")]) / (q - 1))
        worst = 0
        for (q, path), v in c.items():
            if path in ("drop-first", "dual-drop-first"):
                v = v + max(q - 1, 0) * e
            worst = max(worst, v)
        change_worst[node] = int(-(-worst // 1))

    # per node: the fixed part, the bound, the measured worst
    table = []
    for (c, f), s in zip(stepping, steps):
        node = int(s["node"])
        solve = solve_of_poll.get(id(f), 0)
        lemma = lemma_of_poll.get(id(f), 0)
        nd = nodes.setdefault(node, {})
        nd["fixed"] = max(nd.get("fixed", 0), c - solve - lemma)
        nd["worst"] = max(nd.get("worst", 0), c)
        nd["lemma"] = max(nd.get("lemma", 0), lemma)
        nd["steps"] = nd.get("steps", 0) + 1
    if args.steps:
        print("  t node   poll  solve  scans(n, sum)  rows(n, sum)  changes(n, sum)  own")
        for (c, f), s in zip(stepping, steps):
            parts = {"scan": [], "row": [], "change": []}
            own = 0
            for k, cc, ff in calls:
                if k in parts and ancestor(ff, "poll") is f and ancestor(ff, "lemma") is None:
                    parts[k].append(cc)
            solve = solve_of_poll.get(id(f), 0)
            own = solve - sum(sum(v) for v in parts.values())
            print(f"  {s['t']:>2} {s['node']:>3} {c:>7} {solve:>6}"
                  + "".join(f"  {len(v):>3} {sum(v):>7}" for v in parts.values())
                  + f"  {own:>5}")
    for k in ("scan", "row", "change"):
        if seen[k] > max((scan_worst, row_worst, change_worst)[("scan", "row", "change").index(k)]
                         .values(), default=0):
            failures.append(f"a {k} in the replay took {seen[k]} instructions, more than its "
                            "probe's longest path")
    for node in sorted(nodes):
        nd = nodes[node]
        if "cap" not in nd or "worst" not in nd:
            continue
        K = nd["cap"]
        S, R, C = scan_worst.get(node, 0), row_worst.get(node, 0), change_worst.get(node, 0)
        bound = (nd["fixed"] + glue["start"] + (K + 1) * (S + R + glue["scan"] + glue["row"])
                 + K * (C + glue["change"]))
        row = {
            "node": node, "cap": K, "scan": S, "row": R, "change": C,
            "fixed": nd["fixed"], "bound": bound, "worst": nd["worst"],
            "steps": nd["steps"], "lemma": nd["lemma"],
        }
        table.append(row)
        if nd["worst"] > bound:
            failures.append(f"node {node}: a poll took {nd['worst']} instructions, "
                            f"above its bound {bound}")

    us = lambda v: v / BOARD_MHZ
    print(f"{name}: worst-case bound of the node step poll (instructions; us at "
          f"{BOARD_MHZ} MHz, one instruction per cycle)")
    print(f"  solve's own: start {glue['start']}, after a scan {glue['scan']}, "
          f"after a row {glue['row']}, after an inner step {glue['change']}")
    print(f"  {'node':>4} {'K':>3} {'scan S':>7} {'row R':>6} {'step C':>7} {'fixed F':>8} "
          f"{'bound':>9} {'bound us':>9} {'worst':>7} {'worst us':>9} {'share':>6}")
    for r in table:
        print(f"  {r['node']:>4} {r['cap']:>3} {r['scan']:>7} {r['row']:>6} {r['change']:>7} "
              f"{r['fixed']:>8} {r['bound']:>9} {us(r['bound']):>9.1f} {r['worst']:>7} "
              f"{us(r['worst']):>9.1f} {100 * r['worst'] / r['bound']:>5.1f}%")
    print(f"  replay: {sum(r['steps'] for r in table)} steps; seen at most: scan "
          f"{seen['scan']}, row {seen['row']}, inner step {seen['change']}")
    if args.markdown:
        print()
        print("| node | cap K | scan S | row R | inner step C | fixed F | bound | at 170 MHz "
              "| worst replayed | at 170 MHz | worst / bound |")
        print("|---|---|---|---|---|---|---|---|---|---|---|")
        for r in table:
            print(f"| {r['node']} | {r['cap']} | {r['scan']:,} | {r['row']:,} | {r['change']:,} "
                  f"| {r['fixed']:,} | {r['bound']:,} | {us(r['bound']) / 1000:.2f} ms "
                  f"| {r['worst']:,} | {us(r['worst']):.0f} us "
                  f"| {100 * r['worst'] / r['bound']:.1f} % |")
    if args.json:
        with open(args.json, "w") as out:
            json.dump({"name": name, "glue": glue, "seen": seen, "nodes": table}, out, indent=1)
    for f in failures:
        print(f"FAIL: {name}: {f}", file=sys.stderr)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""List the reachable panic call sites of a firmware ELF.

Reads the output of `llvm-objdump -d -l -C --no-show-raw-insn ELF` on stdin.
For every call into a panic function (core::panicking::*, rust_begin_unwind,
core::option::unwrap_failed, core::result::unwrap_failed, slice index
failures), it finds the branches that lead to the call (walking back over the
argument setup before it) and prints the source line of each branch: the
indexing, unwrap or arithmetic that can panic. Used by scripts/firmware.sh when
the panic-never image does not link (build the normal image, disassemble it,
feed it here).
"""

import re
import sys

PANIC = re.compile(
    r"core::panicking::|rust_begin_unwind|unwrap_failed|expect_failed"
    r"|slice_index_fail|slice_(start|end)_index_len_fail|slice_index_order_fail"
    r"|str_index_overflow_fail|panic_bounds_check|core::result::unwrap_failed"
)
FUNC = re.compile(r"^([0-9a-f]+) <(.*)>:$")
SRC = re.compile(r"^; (\S+:\d+)")
INSN = re.compile(r"^\s+([0-9a-f]+):\s+(\S+)\s*(.*)$")
TARGET = re.compile(r"0x([0-9a-f]+) <")
BRANCH = re.compile(r"^(b|bl|blx|cbz|cbnz)(eq|ne|hs|cs|lo|cc|mi|pl|vs|vc|hi|ls|ge|lt|gt|le|al)?(\.w|\.n)?$")


def main() -> int:
    insns = []  # (addr, mnemonic, operands, src, function)
    panic_funcs = {}
    src = None
    func = None
    for line in sys.stdin:
        line = line.rstrip("\n")
        m = FUNC.match(line)
        if m:
            func = m.group(2)
            if PANIC.search(func):
                panic_funcs[int(m.group(1), 16)] = func
            continue
        m = SRC.match(line)
        if m:
            src = m.group(1)
            continue
        m = INSN.match(line)
        if m:
            insns.append((int(m.group(1), 16), m.group(2), m.group(3), src, func))

    def target(ops):
        t = TARGET.search(ops)
        return int(t.group(1), 16) if t else None

    # calls into a panic function from outside the panic machinery
    calls = [
        k
        for k, (a, mn, ops, s, f) in enumerate(insns)
        if BRANCH.match(mn) and target(ops) in panic_funcs and not PANIC.search(f or "")
    ]
    # the block before each call: argument setup back to the previous branch
    entry = {}
    for k in calls:
        j = k
        while j > 0 and not BRANCH.match(insns[j - 1][1]) and insns[j - 1][4] == insns[k][4]:
            j -= 1
        for i in range(j, k + 1):
            entry[insns[i][0]] = k
    sites = {}
    for a, mn, ops, s, f in insns:
        t = target(ops)
        if BRANCH.match(mn) and t in entry:
            callee = panic_funcs.get(target(insns[entry[t]][2]), "?")
            sites.setdefault((s, callee), set()).add(f)
    # a call that is reached by falling through (no branch to its block)
    for k in calls:
        a, mn, ops, s, f = insns[k]
        reached = any(entry.get(t) == k for t in (target(o[2]) for o in insns) if t is not None)
        if not reached:
            sites.setdefault((s, panic_funcs.get(target(ops), "?")), set()).add(f)
    if not sites:
        print("no panic call sites found")
        return 0
    for (s, callee), funcs in sorted(sites.items(), key=lambda x: str(x[0])):
        print(f"{s}: -> {callee}  (in {', '.join(sorted(x or '?' for x in funcs))})")
    return 1


if __name__ == "__main__":
    sys.exit(main())

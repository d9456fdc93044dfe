#!/usr/bin/env bash
# The firmware image and its checks (firmware/, its own Cargo workspace):
#  1. build the release images for thumbv7em-none-eabihf: the self-test (the
#     four Example 1 controllers on one core) and the one-node image (one
#     controller, subsystem 1: the footprint of a single node);
#  2. footprint with llvm-size: flash (.vector_table + .text + .rodata + .data)
#     and static RAM (.data + .bss + .uninit + the stack reserve of memory.x);
#     fails if the one-node image needs more than 8 KiB of RAM. Its flash is
#     reported, not held: it holds the harness too (the plant's simulation,
#     all four subsystems' tables, the console); a node's flash is the board
#     image's, held to 64 KiB for every node of Examples 1-3 by scripts/board.sh;
#  3. run both under qemu-system-arm (mps2-an386, semihosting, -icount shift=0)
#     with a timeout: exit status, DONE line, every step Optimal, the run
#     repeatable; instructions per controller step (min/mean/max) and the stack
#     high-water mark; an image that overflows its stack on purpose
#     (--features overflow-probe) must be stopped by the MPU guard;
#  4. the panic-free link: the images built with `--features panic-never`
#     (a panic handler that references an undefined symbol) must link; if not,
#     the panicking call sites are listed (firmware/panic_sites.py);
#  5. the replay harness (firmware/src/bin/replay.rs) on Examples 1-3: each
#     example's closed loop recorded on the host (`dswmpc-sim trace`: every
#     frame each f32 node received, every poll, every frame sent and step
#     output; with switches, a lost frame and fallbacks), replayed through the
#     firmware's nodes built from that example's tables (DSWMPC_TABLES_RS,
#     DSWMPC_REPLAY): exit status, the summary line (no mismatch, every
#     recorded step), instructions per step; each run traced by
#     scripts/wcet.py, which times the image's worst-case probes and checks
#     every node's polls against the bound of its step (docs/wcet.md), and
#     Example 1 once more with the QP capped at 2 (its fallbacks); a
#     recording with one ulp flipped must fail; the replay image and the
#     processor-in-the-loop image (src/bin/pil.rs) link panic-free too;
#  6. footprint per example: the one-node image of each example's tables
#     (flash, static RAM, the stack high-water mark of its run and of the
#     replay, and a node poll's own stack), RAM within 8 KiB; the flash of a
#     node is the board image's (scripts/board.sh: every node of Examples 1-3).
#
# Needs: the Debian package qemu-system-arm, the rustup target
# thumbv7em-none-eabihf and the rustup component llvm-tools (llvm-size,
# llvm-nm, llvm-objdump), python3 (scripts/wcet.py, and the panic sites on a
# failure), grep.
# The images are built without the tables' `design` feature: the tables of
# Examples 1-3 are designed on the host by the main workspace's dswmpc-codegen
# (scripts/paper-tables.sh) and read from DSWMPC_TABLES_RS, so this workspace
# compiles nothing of the design stack.
set -euo pipefail
cd "$(dirname "$0")/../firmware"

limit_flash=$((64 * 1024))
limit_ram=$((8 * 1024))
run_timeout=120
target=thumbv7em-none-eabihf

# --- prerequisites ------------------------------------------------------------
missing=()
command -v qemu-system-arm >/dev/null 2>&1 ||
  missing+=("Debian package qemu-system-arm (apt-get install qemu-system-arm)")
command -v python3 >/dev/null 2>&1 ||
  missing+=("python3 (apt-get install python3): scripts/wcet.py")
if command -v rustup >/dev/null 2>&1; then
  rustup target list --installed | grep -qx "$target" ||
    missing+=("rustup target $target (rustup target add $target)")
fi
host=$(rustc -vV | sed -n 's/^host: //p')
tools="$(rustc --print sysroot)/lib/rustlib/$host/bin"
for t in llvm-size llvm-nm llvm-objdump; do
  if [ ! -x "$tools/$t" ]; then
    missing+=("rustup component llvm-tools (rustup component add llvm-tools): no $tools/$t")
    break
  fi
done
if [ "${#missing[@]}" -gt 0 ]; then
  echo "firmware: missing prerequisites:" >&2
  for m in "${missing[@]}"; do echo "  - $m" >&2; done
  exit 1
fi

tables=$(../scripts/paper-tables.sh)
# Example 1's tables unless a step says otherwise (the tables crate's own spec)
export DSWMPC_TABLES_RS=$tables/example1/tables.rs
nodesign=--no-default-features

images=target/images  # under firmware/
mkdir -p "$images"
elf=target/$target/release/dswmpc-firmware

build() { # name features...
  local name=$1
  shift
  local feat=()
  [ "$#" -gt 0 ] && feat=(--features "$(
    IFS=,
    echo "$*"
  )")
  # explicit returns: set -e does not apply inside `if build ...`
  cargo build -q --release $nodesign --bin dswmpc-firmware "${feat[@]}" || return 1
  cp "$elf" "$images/$name.elf" || return 1
}

# --- 1. build -----------------------------------------------------------------
opt=$(awk '/^\[profile.release\]/ { p = 1; next } /^\[/ { p = 0 } p && $1 == "opt-level" { print $3 }' Cargo.toml)
opt=${CARGO_PROFILE_RELEASE_OPT_LEVEL:-$opt}
echo "== firmware: release build (opt-level $opt, lto, codegen-units = 1, panic = abort)"
build selftest
build node one-node
echo "images: firmware/$images/selftest.elf (four controllers), firmware/$images/node.elf (one controller)"

# --- 2. footprint -------------------------------------------------------------
section() { # elf name -> size (0 if absent)
  "$tools/llvm-size" -A "$1" | awk -v s="$2" '$1 == s { print $2; f = 1 } END { if (!f) print 0 }'
}
symbol() { # elf name -> value (hex)
  "$tools/llvm-nm" "$1" | awk -v s="$2" '$3 == s { print $1 }'
}
footprint() { # elf -> "flash ram vector text rodata data bss uninit stack"
  local e=$1 v t r d b u lo hi
  v=$(section "$e" .vector_table)
  t=$(section "$e" .text)
  r=$(section "$e" .rodata)
  d=$(section "$e" .data)
  b=$(section "$e" .bss)
  u=$(section "$e" .uninit)
  lo=$(symbol "$e" _stack_end)
  hi=$(symbol "$e" _stack_start)
  local s=$((0x$hi - 0x$lo))
  echo "$((v + t + r + d)) $((d + b + u + s)) $v $t $r $d $b $u $s"
}
echo "== footprint (llvm-size -A)"
printf '%-9s %8s %8s   %s\n' image flash ram "flash = vector_table + text + rodata + data; ram = data + bss + uninit + stack reserve"
for name in selftest node; do
  read -r flash ram v t r d b u s <<<"$(footprint "$images/$name.elf")"
  printf '%-9s %8d %8d   (%d + %d + %d + %d; %d + %d + %d + %d)\n' \
    "$name" "$flash" "$ram" "$v" "$t" "$r" "$d" "$d" "$b" "$u" "$s"
  if [ "$name" = node ]; then
    node_flash=$flash
    node_ram=$ram
  fi
done
fail=0
if [ "$node_ram" -gt "$limit_ram" ]; then
  echo "FAIL: one node needs $node_ram bytes of static RAM (limit $limit_ram)" >&2
  fail=1
fi
[ "$fail" -eq 0 ] || exit 1
echo "one node: static RAM $node_ram <= $limit_ram bytes (flash $node_flash with the harness; a node's own: scripts/board.sh, within $limit_flash)"

# --- 3. run under qemu --------------------------------------------------------
qemu() { # elf log
  set +e
  timeout "$run_timeout" qemu-system-arm -cpu cortex-m4 -machine mps2-an386 -nographic \
    -semihosting-config enable=on,target=native -icount shift=0 -kernel "$1" \
    </dev/null >"$2" 2>&1
  local rc=$?
  set -e
  return $rc
}
check_run() { # name steps_expected
  local name=$1 expected=$2 log=$images/$1.log rc=0
  qemu "$images/$name.elf" "$log" || rc=$?
  if [ "$rc" -ne 0 ]; then
    [ "$rc" -eq 124 ] && echo "FAIL: $name did not finish within ${run_timeout}s" >&2
    echo "FAIL: $name exited with status $rc; its output ($log):" >&2
    tail -n 20 "$log" >&2
    return 1
  fi
  if ! grep -q '^DONE sse=' "$log"; then
    echo "FAIL: $name printed no DONE line ($log)" >&2
    return 1
  fi
  local steps optimal
  steps=$(grep -c '^step ' "$log" || true)
  optimal=$(grep '^step ' "$log" | grep -c ' status=Optimal ' || true)
  if [ "$steps" -ne "$expected" ] || [ "$optimal" -ne "$expected" ]; then
    echo "FAIL: $name: $steps step lines, $optimal Optimal, expected $expected" >&2
    return 1
  fi
  # repeatable under -icount: a second run prints the same bytes
  qemu "$images/$name.elf" "$log.again" || true
  if ! cmp -s "$log" "$log.again"; then
    echo "FAIL: $name: a second run printed something else ($log, $log.again)" >&2
    return 1
  fi
  # instructions per controller step, from SysTick and the calibration loop
  awk -v name="$name" '
    /^calibration / {
      for (i = 2; i <= NF; i++) { split($i, kv, "="); c[kv[1]] = kv[2] }
      per = c["instructions"] / c["systick"]
    }
    /^step / {
      for (i = 2; i <= NF; i++) { split($i, kv, "="); f[kv[1]] = kv[2] }
      v = f["systick"] * per
      n++; sum += v
      if (n == 1 || v < mn) mn = v
      if (v > mx) mx = v
      it += f["iterations"]; if (f["iterations"] > itmx) itmx = f["iterations"]
      cod += f["codec"] * per
    }
    /^stack / { stack = $0 }
    /^DONE / { done = $0 }
    END {
      printf "%s: %d controller steps, all Optimal; %s\n", name, n, done
      printf "  instructions per controller step (qemu -icount shift=0, %d per SysTick tick): min %d, mean %d, max %d\n", per, mn, sum / n, mx
      printf "  QP active-set changes per step: mean %.2f, max %d; codec (encode + decode of both frames) mean %d instructions\n", it / n, itmx, cod / n
      printf "  %s\n", stack
    }' "$log"
}
echo "== run under qemu-system-arm (mps2-an386, -icount shift=0)"
check_run selftest 60
check_run node 15
echo "logs: firmware/$images/selftest.log, firmware/$images/node.log"

# the stack guard: an image that overflows its reserve on purpose must end in
# a lockup (the MPU region below the reserve), not run on with the zeros the
# emulated board reads there
echo "== stack guard (--features overflow-probe)"
build overflow overflow-probe
probe_rc=0
qemu "$images/overflow.elf" "$images/overflow.log" || probe_rc=$?
if [ "$probe_rc" -eq 0 ] || ! grep -q 'Lockup' "$images/overflow.log" ||
  grep -q '^FAIL stack overflow did not fault' "$images/overflow.log"; then
  echo "FAIL: the overflow probe was not stopped by the guard (status $probe_rc; $images/overflow.log):" >&2
  grep -v '^[RSsd][0-9]' "$images/overflow.log" | tail -n 5 >&2
  exit 1
fi
echo "overflow probe: $(grep -m1 'Lockup' "$images/overflow.log") (status $probe_rc)"

# --- 4. panic-free link ---------------------------------------------------------
echo "== panic-free link (--features panic-never)"
panic_free=1
for v in "selftest panic-never" "node one-node panic-never"; do
  set -- $v
  name=$1
  shift
  if build "$name-panic-never" "$@" 2>"$images/$name-panic-never.err"; then
    echo "$name: links with the panic-never handler: no panic path is reachable"
  else
    panic_free=0
    echo "FAIL: $name: a panic path is reachable (the panic-never link failed):" >&2
    grep -E 'ERROR|error:' "$images/$name-panic-never.err" | head -n 5 >&2 || true
    echo "panicking call sites (from the normal image's disassembly):" >&2
    if command -v python3 >/dev/null 2>&1; then
      feats=()
      [ "$name" = node ] && feats=(one-node)
      build "$name" "${feats[@]}"
      "$tools/llvm-objdump" -d -l -C --no-show-raw-insn "$images/$name.elf" |
        python3 panic_sites.py >&2 || true
    else
      echo "  (python3 is needed to list them)" >&2
    fi
  fi
done
[ "$panic_free" -eq 1 ] || exit 1

# --- 5. replay harness: recorded host runs of Examples 1-3 -----------------------
# Example 1 last: the tables are left as sections 1-4 want them, so a rerun
# rebuilds nothing.
echo "== replay: host runs of Examples 1-3, frame by frame, through the firmware nodes"
replay_started=$SECONDS
repo=$(cd .. && pwd)
sim=$repo/target/release/dswmpc-sim # built by scripts/paper-tables.sh
recordings=$PWD/target/replay # under firmware/
mkdir -p "$recordings"
replay_elf=target/$target/release/dswmpc-replay
node_elf=$elf

with_tables() { # example command...: the command with that example's tables
  local e=$1
  shift
  DSWMPC_TABLES_RS="$tables/example$e/tables.rs" "$@"
}
build_replay() { # example recording image [features]
  local feat=()
  [ -n "${4:-}" ] && feat=(--features "$4")
  with_tables "$1" env DSWMPC_REPLAY="$2" cargo build -q --release $nodesign --bin dswmpc-replay "${feat[@]}" || return 1
  cp "$replay_elf" "$images/$3.elf"
}
# run a replay image: its exit status, the summary; `want_fail` for the
# corrupted recording (it must exit non-zero with exactly one mismatch)
run_replay() { # name [want_fail]
  local name=$1 log=$images/$1.log rc=0
  if [ -n "${2:-}" ]; then
    qemu "$images/$name.elf" "$log" || rc=$?
  else
    # traced (scripts/wcet.py): the same run, and the worst-case bound of
    # each node's step from the image's probes, checked against its polls
    set +e
    timeout "$run_timeout" python3 ../scripts/wcet.py "$images/$name.elf" --name "$name" \
      --console "$log" --json "$images/$name.wcet.json" >"$images/$name.wcet.txt"
    rc=$?
    set -e
    cat "$images/$name.wcet.txt"
  fi
  local summary recorded lines
  summary=$(grep -E '^steps=[0-9]+ mismatches=[0-9]+ worst_instructions=[0-9]+ median_instructions=[0-9]+$' "$log" || true)
  recorded=$(sed -n 's/^replay recording .* steps=\([0-9]*\) .*/\1/p' "$log")
  lines=$(grep -c '^replay t=[0-9]* node=[0-9]* instructions=[0-9]* iterations=[0-9]* status=[A-Za-z]* match=[01]$' "$log" || true)
  if [ -n "${2:-}" ]; then
    if [ "$rc" -eq 0 ] || ! grep -q ' mismatches=1 ' <<<"$summary"; then
      echo "FAIL: $name: a recording with one ulp flipped must fail with one mismatch (status $rc, '$summary'; $log)" >&2
      return 1
    fi
    echo "$name: exit status $rc, $summary: the flipped bit is caught"
    return 0
  fi
  if [ "$rc" -ne 0 ] || [ -z "$summary" ] || [ -z "$recorded" ]; then
    [ "$rc" -eq 124 ] && echo "FAIL: $name did not finish within ${run_timeout}s" >&2
    echo "FAIL: $name exited with status $rc; its output ($log):" >&2
    grep -v '^replay t=.* match=1$' "$log" | tail -n 20 >&2
    return 1
  fi
  local steps mismatches
  steps=$(sed 's/^steps=\([0-9]*\) .*/\1/' <<<"$summary")
  mismatches=$(sed 's/.* mismatches=\([0-9]*\) .*/\1/' <<<"$summary")
  if [ "$mismatches" -ne 0 ] || [ "$steps" -ne "$recorded" ] || [ "$lines" -ne "$steps" ]; then
    echo "FAIL: $name: $summary, $recorded steps recorded, $lines step lines ($log)" >&2
    return 1
  fi
  awk -v name="$name" '
    /^replay recording / { rec = $0; sub(/^replay recording /, "", rec) }
    /^replay t=/ { for (i = 2; i <= NF; i++) { split($i, kv, "="); f[kv[1]] = kv[2] }; st[f["status"]]++ }
    /^stack / { stack = $0 }
    /^steps=/ { summary = $0 }
    END {
      s = ""; for (k in st) s = s sprintf("%s%s %d", s == "" ? "" : ", ", k, st[k])
      printf "%s: %s\n  recorded: %s\n  statuses: %s; %s\n", name, summary, rec, s, stack
    }' "$log"
}
declare -A foot
for e in 2 3 1; do
  rec=$recordings/example$e.bin
  corrupt=()
  [ "$e" = 1 ] && corrupt=(--corrupt-out "$recordings/example1-corrupt.bin")
  "$sim" trace "$repo/examples/paper/example$e.toml" --out "$rec" "${corrupt[@]}"
  build_replay "$e" "$rec" "replay-example$e"
  run_replay "replay-example$e"
  replay_stack=$(sed -n 's/^stack used=\([0-9]*\) .*/\1/p' "$images/replay-example$e.log")
  # 6. the one-node image of this example (Example 1's is section 1's node.elf)
  if [ "$e" = 1 ]; then
    node_log=$images/node.log
    cp "$images/node.elf" "$images/node-example1.elf"
  else
    with_tables "$e" cargo build -q --release $nodesign --bin dswmpc-firmware --features one-node
    cp "$node_elf" "$images/node-example$e.elf"
    node_log=$images/node-example$e.log
    qemu "$images/node-example$e.elf" "$node_log" ||
      echo "note: the one-node self-test of Example $e exited non-zero ($node_log); its stack figure is the replay's" >&2
  fi
  node_stack=$(sed -n 's/^stack used=\([0-9]*\) .*/\1/p' "$node_log")
  poll_stack=$(sed -n 's/^stack used=.* node=\([0-9]*\).*/\1/p' "$node_log" "$images/replay-example$e.log" | sort -n | tail -n 1)
  foot[$e]="$(footprint "$images/node-example$e.elf") ${node_stack:-0} ${replay_stack:-0} ${poll_stack:-0}"
done
build_replay 1 "$recordings/example1-corrupt.bin" replay-example1-corrupt
run_replay replay-example1-corrupt want_fail
if build_replay 1 "$recordings/example1.bin" replay-example1-panic-never panic-never 2>"$images/replay-panic-never.err"; then
  echo "replay: links with the panic-never handler: no panic path is reachable"
else
  echo "FAIL: replay: a panic path is reachable (the panic-never link failed):" >&2
  grep -E 'ERROR|error:' "$images/replay-panic-never.err" | head -n 5 >&2 || true
  exit 1
fi
# Example 1 again with the nodes' QP capped at 2 (trace --max-iterations, the
# image built with DSWMPC_REPLAY_CAP): the capped solves' exits and the
# fallbacks, which the runs at the tables' caps never take, checked against
# the bound at that cap
"$sim" trace "$repo/examples/paper/example1.toml" --max-iterations 2 \
  --out "$recordings/example1-cap2.bin"
export DSWMPC_REPLAY_CAP=2
build_replay 1 "$recordings/example1-cap2.bin" replay-example1-cap2
unset DSWMPC_REPLAY_CAP
run_replay replay-example1-cap2
echo "replay: $((SECONDS - replay_started)) s (4 recordings, 8 images)"
# the processor-in-the-loop image (src/bin/pil.rs; run by tests/python/test_pil.py)
if with_tables 1 cargo build -q --release $nodesign --bin dswmpc-pil --features panic-never 2>"$images/pil-panic-never.err"; then
  echo "pil: links with the panic-never handler: no panic path is reachable"
else
  echo "FAIL: pil: a panic path is reachable (the panic-never link failed):" >&2
  grep -E 'ERROR|error:' "$images/pil-panic-never.err" | head -n 5 >&2 || true
  exit 1
fi

# --- 6. footprint per example ---------------------------------------------------
# The one-node image of each example: its node reads its own tables
# (NODES_F32[0]) but its simulation of the plant and of the other three nodes
# reads the whole plant's (PLANT_F32: Example 3's 2401 topologies), so its
# flash is the harness's, not a node's: a node's flash is that of the board
# image, which links one node's tables alone, held to the budget for every
# node of Examples 1-3 by scripts/board.sh. Held here: static RAM plus the
# stack reserve within 8 KiB, the stack within its reserve; `node` is the
# deepest a node's poll went (the StackProbe of the run and of the replay).
echo "== footprint per example (one-node harness image; stack: high-water mark of its run, of the replay; node: a poll's own)"
printf '%-9s %8s %8s %8s %8s %8s %8s %8s\n' example flash code tables ram stack replay node
fail=0
for e in 1 2 3; do
  read -r flash ram v t r d b u s node_stack replay_stack poll_stack <<<"${foot[$e]}"
  printf '%-9s %8d %8d %8d %8d %8d %8d %8d\n' "example$e" "$flash" "$((v + t))" "$r" "$ram" "$node_stack" "$replay_stack" "$poll_stack"
  if [ "$ram" -gt "$limit_ram" ]; then
    echo "FAIL: example$e: one node needs $ram bytes of static RAM and stack reserve (limit $limit_ram)" >&2
    fail=1
  fi
  if [ "$node_stack" -ge "$s" ] || [ "$replay_stack" -ge "$s" ]; then
    echo "FAIL: example$e: the stack reserve ($s bytes) was exhausted" >&2
    fail=1
  fi
  if [ "$poll_stack" -le 0 ]; then
    echo "FAIL: example$e: no node stack figure (stack ... node=) in the logs" >&2
    fail=1
  fi
done
[ "$fail" -eq 0 ] || exit 1
echo "firmware checks passed"

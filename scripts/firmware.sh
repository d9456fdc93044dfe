#!/usr/bin/env bash
# The firmware image and its checks (firmware/, its own Cargo workspace):
#  1. build the release images for thumbv7em-none-eabihf: the self-test (the
#     four Example 1 controllers on one core) and the one-node image (one
#     controller, subsystem 1: the footprint of a single node);
#  2. footprint with llvm-size: flash (.vector_table + .text + .rodata + .data)
#     and static RAM (.data + .bss + .uninit + the stack reserve of memory.x);
#     fails if the one-node image needs more than 64 KiB of flash or 8 KiB of RAM;
#  3. run both under qemu-system-arm (mps2-an386, semihosting, -icount shift=0)
#     with a timeout: exit status, DONE line, every step Optimal, the run
#     repeatable; instructions per controller step (min/mean/max) and the stack
#     high-water mark;
#  4. the panic-free link: the images built with `--features panic-never`
#     (a panic handler that references an undefined symbol) must link; if not,
#     the panicking call sites are listed (firmware/panic_sites.py).
#
# Needs: the Debian package qemu-system-arm, the rustup target
# thumbv7em-none-eabihf and the rustup component llvm-tools (llvm-size,
# llvm-nm, llvm-objdump), python3 (only to list panic sites on a failure).
# The first build also compiles dswmpc-codegen for the host (the tables'
# build.rs designs Example 1), in firmware/target.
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
  cargo build -q --release "${feat[@]}" || return 1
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
if [ "$node_flash" -gt "$limit_flash" ]; then
  echo "FAIL: one node needs $node_flash bytes of flash (limit $limit_flash)" >&2
  fail=1
fi
if [ "$node_ram" -gt "$limit_ram" ]; then
  echo "FAIL: one node needs $node_ram bytes of static RAM (limit $limit_ram)" >&2
  fail=1
fi
[ "$fail" -eq 0 ] || exit 1
echo "one node: flash $node_flash <= $limit_flash, static RAM $node_ram <= $limit_ram bytes"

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
echo "firmware checks passed"

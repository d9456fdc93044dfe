#!/usr/bin/env bash
# Build the DAQP harness for one example's QPs and run it on the emulated
# Cortex-M4F, exactly as scripts/firmware.sh runs the firmware.
#   bench/daqp/m4f/run.sh EXAMPLE DUMP.jsonl CSRC OUTDIR
# writes OUTDIR/qps-exN.h, OUTDIR/daqp-exN.elf and OUTDIR/daqp-exN.log.
# arm-none-eabi-gcc (Debian gcc-arm-none-eabi 12.2, newlib-nano from
# libnewlib-arm-none-eabi) -O2 for cortex-m4 with the FPU (hard float), DAQP
# in single precision (DAQP_SINGLE_PRECISION), without its PROFILING timer.
# DAQP_M4F_OPT=-Os (say) builds at another level (the firmware is at "s").
set -euo pipefail
[ "$#" -eq 4 ] || { echo "usage: $0 EXAMPLE DUMP.jsonl CSRC OUTDIR" >&2; exit 2; }
ex=$1 dump=$2 csrc=$3 out=$4
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out"
python3 "$here/../qps_to_c.py" "$ex" "$dump" "$out/qps-ex$ex.h" >&2

cflags=(-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 "${DAQP_M4F_OPT:--O2}"
  -DDAQP_SINGLE_PRECISION -ffunction-sections -fdata-sections -Wall)
arm-none-eabi-gcc "${cflags[@]}" -I"$csrc/include" -I"$out" -DQP_HEADER="\"qps-ex$ex.h\"" \
  -o "$out/daqp-ex$ex.elf" "$here/main.c" "$here/startup.c" "$here/semihost.c" "$csrc"/src/*.c \
  -nostartfiles -T "$here/link.ld" --specs=nano.specs -u _printf_float -Wl,--gc-sections -lm

log=$out/daqp-ex$ex.log
rc=0
timeout 300 qemu-system-arm -cpu cortex-m4 -machine mps2-an386 -nographic \
  -semihosting-config enable=on,target=native -icount shift=0 -kernel "$out/daqp-ex$ex.elf" \
  </dev/null >"$log" 2>&1 || rc=$?
if [ "$rc" -ne 0 ]; then
  echo "daqp-m4f: example $ex exited with status $rc ($log):" >&2
  grep -E 'FAIL|match=0|DONE' "$log" | head -n 10 >&2 || tail -n 5 "$log" >&2
  exit 1
fi
grep -q '^calibration instructions=200000 systick=5000$' "$log" || {
  echo "daqp-m4f: the calibration is not 40 instructions per SysTick tick: $(grep '^calibration' "$log")" >&2
  exit 1
}
grep '^DONE' "$log" >&2

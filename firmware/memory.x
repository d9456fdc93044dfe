/* MPS2-AN386 (Cortex-M4F) as qemu-system-arm emulates it (`info mtree` of
   `-machine mps2-an386`):
     ZBT SSRAM1,   4 MiB at 0x0000_0000 (code; the vector table is read at 0),
     ZBT SSRAM2/3, 4 MiB at 0x2000_0000 (data).
   The stack gets a fixed reserve at the bottom of SSRAM2/3, below .data and
   .bss: it grows down towards 0x2000_0000, so an overflow leaves the RAM
   instead of overwriting the statics, and the reserve counts in the RAM
   figure. Below 0x2000_0000 the board has an unimplemented-device region
   (reads zero, writes dropped): the firmware's boot puts an MPU region of no
   access there (support::guard_stack) so that an overflow faults. cortex-m-rt paints [_stack_end, _stack_start) with 0xCCCC_CCCC
   (feature paint-stack); the firmware measures the high-water mark. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  STACK : ORIGIN = 0x20000000, LENGTH = 6K
  RAM   : ORIGIN = 0x20001800, LENGTH = 4M - 6K
}

_stack_end = ORIGIN(STACK);
_stack_start = ORIGIN(STACK) + LENGTH(STACK);

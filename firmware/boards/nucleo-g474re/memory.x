/* STM32G474RE (NUCLEO-G474RE): 512 KiB of flash at 0x0800_0000; SRAM1
   (80 KiB) and SRAM2 (16 KiB), contiguous at 0x2000_0000 (RM0440, "Memory
   map"). The 32 KiB CCM SRAM is not used.
   The stack gets a fixed reserve at the bottom of SRAM, below .data and
   .bss: it grows down towards 0x2000_0000, so an overflow leaves the RAM
   instead of overwriting the statics. The 32 KiB below (0x1FFF_8000, reserved
   but for bank 2's option bytes, which the image does not read) is an MPU
   region of no access (dswmpc-stack-guard), so that it faults. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 512K
  STACK : ORIGIN = 0x20000000, LENGTH = 16K
  RAM   : ORIGIN = 0x20004000, LENGTH = 96K - 16K
}

_stack_end = ORIGIN(STACK);
_stack_start = ORIGIN(STACK) + LENGTH(STACK);

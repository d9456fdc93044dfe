/* STM32G474RE (NUCLEO-G474RE): 512 KiB of flash at 0x0800_0000; SRAM1
   (80 KiB) and SRAM2 (16 KiB), contiguous at 0x2000_0000 (RM0440, "Memory
   map"). The 32 KiB CCM SRAM is not used. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 512K
  RAM   : ORIGIN = 0x20000000, LENGTH = 96K
}

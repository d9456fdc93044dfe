/* MPS2-AN386 (Cortex-M4F) as qemu-system-arm emulates it, as in
   firmware/memory.x: 4 MiB of code memory at 0 (the vector table is read at
   0), 4 MiB of data memory at 0x2000_0000. The heap (DAQP's workspaces,
   newlib's malloc through _sbrk in semihost.c) runs from the end of .bss up to
   the stack reserve at the top of the data memory. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}

_stack_top = ORIGIN(RAM) + LENGTH(RAM);
_stack_size = 64K;
_heap_limit = _stack_top - _stack_size;

ENTRY(reset_handler)

SECTIONS
{
  .vectors : { KEEP(*(.vectors)) } > FLASH
  .text : {
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > FLASH
  .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH
  .init_array : { KEEP(*(.init_array*)) } > FLASH
  .data : {
    . = ALIGN(4);
    _sdata = .;
    *(.data .data.*)
    . = ALIGN(4);
    _edata = .;
  } > RAM AT > FLASH
  _sidata = LOADADDR(.data);
  .bss (NOLOAD) : {
    . = ALIGN(4);
    _sbss = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(8);
    _ebss = .;
  } > RAM
  _heap_start = .;
  end = .;
}

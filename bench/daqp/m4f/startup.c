/* Minimal start-up for the DAQP harness on the MPS2-AN386 (Cortex-M4F):
   vector table, .data copy, .bss clear, FPU on, main, semihosting exit. */
#include <stdint.h>

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _stack_top;
extern int main(void);
__attribute__((noreturn)) void sh_exit(int code);

void reset_handler(void);
static void fault_handler(void) { sh_exit(3); }

__attribute__((section(".vectors"), used)) static const void *const vectors[16] = {
    &_stack_top,   /* initial stack pointer */
    reset_handler, /* reset */
    fault_handler, /* NMI */
    fault_handler, /* HardFault */
    fault_handler, /* MemManage */
    fault_handler, /* BusFault */
    fault_handler, /* UsageFault */
};

void reset_handler(void) {
    /* CP10 and CP11 full access (the FPU), before any floating-point instruction */
    volatile uint32_t *cpacr = (volatile uint32_t *)0xE000ED88u;
    *cpacr |= 0xFu << 20;
    __asm volatile("dsb\n\tisb" ::: "memory");
    uint32_t *src = &_sidata;
    for (uint32_t *dst = &_sdata; dst < &_edata;) *dst++ = *src++;
    for (uint32_t *dst = &_sbss; dst < &_ebss;) *dst++ = 0;
    sh_exit(main());
}

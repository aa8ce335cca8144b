/* Vector table and reset handler for the QEMU MPS2 AN386 (Cortex-M4F) / AN385 (Cortex-M3).
 * Reset: enable the FPU (CPACR: CP10, CP11 full access) before any C code can touch it, copy
 * .data, zero .bss, run main, exit through semihosting. Faults print and exit non-zero. */
#include <stdint.h>

#include "harness.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
int main(void);
void Reset_Handler(void);
void h8h_start(void);
void h8h_fault(void);

__attribute__((naked)) void Reset_Handler(void)
{
    __asm volatile(
#if defined(__ARM_FP)
        "ldr r0, =0xE000ED88\n"     /* CPACR */
        "ldr r1, [r0]\n"
        "orr r1, r1, #(0xF << 20)\n"
        "str r1, [r0]\n"
        "dsb\n"
        "isb\n"
#endif
        "ldr r0, =_estack\n"
        "mov sp, r0\n"
        "b h8h_start\n");
}

void h8h_start(void)
{
    uint32_t *src = &_sidata;
    uint32_t *dst;
    for (dst = &_sdata; dst < &_edata; ++dst) *dst = *src++;
    for (dst = &_sbss; dst < &_ebss; ++dst) *dst = 0u;
    h8h_exit(main());
}

void h8h_fault(void)
{
    h8h_write("FAULT\n");
    h8h_exit(1);
}

typedef void (*h8h_vector)(void);

__attribute__((section(".isr_vector"), used))
const h8h_vector h8h_vectors[16] = {
    (h8h_vector)(uintptr_t)&_estack,  /* initial SP */
    Reset_Handler,
    h8h_fault,  /* NMI */
    h8h_fault,  /* HardFault */
    h8h_fault,  /* MemManage */
    h8h_fault,  /* BusFault */
    h8h_fault,  /* UsageFault */
    0, 0, 0, 0,
    h8h_fault,  /* SVCall */
    h8h_fault,  /* DebugMonitor */
    0,
    h8h_fault,  /* PendSV */
    h8h_fault,  /* SysTick */
};

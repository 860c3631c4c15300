/*
 * Start-up for the emu-arm board (QEMU mps2-an386, Cortex-M4): the vector
 * table, the reset handler (copy .data, zero .bss, paint the stack) and the
 * default fault handler. Pure C99; symbols come from mps2_an386.ld.
 */
#include <stdint.h>

#include "emu_arm.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _sstack, _estack;

int main(void);
void Reset_Handler(void);
void Default_Handler(void);
void SysTick_Handler(void);
void UART0_RX_Handler(void);
void TIMER0_Handler(void);

/* The first word is the initial stack pointer, the rest are handlers. */
typedef union {
    void (*handler)(void);
    const void *sp;
} vector_t;

#define N_EXTERNAL_IRQS 32

__attribute__((section(".isr_vector"), used)) static const vector_t vectors[16 + N_EXTERNAL_IRQS] = {
    [0] = {.sp = &_estack},
    [1] = {.handler = Reset_Handler},
    [2] = {.handler = Default_Handler},  /* NMI */
    [3] = {.handler = Default_Handler},  /* HardFault */
    [4] = {.handler = Default_Handler},  /* MemManage */
    [5] = {.handler = Default_Handler},  /* BusFault */
    [6] = {.handler = Default_Handler},  /* UsageFault */
    [11] = {.handler = Default_Handler}, /* SVCall */
    [12] = {.handler = Default_Handler}, /* DebugMon */
    [14] = {.handler = Default_Handler}, /* PendSV */
    [15] = {.handler = SysTick_Handler},
    [16 + 0] = {.handler = UART0_RX_Handler},
    [16 + 8] = {.handler = TIMER0_Handler},
};

static uint32_t current_sp(void)
{
    uint32_t sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    return sp;
}

void Reset_Handler(void)
{
    const uint32_t *src = &_sidata;
    uint32_t *dst;
    volatile uint32_t *p;
    uint32_t limit;

    for (dst = &_sdata; dst < &_edata;) {
        *dst++ = *src++;
    }
    for (dst = &_sbss; dst < &_ebss;) {
        *dst++ = 0u;
    }
    /* Paint the stack below our own frame (64 bytes of margin). */
    limit = current_sp() - 64u;
    for (p = &_sstack; (uint32_t)(uintptr_t)p < limit; ++p) {
        *p = EMU_ARM_STACK_PAINT;
    }
    SCB_VTOR = (uint32_t)(uintptr_t)vectors;
    (void)main();
    for (;;) {
        __asm__ volatile("wfi");
    }
}

void Default_Handler(void)
{
    /* An unexpected exception: stop here (visible in a debugger as a tight loop). */
    for (;;) {
    }
}

uint32_t emu_arm_stack_unused(void)
{
    const volatile uint32_t *p = &_sstack;
    uint32_t n = 0;
    while (p < &_estack && *p == EMU_ARM_STACK_PAINT) {
        ++p;
        n += 4u;
    }
    return n;
}

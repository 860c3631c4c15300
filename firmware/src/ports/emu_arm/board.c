/*
 * emu-arm board support: CMSDK UART0 (interrupt-driven RX into a ring buffer,
 * polled TX), the clock, WFI idle, LED, board identity and main(). The
 * simulated sensor chips live apart in sim_i2c.c (over src/sim/sim_chips.c).
 *
 * Time: CMSDK APB timer 0 counts the 25 MHz clock freely (its wrap interrupt,
 * every 171.8 s, extends it to 64 bits); hal_millis() and emu_arm_micros()
 * are derived from it, so they are exact whatever wakes the CPU.
 * Wake-ups: SysTick interrupts every 1 ms, so hal_idle() returns within 1 ms.
 * Only after QUIET_MS without UART or I2C traffic (the firmware is idle: no
 * stream, no pending command) does SysTick slow to one interrupt per SLOW_MS;
 * a received byte switches back at once (in the RX interrupt), as does any TX
 * or I2C transaction. An emulator with a 1 kHz tick costs QEMU ~6 % of a host
 * core, with 100 Hz ~1 %.
 */
#include <stddef.h>
#include <stdint.h>

#include "app.h"
#include "emu_arm.h"
#include "hal.h"

/* FPGA I/O block of the MPS2: LED register (bit 0 = LED0). */
#define FPGAIO_LED REG32(0x40028000u)

/* CMSDK APB timer 0 (IRQ 8 on AN385/AN386). */
#define TIMER0_CTRL REG32(0x40000000u)
#define TIMER0_VALUE REG32(0x40000004u)
#define TIMER0_RELOAD REG32(0x40000008u)
#define TIMER0_INTSTATUS REG32(0x4000000Cu) /* write 1 to clear */
#define TIMER_CTRL_EN 0x1u
#define TIMER_CTRL_IRQEN 0x8u
#define TIMER0_IRQN 8u

#define TICK_FAST (SYSCLK_HZ / 1000u - 1u) /* 1 ms */
#define SLOW_MS 10u
#define TICK_SLOW (SYSCLK_HZ / 1000u * SLOW_MS - 1u)
#define QUIET_MS 250u


#define RX_RING_SIZE 1024u /* power of two */

static volatile uint8_t rx_ring[RX_RING_SIZE];
static volatile uint32_t rx_head; /* written by the RX interrupt */
static volatile uint32_t rx_tail; /* written by the main loop */
/* Set when the ring filled up: RX interrupts are off and the byte stays in
 * the UART, so QEMU stops delivering (lossless back-pressure, like the USB
 * CDC link of the real board). Cleared by hal_uart_read() once there is room. */
static volatile uint32_t rx_throttled;
static volatile uint32_t clk_hi;    /* wraps of timer 0 */
static volatile uint32_t ms_soft;   /* 1 ms ticks, valid while the tick is fast */
static volatile uint32_t activity;  /* UART or I2C traffic since the last hal_idle */
static volatile uint32_t tick_slow; /* SysTick at SLOW_MS */
static uint32_t last_activity_ms;

static void irq_disable(void) { __asm__ volatile("cpsid i" ::: "memory"); }
static void irq_enable(void) { __asm__ volatile("cpsie i" ::: "memory"); }

/* Moves bytes from the UART into the ring. Runs in the RX interrupt or with
 * interrupts masked. */
static void rx_drain(void)
{
    while (UART0_STATE & UART_STATE_RXFULL) {
        uint32_t head = rx_head;
        if (head - rx_tail >= RX_RING_SIZE) {
            UART0_CTRL &= ~UART_CTRL_RXIE;
            rx_throttled = 1u;
            return;
        }
        rx_ring[head & (RX_RING_SIZE - 1u)] = (uint8_t)UART0_DATA;
        rx_head = head + 1u;
    }
}

static uint64_t clk_cycles(void);

/* Back to 1 ms wake-ups (interrupts masked or in an interrupt handler). */
static void tick_fast(void)
{
    if (tick_slow) {
        ms_soft = (uint32_t)(clk_cycles() / (SYSCLK_HZ / 1000u));
        SYST_RVR = TICK_FAST;
        SYST_CVR = 0u; /* restart the period now: ms_soft counts whole ms from here */
        SCB_ICSR = SCB_ICSR_PENDSTCLR; /* a tick of the slow period must not count */
        tick_slow = 0u;
    }
}

void emu_arm_activity(void)
{
    activity = 1u;
    if (tick_slow) {
        irq_disable();
        tick_fast();
        irq_enable();
    }
}

void UART0_RX_Handler(void)
{
    UART0_INTSTATUS = UART_INT_RX;
    rx_drain();
    activity = 1u;
    tick_fast();
}

void SysTick_Handler(void)
{
    /* With the fast tick, count milliseconds in RAM: hal_millis() then costs no
     * device register read (a QEMU exit under its global lock) in the busy loop. */
    ms_soft = ms_soft + 1u;
}

void TIMER0_Handler(void)
{
    TIMER0_INTSTATUS = 1u;
    clk_hi = clk_hi + 1u;
}

static uint32_t primask_save_disable(void)
{
    uint32_t pm;
    __asm__ volatile("mrs %0, primask\n\tcpsid i" : "=r"(pm)::"memory");
    return pm;
}

static void primask_restore(uint32_t pm)
{
    __asm__ volatile("msr primask, %0" ::"r"(pm) : "memory");
}

/* 25 MHz clock cycles since reset. */
static uint64_t clk_cycles(void)
{
    uint32_t pm = primask_save_disable();
    uint32_t hi = clk_hi;
    uint32_t v = TIMER0_VALUE;
    if (TIMER0_INTSTATUS & 1u) {
        /* wrapped, interrupt not yet taken: count it, and read past the wrap */
        v = TIMER0_VALUE;
        hi += 1u;
    }
    primask_restore(pm);
    return ((uint64_t)hi << 32) | (uint64_t)(0xFFFFFFFFu - v);
}

int hal_uart_read(uint8_t *byte)
{
    uint32_t tail = rx_tail;
    if (tail == rx_head) {
        return 0;
    }
    *byte = rx_ring[tail & (RX_RING_SIZE - 1u)];
    rx_tail = tail + 1u;
    if (rx_throttled) {
        irq_disable();
        rx_throttled = 0u;
        UART0_CTRL |= UART_CTRL_RXIE;
        rx_drain(); /* bytes that arrived while RX interrupts were off */
        irq_enable();
    }
    return 1;
}

void hal_uart_write(const uint8_t *data, size_t len)
{
    size_t i;
    emu_arm_activity();
    for (i = 0; i < len; ++i) {
        while (UART0_STATE & UART_STATE_TXFULL) {
        }
        UART0_DATA = data[i];
    }
}

uint32_t hal_millis(void)
{
    if (!tick_slow) {
        return ms_soft; /* lags timer 0 by less than 1 ms, never runs ahead */
    }
    return (uint32_t)(clk_cycles() / (SYSCLK_HZ / 1000u));
}

uint32_t emu_arm_micros(void) { return (uint32_t)(clk_cycles() / (SYSCLK_HZ / 1000000u)); }

void hal_led(int on) { FPGAIO_LED = on ? 1u : 0u; }

void hal_idle(void)
{
    uint32_t now = hal_millis();
    /* Masking first closes the race with an RX interrupt between the check
     * and WFI; a pending interrupt still wakes WFI and runs after cpsie. */
    irq_disable();
    if (activity) {
        activity = 0u;
        last_activity_ms = now;
    } else if (!tick_slow && now - last_activity_ms >= QUIET_MS) {
        tick_slow = 1u; /* hal_millis() reads timer 0 from now on (>= ms_soft) */
        SYST_RVR = TICK_SLOW;
        SYST_CVR = 0u;
    }
    if (rx_tail == rx_head) {
        __asm__ volatile("wfi");
    }
    irq_enable();
}

uint8_t hal_board_id(void) { return SC_BOARD_EMU_ARM; }

const char *hal_board_name(void) { return "emu-arm"; }

uint32_t hal_stack_unused(void) { return emu_arm_stack_unused(); }

static void board_init(void)
{
    /* Timer 0: free-running 32-bit count of the 25 MHz clock. */
    TIMER0_CTRL = 0u;
    TIMER0_RELOAD = 0xFFFFFFFFu;
    TIMER0_VALUE = 0xFFFFFFFFu;
    TIMER0_INTSTATUS = 1u;
    TIMER0_CTRL = TIMER_CTRL_EN | TIMER_CTRL_IRQEN;
    NVIC_ICPR0 = 1u << TIMER0_IRQN;
    NVIC_ISER0 = 1u << TIMER0_IRQN;

    /* SysTick from the 25 MHz processor clock: a wake-up every millisecond. */
    SYST_RVR = TICK_FAST;
    SYST_CVR = 0u;
    SYST_CSR = SYST_CSR_ENABLE | SYST_CSR_TICKINT | SYST_CSR_CLKSOURCE;

    /* UART0 at 115200 baud (QEMU ignores the rate but needs BAUDDIV >= 16). */
    UART0_BAUDDIV = SYSCLK_HZ / 115200u;
    UART0_INTSTATUS = 0xFu;
    UART0_CTRL = UART_CTRL_TXEN | UART_CTRL_RXEN | UART_CTRL_RXIE;
    NVIC_ICPR0 = 1u << UART0_RX_IRQN;
    NVIC_ISER0 = 1u << UART0_RX_IRQN;
    irq_disable();
    rx_drain(); /* bytes QEMU held before the UART was enabled */
    irq_enable();
}

int main(void)
{
    board_init();
    app_init();
    for (;;) {
        app_poll();
    }
}

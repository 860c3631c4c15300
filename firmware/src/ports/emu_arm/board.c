/*
 * emu-arm board support: CMSDK UART0 (interrupt-driven RX into a ring buffer,
 * polled TX), SysTick millisecond clock, WFI idle, LED, board identity and
 * main(). The simulated sensor chips live apart in sim_chips.c.
 */
#include <stddef.h>
#include <stdint.h>

#include "app.h"
#include "emu_arm.h"
#include "hal.h"

/* FPGA I/O block of the MPS2: LED register (bit 0 = LED0). */
#define FPGAIO_LED REG32(0x40028000u)


#define RX_RING_SIZE 1024u /* power of two */

static volatile uint8_t rx_ring[RX_RING_SIZE];
static volatile uint32_t rx_head; /* written by the RX interrupt */
static volatile uint32_t rx_tail; /* written by the main loop */
/* Set when the ring filled up: RX interrupts are off and the byte stays in
 * the UART, so QEMU stops delivering (lossless back-pressure, like the USB
 * CDC link of the real board). Cleared by hal_uart_read() once there is room. */
static volatile uint32_t rx_throttled;
static volatile uint32_t ms_ticks;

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

void UART0_RX_Handler(void)
{
    UART0_INTSTATUS = UART_INT_RX;
    rx_drain();
}

void SysTick_Handler(void) { ms_ticks = ms_ticks + 1u; }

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
    for (i = 0; i < len; ++i) {
        while (UART0_STATE & UART_STATE_TXFULL) {
        }
        UART0_DATA = data[i];
    }
}

uint32_t hal_millis(void) { return ms_ticks; }

uint32_t emu_arm_micros(void)
{
    uint32_t ms;
    uint32_t cvr;
    do {
        ms = ms_ticks;
        cvr = SYST_CVR;
    } while (ms != ms_ticks);
    return ms * 1000u + (SYST_RVR - cvr) / (SYSCLK_HZ / 1000000u);
}

void hal_led(int on) { FPGAIO_LED = on ? 1u : 0u; }

void hal_idle(void)
{
    /* Masking first closes the race with an RX interrupt between the check
     * and WFI; a pending interrupt still wakes WFI and runs after cpsie.
     * SysTick wakes us at least every millisecond. */
    irq_disable();
    if (rx_tail == rx_head) {
        __asm__ volatile("wfi");
    }
    irq_enable();
}

uint8_t hal_board_id(void) { return HAL_BOARD_EMU_ARM; }

const char *hal_board_name(void) { return "emu-arm"; }

uint32_t hal_stack_unused(void) { return emu_arm_stack_unused(); }

static void board_init(void)
{
    /* SysTick from the 25 MHz processor clock: one interrupt per millisecond. */
    SYST_RVR = SYSCLK_HZ / 1000u - 1u;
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

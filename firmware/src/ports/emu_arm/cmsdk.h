/*
 * Registers of the MPS2 AN386 peripherals used by the emu-arm port:
 * CMSDK APB UART0 and the Cortex-M4 System Control Space (SysTick, NVIC, SCB).
 */
#ifndef EMU_ARM_CMSDK_H
#define EMU_ARM_CMSDK_H

#include <stdint.h>

#define REG32(addr) (*(volatile uint32_t *)(uintptr_t)(addr))

/* CMSDK APB UART0 (ARM DDI 0479, "APB UART"). */
#define UART0_BASE 0x40004000u
#define UART0_DATA REG32(UART0_BASE + 0x00u)
#define UART0_STATE REG32(UART0_BASE + 0x04u)
#define UART0_CTRL REG32(UART0_BASE + 0x08u)
#define UART0_INTSTATUS REG32(UART0_BASE + 0x0Cu) /* write 1 to clear */
#define UART0_BAUDDIV REG32(UART0_BASE + 0x10u)

#define UART_STATE_TXFULL 0x01u
#define UART_STATE_RXFULL 0x02u
#define UART_STATE_TXOVR 0x04u
#define UART_STATE_RXOVR 0x08u
#define UART_CTRL_TXEN 0x01u
#define UART_CTRL_RXEN 0x02u
#define UART_CTRL_RXIE 0x08u
#define UART_INT_TX 0x01u
#define UART_INT_RX 0x02u

/* UART0 RX is external interrupt 0 on AN385/AN386. */
#define UART0_RX_IRQN 0u

/* The FPGA image clocks the core (and SysTick's processor clock) at 25 MHz. */
#define SYSCLK_HZ 25000000u

/* SysTick. */
#define SYST_CSR REG32(0xE000E010u)
#define SYST_RVR REG32(0xE000E014u)
#define SYST_CVR REG32(0xE000E018u)
#define SYST_CSR_ENABLE 0x1u
#define SYST_CSR_TICKINT 0x2u
#define SYST_CSR_CLKSOURCE 0x4u /* 1 = processor clock */

/* NVIC. */
#define NVIC_ISER0 REG32(0xE000E100u)
#define NVIC_ICER0 REG32(0xE000E180u)
#define NVIC_ICPR0 REG32(0xE000E280u)

/* SCB. */
#define SCB_ICSR REG32(0xE000ED04u)
#define SCB_ICSR_PENDSTCLR (1u << 25)
#define SCB_VTOR REG32(0xE000ED08u)

#endif /* EMU_ARM_CMSDK_H */

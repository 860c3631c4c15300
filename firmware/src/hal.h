/*
 * Hardware-abstraction interface between the portable application core
 * (src/app/) and a port (src/ports/<port>/). C99, no allocation.
 *
 * A port provides every function below and a main() (or Arduino setup()/loop())
 * that calls app_init() once and then app_poll() forever.
 */
#ifndef SMARTCUP_HAL_H
#define SMARTCUP_HAL_H

#include <stddef.h>
#include <stdint.h>

#include "app/sc_proto.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- UART (the host link, 115200 8N1 on real boards) ---------------------- */
/* Non-blocking: returns 1 and stores a byte if one is pending, else 0. */
int hal_uart_read(uint8_t *byte);
/* Queues len bytes for transmission; may block until there is room. */
void hal_uart_write(const uint8_t *data, size_t len);

/* ---- I2C master (400 kHz on real boards), 7-bit addresses ---------------- */
/* Return HAL_I2C_OK, or an error: the address or a data byte was NACKed, or
 * the bus failed/timed out. A port never blocks for more than a few ms here. */
#define HAL_I2C_OK 0
#define HAL_I2C_NACK_ADDR 1
#define HAL_I2C_NACK_DATA 2
#define HAL_I2C_BUS_ERROR 3
int hal_i2c_write(uint8_t addr7, const uint8_t *data, size_t len);
int hal_i2c_read(uint8_t addr7, uint8_t *data, size_t len);

/* ---- time, LED, idle ------------------------------------------------------- */
uint32_t hal_millis(void);    /* monotonic milliseconds, wraps at 2^32 */
void hal_led(int on);
/* Called when the application has nothing to do: sleep until the next
 * interrupt (WFI) or return at once. Must return within 1 ms. */
void hal_idle(void);

/* ---- board identity -------------------------------------------------------- */
/* One of SC_BOARD_* (app/sc_proto.h, rendered from codegen/protocol.toml). */
uint8_t hal_board_id(void);
const char *hal_board_name(void); /* e.g. "emu-arm", at most 15 characters */

/* ---- emulated builds only ---------------------------------------------------
 * Ports with simulated sensor chips set their pressures / faults here; real
 * ports return -1 (the protocol then answers "unsupported"). */
int hal_sim_set_pressure(uint8_t chamber, uint32_t p_cpa);
int hal_sim_set_fault(uint8_t target, uint8_t fault);

/* ---- diagnostics ------------------------------------------------------------
 * Bytes of stack never used since reset (stack painting), or 0xFFFFFFFF if
 * the port cannot tell. */
uint32_t hal_stack_unused(void);

#ifdef __cplusplus
}
#endif

#endif /* SMARTCUP_HAL_H */

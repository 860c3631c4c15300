/*
 * smartcup portable application core: public API for ports.
 *
 * A port calls app_init() once after its hardware is up (UART, I2C, timer),
 * then app_poll() forever. app_poll() never blocks for more than a few ms
 * (one step of the sensor state machine plus at most one frame's dispatch);
 * when it has nothing to do it calls hal_idle().
 *
 * Everything is static (no malloc); the RAM the core uses is reported by
 * `size` on the port's image (see docs/protocol.md, "Resources").
 *
 * The serial protocol (text + binary) is specified in docs/protocol.md.
 */
#ifndef SMARTCUP_APP_H
#define SMARTCUP_APP_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SC_FW_VERSION_MAJOR 0
#define SC_FW_VERSION_MINOR 1
#define SC_FW_VERSION_PATCH 0
#define SC_FW_VERSION_STRING "0.1.0"

/* Initialises all application state, prints the start-up banner. */
void app_init(void);
/* Runs one step: drains pending UART bytes through the receiver, advances
 * the sensor state machine, emits stream output, blinks the LED. */
void app_poll(void);
/* 1 while a deferred reply (SAMPLE, averaging TARE) is still to be sent: a port
 * that wants to stop (e.g. the host port at end of input) polls until 0. */
int app_busy(void);

#ifdef __cplusplus
}
#endif

#endif /* SMARTCUP_APP_H */

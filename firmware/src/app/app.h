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

#include "sc_version.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Initialises all application state, prints the start-up banner. */
void app_init(void);
/* Runs one step: drains pending UART bytes through the receiver, advances
 * the sensor state machine, emits stream output, blinks the LED. */
void app_poll(void);
/* 1 while a deferred reply (SAMPLE, averaging TARE) is still to be sent: a port
 * that wants to stop (e.g. the host port at end of input) polls until 0. */
int app_busy(void);

/* ---- inspection (C unit tests and fuzzers; ports do not need these) ------ */
struct sc_app_state; /* sc_app_t, app_state.h */
/* The application's one state struct (owned by app.c). */
struct sc_app_state *app_state(void);
/* Feeds one received byte (now_ms = hal_millis()) through the receiver, and a
 * frame it ends through the dispatcher, as app_poll() does for each byte. */
void app_rx_byte(uint8_t b, uint32_t now_ms);
/* Cup state (SC_STATE_*) of the SC_N_CH gauge pressures g (all valid, tared). */
uint8_t app_classify(const int32_t *g, uint32_t contact_cpa, uint32_t seal_cpa);
/* 1 if the SC_N_CH averaged absolute pressures may be taken as the automatic tare. */
int app_auto_tare_plausible(const int32_t *mean);

#ifdef __cplusplus
}
#endif

#endif /* SMARTCUP_APP_H */

/*
 * Dispatch layer (docs/protocol.md "Commands"): one command frame in, its
 * effect on the application state passed in, and exactly one reply out
 * through the frame layer, or a deferred one registered in the state (SAMPLE,
 * averaging TARE) for the main loop to send.
 */
#ifndef SMARTCUP_DISPATCH_H
#define SMARTCUP_DISPATCH_H

#include <stddef.h>
#include <stdint.h>

#include "app_state.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Entry point: a decoded raw frame (sync, cmd, seq, payload, crc LE): checks
 * length, CRC and sync (sc_frame_check), then dispatches. */
void sc_dispatch(sc_app_t *app, const uint8_t *raw, size_t len);
/* Entry point: dispatches a frame whose CRC was already checked. */
void sc_dispatch_cmd(sc_app_t *app, uint8_t cmd, uint8_t seq, const uint8_t *payload,
                     size_t len);
/* Starts an averaging tare of n cycles (how: SC_TARE_BINARY or SC_TARE_TEXT;
 * seq: the request's, for the binary reply). */
void sc_start_tare(sc_app_t *app, uint8_t n, uint8_t how, uint8_t seq);
/* Sends the TARE reply: the four tare values in force. */
void sc_reply_tare(sc_app_t *app, uint8_t seq);

#ifdef __cplusplus
}
#endif

#endif /* SMARTCUP_DISPATCH_H */

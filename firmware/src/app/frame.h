/*
 * Frame layer (docs/protocol.md "Framing", "Receiver"): the byte-by-byte
 * receiver, the raw-frame checks (length, CRC-16, sync) and the streaming
 * COBS sender. It knows frames, not commands: a good frame is handed back to
 * the caller, bytes go out through the write callback given at init.
 * No file-scope state: everything is in the sc_link_t the caller owns.
 */
#ifndef SMARTCUP_FRAME_H
#define SMARTCUP_FRAME_H

#include <stddef.h>
#include <stdint.h>

#include "sc_proto.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Sends len bytes (hal_uart_write on every port). */
typedef void (*sc_write_fn)(const uint8_t *data, size_t len);

/* Receiver states. */
#define SC_RX_TEXT 0u
#define SC_RX_FRAME 1u
#define SC_RX_DISCARD 2u

/* rx_buf is not the last member: a trailing array would count as a flexible
 * one for the bounds sanitizer, which then could not see an overrun. */
typedef struct {
    uint8_t rx_buf[SC_MAX_ENCODED];
    uint8_t rx_state;        /* SC_RX_* */
    uint8_t quiet;           /* 1: framing errors are counted, not answered */
    uint16_t rx_len;         /* bytes in rx_buf (encoded, or decoded after a frame) */
    uint32_t rx_last_ms;     /* time of the last byte received */
    sc_write_fn write;
    sc_counters_t *counters; /* framing counters are counted here */
} sc_link_t;

/* What one received byte produced (sc_rx_byte's return value). */
#define SC_RX_NOTHING 0   /* consumed (or a framing error already answered) */
#define SC_RX_TEXT_CMD 1  /* a text command byte (SC_TEXT_*): the caller acts */
#define SC_RX_RAW_FRAME 2 /* a frame ended: *raw_len decoded bytes at rx_buf */

void sc_link_init(sc_link_t *l, sc_write_fn write, sc_counters_t *counters);
/* Feeds one received byte (now_ms = hal_millis()). On SC_RX_RAW_FRAME the
 * decoded raw frame (sync cmd seq payload crc) is in l->rx_buf, *raw_len bytes,
 * valid until the next call; pass it to sc_frame_check. */
int sc_rx_byte(sc_link_t *l, uint8_t b, uint32_t now_ms, size_t *raw_len);
/* Applies the inter-byte timeout without a byte (called from app_poll). */
void sc_rx_tick(sc_link_t *l, uint32_t now_ms);
/* Checks a raw frame's length, CRC and sync byte: 1 if good (counted in
 * frames_ok), else counts the error, sends its error reply (unless quiet) and
 * returns 0. */
int sc_frame_check(sc_link_t *l, const uint8_t *raw, size_t len);
/* Sends 0x00 | COBS(0x00 cmd seq payload crc) | 0x00 through l->write. */
void sc_send_frame(sc_link_t *l, uint8_t cmd, uint8_t seq, const uint8_t *payload, size_t len);
void sc_send_error(sc_link_t *l, uint8_t seq, uint8_t code, uint8_t bad_cmd);

#ifdef __cplusplus
}
#endif

#endif /* SMARTCUP_FRAME_H */

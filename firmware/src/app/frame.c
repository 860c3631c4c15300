/*
 * Binary frame receiver (byte-by-byte state machine, docs/protocol.md
 * "Receiver") and sender (streaming COBS encoder: no second buffer).
 */
#include <string.h>

#include "app_internal.h"
#include "cobs.h"
#include "crc16.h"
#include "hal.h"

#define RX_TEXT 0u
#define RX_FRAME 1u
#define RX_DISCARD 2u
/* Bytes the receive buffer accepts beyond its size: 0, except in the test mutant
 * SC_TEST_RX_OVERRUN (an off-by-one that writes one byte past rx_buf). */
#ifdef SC_TEST_RX_OVERRUN
#define SC_TEST_RX_SLACK 1u
#else
#define SC_TEST_RX_SLACK 0u
#endif

sc_counters_t sc_counters;

static uint8_t rx_buf[SC_MAX_ENCODED];
static uint16_t rx_len;
static uint8_t rx_state;
static uint32_t rx_last_ms;

void sc_rx_reset(void)
{
    rx_len = 0;
    rx_state = RX_TEXT;
    rx_last_ms = 0;
}

void sc_rx_tick(uint32_t now_ms)
{
    if (rx_state != RX_TEXT && (uint32_t)(now_ms - rx_last_ms) > SC_RX_TIMEOUT_MS) {
        sc_counters.rx_timeouts++;
        rx_state = RX_TEXT;
        rx_len = 0;
    }
}

static void frame_end(void)
{
    long n = sc_cobs_decode_inplace(rx_buf, rx_len);
    if (n < 0) {
        sc_counters.framing_errors++;
        sc_send_error(0, SC_ERR_BAD_COBS, 0);
        return;
    }
    sc_dispatch(rx_buf, (size_t)n);
}

void sc_rx_byte(uint8_t b, uint32_t now_ms)
{
    sc_rx_tick(now_ms);
    rx_last_ms = now_ms;
    switch (rx_state) {
    case RX_TEXT:
        if (b == 0x00u) {
            /* delimiter */
        } else if (b == 0x01u) {
            rx_buf[0] = b;
            rx_len = 1;
            rx_state = RX_FRAME;
        } else if (b == 's' || b == 'i' || b == 't') {
            app_text_command(b);
        } else if (b == '\r' || b == '\n' || b == ' ') {
            /* ignored */
        } else {
            sc_counters.garbage++;
        }
        break;
    case RX_FRAME:
        if (b == 0x00u) {
            rx_state = RX_TEXT;
            frame_end();
            rx_len = 0;
        } else if (rx_len >= SC_MAX_ENCODED + SC_TEST_RX_SLACK) {
            sc_counters.oversize++;
            rx_state = RX_DISCARD;
            rx_len = 0;
        } else {
            rx_buf[rx_len++] = b;
        }
        break;
    default: /* RX_DISCARD */
        if (b == 0x00u) {
            rx_state = RX_TEXT;
            sc_send_error(0, SC_ERR_OVERSIZE, 0);
        }
        break;
    }
}

/* ---- sender ------------------------------------------------------------- */

/* The raw frame as a virtual byte sequence: hdr[3] | payload | crc[2]. */
typedef struct {
    uint8_t hdr[3];
    const uint8_t *payload;
    size_t len;
    uint8_t crc[2];
} vframe_t;

static uint8_t vbyte(const vframe_t *f, size_t k)
{
    if (k < 3u) {
        return f->hdr[k];
    }
    k -= 3u;
    if (k < f->len) {
        return f->payload[k];
    }
    return f->crc[k - f->len];
}

static uint8_t tx_stage[16];
static uint8_t tx_n;

static void tx_put(uint8_t b)
{
    tx_stage[tx_n++] = b;
    if (tx_n == sizeof tx_stage) {
        hal_uart_write(tx_stage, tx_n);
        tx_n = 0;
    }
}

static void tx_flush(void)
{
    if (tx_n) {
        hal_uart_write(tx_stage, tx_n);
        tx_n = 0;
    }
}

void sc_send_frame(uint8_t cmd, uint8_t seq, const uint8_t *payload, size_t len)
{
    vframe_t f;
    size_t n, k = 0;
    uint16_t crc;
    if (len > SC_MAX_PAYLOAD) {
        return; /* never happens: every reply is bounded */
    }
    f.hdr[0] = 0x00u;
    f.hdr[1] = cmd;
    f.hdr[2] = seq;
    f.payload = payload;
    f.len = len;
    crc = sc_crc16_update(SC_CRC16_INIT, f.hdr, 3);
    crc = sc_crc16_update(crc, payload, len);
    f.crc[0] = (uint8_t)crc;
    f.crc[1] = (uint8_t)(crc >> 8);
    n = len + SC_RAW_OVERHEAD;

    tx_n = 0;
    tx_put(0x00u);
    for (;;) {
        size_t j = k, m;
        uint8_t code;
        while (j < n && vbyte(&f, j) != 0u && j - k < 254u) {
            j++;
        }
        code = (uint8_t)(j - k + 1u);
        tx_put(code);
        for (m = k; m < j; m++) {
            tx_put(vbyte(&f, m));
        }
        if (j == n && code != 0xFFu) {
            break;
        }
        k = (j < n && vbyte(&f, j) == 0u) ? j + 1u : j;
    }
    tx_put(0x00u);
    tx_flush();
}

void sc_send_error(uint8_t seq, uint8_t code, uint8_t bad_cmd)
{
    uint8_t p[2];
    p[0] = code;
    p[1] = bad_cmd;
    sc_send_frame(SC_CMD_ERROR, seq, p, 2);
}

/*
 * Frame layer: the byte-by-byte receiver (docs/protocol.md "Receiver"), the
 * raw-frame checks, and the sender (streaming COBS encoder: no second buffer).
 */
#include "frame.h"

#include "cobs.h"
#include "crc16.h"
#include "sc_bytes.h"

/* Bytes the receive buffer accepts beyond its size: 0, except in the test mutant
 * SC_TEST_RX_OVERRUN (an off-by-one that writes one byte past rx_buf). */
#ifdef SC_TEST_RX_OVERRUN
#define SC_TEST_RX_SLACK 1u
#else
#define SC_TEST_RX_SLACK 0u
#endif

void sc_link_init(sc_link_t *l, sc_write_fn write, sc_counters_t *counters)
{
    l->write = write;
    l->counters = counters;
    l->rx_len = 0;
    l->rx_state = SC_RX_TEXT;
    l->rx_last_ms = 0;
    l->quiet = 0;
}

/* The reply to a frame that failed the framing checks (seq 0): not sent while
 * quiet (the text stream is on: its lines must stay whole). */
static void framing_error(sc_link_t *l, uint8_t code)
{
    if (!l->quiet) {
        sc_send_error(l, 0, code, 0);
    }
}

void sc_rx_tick(sc_link_t *l, uint32_t now_ms)
{
    if (l->rx_state != SC_RX_TEXT && (uint32_t)(now_ms - l->rx_last_ms) > SC_RX_TIMEOUT_MS) {
        l->counters->rx_timeouts++;
        l->rx_state = SC_RX_TEXT;
        l->rx_len = 0;
    }
}

int sc_rx_byte(sc_link_t *l, uint8_t b, uint32_t now_ms, size_t *raw_len)
{
    sc_rx_tick(l, now_ms);
    l->rx_last_ms = now_ms;
    switch (l->rx_state) {
    case SC_RX_TEXT:
        if (b == 0x00u) {
            /* delimiter */
        } else if (b == 0x01u) {
            l->rx_buf[0] = b;
            l->rx_len = 1;
            l->rx_state = SC_RX_FRAME;
        } else if (b == SC_TEXT_START || b == SC_TEXT_IDLE || b == SC_TEXT_TARE ||
                   b == SC_TEXT_STATUS || b == SC_TEXT_EXTENDED) {
            return SC_RX_TEXT_CMD;
        } else if (b == '\r' || b == '\n' || b == ' ') {
            /* ignored */
        } else {
            l->counters->garbage++;
        }
        break;
    case SC_RX_FRAME:
        if (b == 0x00u) {
            long n = sc_cobs_decode_inplace(l->rx_buf, l->rx_len);
            l->rx_state = SC_RX_TEXT;
            l->rx_len = 0;
            if (n < 0) {
                l->counters->framing_errors++;
                framing_error(l, SC_ERR_BAD_COBS);
                break;
            }
            *raw_len = (size_t)n;
            return SC_RX_RAW_FRAME;
        } else if (l->rx_len >= SC_MAX_ENCODED + SC_TEST_RX_SLACK) {
            l->counters->oversize++;
            l->rx_state = SC_RX_DISCARD;
            l->rx_len = 0;
        } else {
            l->rx_buf[l->rx_len++] = b;
        }
        break;
    default: /* SC_RX_DISCARD */
        if (b == 0x00u) {
            l->rx_state = SC_RX_TEXT;
            framing_error(l, SC_ERR_OVERSIZE);
        }
        break;
    }
    return SC_RX_NOTHING;
}

int sc_frame_check(sc_link_t *l, const uint8_t *raw, size_t len)
{
    uint16_t crc;
    if (len < SC_RAW_OVERHEAD) {
        l->counters->framing_errors++;
        framing_error(l, SC_ERR_TOO_SHORT);
        return 0;
    }
    if (len > SC_MAX_RAW) {
        l->counters->oversize++;
        framing_error(l, SC_ERR_OVERSIZE);
        return 0;
    }
    crc = sc_crc16_update(SC_CRC16_INIT, raw, len - 2u);
    if (crc != sc_get_u16(&raw[len - 2u])) {
        l->counters->crc_errors++;
        framing_error(l, SC_ERR_BAD_CRC);
        return 0;
    }
    if (raw[0] != 0x00u) {
        l->counters->framing_errors++;
        framing_error(l, SC_ERR_BAD_SYNC);
        return 0;
    }
    l->counters->frames_ok++;
    return 1;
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

/* Output staged in 16-byte writes. */
typedef struct {
    sc_write_fn write;
    uint8_t n;
    uint8_t buf[16];
} tx_stage_t;

static void tx_put(tx_stage_t *t, uint8_t b)
{
    t->buf[t->n++] = b;
    if (t->n == sizeof t->buf) {
        t->write(t->buf, t->n);
        t->n = 0;
    }
}

static void tx_flush(tx_stage_t *t)
{
    if (t->n) {
        t->write(t->buf, t->n);
        t->n = 0;
    }
}

void sc_send_frame(sc_link_t *l, uint8_t cmd, uint8_t seq, const uint8_t *payload, size_t len)
{
    vframe_t f;
    tx_stage_t t;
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

    t.write = l->write;
    t.n = 0;
    tx_put(&t, 0x00u);
    for (;;) {
        size_t j = k, m;
        uint8_t code;
        while (j < n && vbyte(&f, j) != 0u && j - k < 254u) {
            j++;
        }
        code = (uint8_t)(j - k + 1u);
        tx_put(&t, code);
        for (m = k; m < j; m++) {
            tx_put(&t, vbyte(&f, m));
        }
        if (j == n && code != 0xFFu) {
            break;
        }
        k = (j < n && vbyte(&f, j) == 0u) ? j + 1u : j;
    }
    tx_put(&t, 0x00u);
    tx_flush(&t);
}

void sc_send_error(sc_link_t *l, uint8_t seq, uint8_t code, uint8_t bad_cmd)
{
    uint8_t p[SC_ERROR_LEN];
    p[SC_ERROR_OFF_CODE] = code;
    p[SC_ERROR_OFF_CMD] = bad_cmd;
    sc_send_frame(l, SC_CMD_ERROR, seq, p, SC_ERROR_LEN);
}

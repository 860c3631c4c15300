/* Test implementation of hal.h: fake clock, queued UART, simulated bus. */
#include "test_hal.h"

#include <string.h>

#include "app.h"
#include "cobs.h"
#include "crc16.h"
#include "hal.h"
#include "sc_chambers.h"
#include "sim_bus.h"

int t_failures, t_checks, t_led;
uint32_t t_now;

static uint8_t in_q[1u << 16];
static size_t in_head, in_tail;
static uint8_t out_b[1u << 20];
static size_t out_n;
static uint32_t rng = 12345u;

uint32_t t_rand(void)
{
    rng = rng * 1103515245u + 12345u;
    return (rng >> 8) & 0xFFFFFFu;
}

void t_srand(uint32_t s)
{
    rng = s;
}

void t_reset(void)
{
    sim_bus_reset();
    t_now = 0;
    in_head = in_tail = 0;
    out_n = 0;
    app_init();
}

void t_feed(const uint8_t *data, size_t len)
{
    size_t i;
    for (i = 0; i < len; i++) {
        CHECK(in_tail - in_head < sizeof in_q);
        in_q[in_tail++ % sizeof in_q] = data[i];
    }
}

void t_feed_str(const char *s)
{
    t_feed((const uint8_t *)s, strlen(s));
}

size_t t_out_len(void)
{
    return out_n;
}

const uint8_t *t_out(void)
{
    return out_b;
}

void t_out_clear(void)
{
    out_n = 0;
}

void t_run_ms(uint32_t n)
{
    uint32_t i;
    for (i = 0; i < n; i++) {
        app_poll();
        t_now++;
    }
}

size_t t_frame(uint8_t cmd, uint8_t seq, const uint8_t *payload, size_t len, uint8_t *out)
{
    uint8_t raw[300];
    uint16_t crc;
    size_t n;
    raw[0] = 0;
    raw[1] = cmd;
    raw[2] = seq;
    if (len) {
        memcpy(&raw[3], payload, len);
    }
    crc = sc_crc16_update(SC_CRC16_INIT, raw, 3 + len);
    raw[3 + len] = (uint8_t)crc;
    raw[4 + len] = (uint8_t)(crc >> 8);
    out[0] = 0;
    n = sc_cobs_encode(raw, len + 5, out + 1, 300);
    out[n + 1] = 0;
    return n + 2;
}

void t_send(uint8_t cmd, uint8_t seq, const uint8_t *payload, size_t len)
{
    uint8_t w[320];
    t_feed(w, t_frame(cmd, seq, payload, len, w));
}

size_t t_parse(t_frame_t *frames, size_t max, size_t *bad, char *text, size_t cap)
{
    size_t i = 0, good = 0, tl = 0;
    if (bad) {
        *bad = 0;
    }
    if (text && cap) {
        text[0] = 0;
    }
    while (i < out_n) {
        size_t j = i;
        while (j < out_n && out_b[j] != 0) {
            j++;
        }
        if (j > i && out_b[i] == 0x01) {
            uint8_t buf[300];
            long n;
            if (j - i > sizeof buf) {
                if (bad) {
                    (*bad)++;
                }
            } else {
                memcpy(buf, &out_b[i], j - i);
                n = sc_cobs_decode_inplace(buf, j - i);
                if (n < 5 || buf[0] != 0 ||
                    sc_crc16_update(SC_CRC16_INIT, buf, (size_t)n - 2) !=
                        (uint16_t)(buf[n - 2] | (buf[n - 1] << 8))) {
                    if (bad) {
                        (*bad)++;
                    }
                } else {
                    if (good < max) {
                        frames[good].cmd = buf[1];
                        frames[good].seq = buf[2];
                        frames[good].len = (size_t)n - 5;
                        memcpy(frames[good].payload, &buf[3], (size_t)n - 5);
                    }
                    good++;
                }
            }
        } else if (j > i && text) {
            size_t k;
            for (k = i; k < j && tl + 1 < cap; k++) {
                text[tl++] = (char)out_b[k];
            }
            text[tl] = 0;
        }
        i = j + 1;
    }
    return good;
}

int t_last_frame(t_frame_t *f)
{
    static t_frame_t all[512];
    size_t n = t_parse(all, 512, NULL, NULL, 0);
    if (n == 0 || n > 512) {
        return 0;
    }
    *f = all[n - 1];
    return 1;
}

/* ---- hal.h ---------------------------------------------------------------- */

int hal_uart_read(uint8_t *byte)
{
    if (in_head == in_tail) {
        return 0;
    }
    *byte = in_q[in_head++ % sizeof in_q];
    return 1;
}

void hal_uart_write(const uint8_t *data, size_t len)
{
    size_t i;
    for (i = 0; i < len && out_n < sizeof out_b; i++) {
        out_b[out_n++] = data[i];
    }
}

uint32_t hal_millis(void)
{
    return t_now;
}

void hal_led(int on)
{
    t_led = on;
}

void hal_idle(void)
{
}

const char *hal_board_name(void)
{
    return "test";
}

uint32_t hal_stack_unused(void)
{
    return 1234u;
}

void t_sample(t_frame_t *f, uint8_t seq)
{
    t_out_clear();
    t_send(SC_CMD_SAMPLE, seq, NULL, 0);
    t_run_ms(15);
    CHECK(t_last_frame(f));
    CHECK(f->cmd == (SC_CMD_SAMPLE | SC_REPLY_FLAG) && f->seq == seq && f->len == SC_RECORD_LEN);
}

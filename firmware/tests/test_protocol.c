/* Receiver state machine and dispatcher: every malformed input gets an error
 * reply or is skipped, and the next valid frame is answered. */
#include <string.h>

#include "app.h"
#include "app_state.h"
#include "dispatch.h"
#include "sc_bytes.h"
#include "crc16.h"
#include "smartcup.h"
#include "test_hal.h"

static int last_is(uint8_t cmd, uint8_t seq)
{
    t_frame_t f;
    return t_last_frame(&f) && f.cmd == cmd && f.seq == seq;
}

static int last_error(uint8_t seq, uint8_t code, uint8_t bad)
{
    t_frame_t f;
    return t_last_frame(&f) && f.cmd == SC_CMD_ERROR && f.seq == seq && f.len == 2 &&
           f.payload[0] == code && f.payload[1] == bad;
}

static void ping_ok(uint8_t seq)
{
    static const uint8_t pl[] = {0xDE, 0xAD, 0x00, 0xBE};
    t_frame_t f;
    t_out_clear();
    t_send(SC_CMD_PING, seq, pl, 4);
    t_run_ms(2);
    CHECK(t_last_frame(&f));
    CHECK(f.cmd == (SC_CMD_PING | SC_REPLY_FLAG) && f.seq == seq && f.len == 4 &&
          memcmp(f.payload, pl, 4) == 0);
}

static void expect_err(uint8_t cmd, const uint8_t *p, size_t len, uint8_t code)
{
    t_out_clear();
    t_send(cmd, 77, p, len);
    t_run_ms(5); /* app_poll reads at most 64 bytes per call */
    CHECK(last_error(77, code, cmd));
    if (!last_error(77, code, cmd)) {
        fprintf(stderr, "  (command 0x%02x, %u bytes, expected error %u)\n", cmd, (unsigned)len,
                code);
    }
}

void test_protocol(void)
{
    uint8_t w[400], big[300];
    size_t n, i;
    t_frame_t f;
    size_t bad;

    t_reset();
    ping_ok(1);

    /* INFO */
    t_out_clear();
    t_send(SC_CMD_INFO, 9, NULL, 0);
    t_run_ms(1);
    CHECK(t_last_frame(&f));
    CHECK_EQ(f.cmd, SC_CMD_INFO | SC_REPLY_FLAG);
    CHECK_EQ(f.len, SC_INFO_LEN);
    CHECK_EQ(f.payload[0], SC_PROTO_VERSION);
    CHECK(memcmp(&f.payload[8], "test\0", 5) == 0);
    CHECK_EQ(f.payload[SC_INFO_OFF_DIMS], SC_N_CH);
    CHECK_EQ(sc_get_u16(&f.payload[SC_INFO_OFF_MAX_PAYLOAD]), SC_MAX_PAYLOAD);
    CHECK_EQ(sc_get_u32(&f.payload[SC_INFO_OFF_DEADBAND_CPA]), SC_DEADBAND_DEFAULT_CPA);
    CHECK_EQ(sc_get_u32(&f.payload[SC_INFO_OFF_CONTACT_CPA]), SC_DEFAULT_CONTACT_CPA);
    CHECK_EQ(sc_get_u32(&f.payload[SC_INFO_OFF_SEAL_CPA]), SC_DEFAULT_SEAL_CPA);
    CHECK_EQ(sc_get_u32(&f.payload[SC_INFO_OFF_STACK_UNUSED]), 1234);
    CHECK_EQ(f.payload[SC_INFO_OFF_FLAGS] & 0x08, 0x08);
    /* frames ok: ping + info */
    CHECK_EQ(sc_get_u32(&f.payload[SC_INFO_OFF_COUNTERS]), 2);

    /* garbage in TEXT state: counted, ignored */
    t_feed_str("hallo world\x7f\xfe");
    ping_ok(2);
    CHECK_EQ(app_state()->counters.garbage, 12); /* 'h','a','l','l','o','w','o','r','l','d',7f,fe */

    /* bad CRC */
    n = t_frame(SC_CMD_PING, 3, NULL, 0, w);
    w[3] ^= 0x02; /* cmd byte (0x01 -> 0x03) inside the COBS block */
    t_out_clear();
    t_feed(w, n);
    t_run_ms(1);
    CHECK(last_error(0, SC_ERR_BAD_CRC, 0));
    CHECK_EQ(app_state()->counters.crc_errors, 1);
    ping_ok(4);

    /* bad COBS: code byte pointing past the end */
    {
        static const uint8_t b[] = {0x00, 0x01, 0x09, 0x02, 0x00};
        t_out_clear();
        t_feed(b, sizeof b);
        t_run_ms(1);
        CHECK(last_error(0, SC_ERR_BAD_COBS, 0));
    }
    ping_ok(5);

    /* too short: 0x01 0x00 (empty raw) and 01 02 03 (raw 00 03) */
    {
        static const uint8_t b[] = {0x00, 0x01, 0x00, 0x01, 0x02, 0x03, 0x00};
        t_out_clear();
        t_feed(b, sizeof b);
        t_run_ms(1);
        CHECK_EQ(t_parse(NULL, 0, &bad, NULL, 0), 2);
        CHECK(last_error(0, SC_ERR_TOO_SHORT, 0));
    }
    ping_ok(6);

    /* truncated frame followed by the next frame's leading 0x00 */
    n = t_frame(SC_CMD_PING, 7, (const uint8_t *)"abcdef", 6, w);
    t_out_clear();
    t_feed(w, n - 4); /* cut in the middle */
    ping_ok(8);
    CHECK(app_state()->counters.crc_errors + app_state()->counters.framing_errors >= 2);

    /* oversize: 300 non-zero bytes in a frame */
    memset(big, 0x55, sizeof big);
    big[0] = 0x01;
    t_out_clear();
    t_feed(big, sizeof big);
    t_feed((const uint8_t *)"\0", 1);
    t_run_ms(5);
    CHECK(last_error(0, SC_ERR_OVERSIZE, 0));
    CHECK_EQ(app_state()->counters.oversize, 1);
    ping_ok(9);

    /* a frame of exactly the maximum payload is accepted */
    memset(big, 0xA5, SC_MAX_PAYLOAD);
    t_out_clear();
    t_send(SC_CMD_PING, 10, big, SC_MAX_PAYLOAD);
    t_run_ms(10);
    CHECK(t_last_frame(&f) && f.seq == 10 && f.len == SC_MAX_PAYLOAD);

    /* inter-byte timeout: half a frame, 150 ms silence, then a text command */
    n = t_frame(SC_CMD_PING, 11, NULL, 0, w);
    t_out_clear();
    t_feed(w, 3);
    t_run_ms(150);
    CHECK_EQ(app_state()->counters.rx_timeouts, 1);
    t_feed_str("s");
    t_run_ms(1);
    CHECK_EQ(app_state()->text_stream, 1);
    t_feed_str("i");
    t_run_ms(30);
    CHECK_EQ(app_state()->text_stream, 0);
    ping_ok(12);

    /* unknown commands (incl. reply codes and 0x20/0x7F/0xA0) */
    {
        static const uint8_t cmds[] = {0x00, 0x11, 0x20, 0x7F, 0x81, 0xA0, 0xFF};
        for (i = 0; i < sizeof cmds; i++) {
            expect_err(cmds[i], NULL, 0, SC_ERR_UNKNOWN_CMD);
        }
    }
    /* bad lengths */
    {
        uint8_t p[256];
        /* one frame each: the command, p[0] (the rest of p zero), the length, the error */
        static const struct {
            uint8_t cmd, p0;
            uint16_t len;
            uint8_t code;
        } cases[] = {
            {SC_CMD_INFO, 0, 1, SC_ERR_BAD_LENGTH},
            {SC_CMD_TARE, 0, 2, SC_ERR_BAD_LENGTH},
            {SC_CMD_TARE, 0, SC_TARE_VALUES_LEN - 1u, SC_ERR_BAD_LENGTH},
            {SC_CMD_PREDICT, 0, 0, SC_ERR_BAD_LENGTH},
            {SC_CMD_PREDICT, 1, SC_PREDICT_VECTOR_LEN, SC_ERR_BAD_LENGTH},
            {SC_CMD_PREDICT, 1, SC_PREDICT_VECTOR_LEN + 2u, SC_ERR_BAD_LENGTH},
            {SC_CMD_PREDICT, 0, 1, SC_ERR_BAD_VALUE},
            {SC_CMD_PREDICT, SC_PREDICT_MAX + 1u, 1u + SC_PREDICT_VECTOR_LEN * SC_PREDICT_MAX,
             SC_ERR_BAD_VALUE},
            {SC_CMD_SAMPLE, 0, 1, SC_ERR_BAD_LENGTH},
            {SC_CMD_SET_SIM_PRESSURE, 0, SC_SET_SIM_PRESSURE_LEN - 4u, SC_ERR_BAD_LENGTH},
            {SC_CMD_SET_FAULT, 0, 1, SC_ERR_BAD_LENGTH},
            {SC_CMD_SELFTEST, 0, 1, SC_ERR_BAD_LENGTH},
            {SC_CMD_STREAM_START, 0, 2, SC_ERR_BAD_LENGTH},
            {SC_CMD_STREAM_START, 0, 1, SC_ERR_BAD_VALUE},
            {SC_CMD_STREAM_STOP, 0, 1, SC_ERR_BAD_LENGTH},
            {SC_CMD_TRACE, 0, SC_TRACE_REQUEST_LEN - 2u, SC_ERR_BAD_LENGTH},
            {SC_CMD_SET_DEADBAND, 0, 3, SC_ERR_BAD_LENGTH},
            {SC_CMD_SET_RATE, 0, 1, SC_ERR_BAD_LENGTH},
            {SC_CMD_SET_RATE, 0, 3, SC_ERR_BAD_LENGTH},
            {SC_CMD_SET_MUX, 0, SC_N_CH, SC_ERR_BAD_LENGTH},
            {SC_CMD_SET_MUX, 0, SC_N_CH + 2u, SC_ERR_BAD_LENGTH},
            /* bad values */
            {SC_CMD_TARE, 33, 1, SC_ERR_BAD_VALUE},
            {SC_CMD_TARE, 0, 1, SC_ERR_BAD_VALUE},
        };
        memset(p, 0, sizeof p);
        for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
            p[0] = cases[i].p0;
            expect_err(cases[i].cmd, p, cases[i].len, cases[i].code);
        }
        sc_put_i32(p, -1);
        expect_err(SC_CMD_TARE, p, SC_TARE_VALUES_LEN, SC_ERR_BAD_VALUE);
        sc_put_i32(p, 0);
        /* above the sensor's full scale, in the last chamber */
        sc_put_i32(&p[4u * (SC_N_CH - 1u)], SC_TARE_MAX_CPA + 1);
        expect_err(SC_CMD_TARE, p, SC_TARE_VALUES_LEN, SC_ERR_BAD_VALUE);
        sc_put_i32(&p[4u * (SC_N_CH - 1u)], 0);
        p[0] = SC_N_CH + 1u; /* past the mux target */
        p[1] = 1;
        expect_err(SC_CMD_SET_FAULT, p, 2, SC_ERR_BAD_VALUE);
        p[0] = 0;
        p[1] = 7;
        expect_err(SC_CMD_SET_FAULT, p, 2, SC_ERR_BAD_VALUE);
        p[0] = SC_FAULT_TARGET_MUX;
        p[1] = SC_FAULT_BUSY_FOREVER;
        expect_err(SC_CMD_SET_FAULT, p, 2, SC_ERR_BAD_VALUE);
        p[0] = 0xFF;
        p[1] = 1;
        expect_err(SC_CMD_SET_FAULT, p, 2, SC_ERR_BAD_VALUE);
        sc_put_u32(p, SC_DEADBAND_MAX_CPA + 1u);
        expect_err(SC_CMD_SET_DEADBAND, p, 4, SC_ERR_BAD_VALUE);
        sc_put_u16(p, SC_SAMPLE_HZ_MAX + 1u);
        expect_err(SC_CMD_SET_RATE, p, 2, SC_ERR_BAD_VALUE);
        {
            /* mux: 4 or 8 ports; each chamber's port distinct and < ports. Each case:
             * the port count, then chamber c on port c except the last chamber's port. */
            static const uint8_t bad_mux[][2] = {
                {5, SC_N_CH - 1u}, {0, SC_N_CH - 1u}, {4, 4}, {8, 8}, {8, 0}, {4, SC_N_CH - 2u},
            };
            uint8_t m[1 + SC_N_CH];
            size_t k, c;
            for (k = 0; k < sizeof bad_mux / sizeof bad_mux[0]; k++) {
                m[0] = bad_mux[k][0];
                for (c = 0; c < SC_N_CH; c++) {
                    m[1 + c] = (uint8_t)c;
                }
                m[SC_N_CH] = bad_mux[k][1];
                expect_err(SC_CMD_SET_MUX, m, sizeof m, SC_ERR_BAD_VALUE);
            }
        }
        {
            /* an offset at the trace's length (g all zero) */
            static int32_t tr0[SC_MODEL_TRACE_LEN];
            static const int32_t g0[SC_N_CH];
            memset(p, 0, sizeof p);
            sc_put_u16(p, (uint16_t)sc_mlp_trace(g0, tr0, SC_MODEL_TRACE_LEN));
            expect_err(SC_CMD_TRACE, p, SC_TRACE_REQUEST_LEN, SC_ERR_BAD_VALUE);
        }
    }
    ping_ok(13);

    /* bad sync byte through the dispatcher's own entry point */
    {
        uint8_t raw[5] = {0x01, SC_CMD_PING, 5, 0, 0};
        uint16_t c = sc_crc16_update(SC_CRC16_INIT, raw, 3);
        raw[3] = (uint8_t)c;
        raw[4] = (uint8_t)(c >> 8);
        t_out_clear();
        sc_dispatch(app_state(), raw, 5);
        CHECK(last_error(0, SC_ERR_BAD_SYNC, 0));
        t_out_clear();
        sc_dispatch(app_state(), raw, 4);
        CHECK(last_error(0, SC_ERR_TOO_SHORT, 0));
        t_out_clear();
        sc_dispatch_cmd(app_state(), SC_CMD_PING, 3, big, 241);
        CHECK(last_error(3, SC_ERR_OVERSIZE, SC_CMD_PING));
    }

    /* PREDICT equals the core, the largest batch (14 vectors of 4 chambers) */
    {
        uint8_t p[1 + SC_PREDICT_VECTOR_LEN * SC_PREDICT_MAX];
        int32_t g[SC_PREDICT_MAX][SC_N_CH];
        size_t k, c;
        p[0] = SC_PREDICT_MAX;
        for (k = 0; k < SC_PREDICT_MAX; k++) {
            for (c = 0; c < SC_N_CH; c++) {
                g[k][c] = (int32_t)(t_rand() % 4000000u) - 3000000;
                if (k == 0) {
                    g[k][c] = 0;
                }
                if (k == 1) {
                    g[k][c] = (c & 1) ? INT32_MIN : INT32_MAX;
                }
                sc_put_i32(&p[1 + SC_PREDICT_VECTOR_LEN * k + 4 * c], g[k][c]);
            }
        }
        t_out_clear();
        t_send(SC_CMD_PREDICT, 20, p, sizeof p);
        t_run_ms(5);
        CHECK(t_last_frame(&f));
        CHECK(f.cmd == (SC_CMD_PREDICT | SC_REPLY_FLAG) &&
              f.len == 1u + SC_PREDICT_RESULT_LEN * SC_PREDICT_MAX && f.payload[0] == SC_PREDICT_MAX);
        for (k = 0; k < SC_PREDICT_MAX; k++) {
            CHECK_EQ(sc_get_u16(&f.payload[1 + 4 * k]), sc_eq1_predict(g[k], SC_DEADBAND_DEFAULT_CPA));
            CHECK_EQ(sc_get_u16(&f.payload[3 + 4 * k]), sc_mlp_predict(g[k]));
        }
        CHECK_EQ(sc_get_u16(&f.payload[1]), SC_NO_ANGLE); /* all zero: inside dead-band */
    }

    /* SET_DEADBAND then PREDICT of zeros gives atan2(0,0) = 0 */
    {
        uint8_t p[1 + SC_PREDICT_VECTOR_LEN];
        memset(p, 0, sizeof p);
        t_out_clear();
        t_send(SC_CMD_SET_DEADBAND, 21, p, 4);
        t_run_ms(1);
        CHECK(last_is(SC_CMD_SET_DEADBAND | SC_REPLY_FLAG, 21));
        p[0] = 1;
        t_out_clear();
        t_send(SC_CMD_PREDICT, 22, p, sizeof p);
        t_run_ms(1);
        CHECK(t_last_frame(&f) && f.len == 5 && sc_get_u16(&f.payload[1]) == 0);
    }

    /* SELFTEST and TRACE */
    t_out_clear();
    t_send(SC_CMD_SELFTEST, 23, NULL, 0);
    t_run_ms(1);
    CHECK(t_last_frame(&f) && f.cmd == (SC_CMD_SELFTEST | SC_REPLY_FLAG) && f.len == 5);
    CHECK(sc_get_u16(f.payload) > 0 && sc_get_u16(f.payload) == sc_get_u16(&f.payload[2]));
    CHECK_EQ(f.payload[4], 0xFF);
    {
        uint8_t p[SC_TRACE_REQUEST_LEN];
        int32_t g[SC_N_CH];
        int32_t tr[SC_MODEL_TRACE_LEN];
        size_t total, off = 0;
        static const int32_t g4[4] = {-100000, -2000, 0, -50000};
        for (i = 0; i < SC_N_CH; i++) {
            g[i] = g4[i % 4u] - (int32_t)(i / 4u) * 7000;
        }
        total = sc_mlp_trace(g, tr, SC_MODEL_TRACE_LEN);
        CHECK_EQ(total, SC_MODEL_TRACE_LEN);
        memset(p, 0, sizeof p);
        for (i = 0; i < SC_N_CH; i++) {
            sc_put_i32(&p[2 + 4 * i], g[i]);
        }
        while (off < total) {
            sc_put_u16(p, (uint16_t)off);
            t_out_clear();
            t_send(SC_CMD_TRACE, 24, p, sizeof p);
            t_run_ms(1);
            CHECK(t_last_frame(&f) && f.cmd == (SC_CMD_TRACE | SC_REPLY_FLAG));
            CHECK_EQ(sc_get_u16(f.payload), total);
            CHECK_EQ(sc_get_u16(&f.payload[2]), off);
            CHECK(f.payload[4] > 0 && f.len == 5u + 4u * f.payload[4]);
            for (i = 0; i < f.payload[4]; i++) {
                CHECK_EQ(sc_get_i32(&f.payload[5 + 4 * i]), tr[off + i]);
            }
            if (f.payload[4] == 0) {
                break;
            }
            off += f.payload[4];
        }
    }

    /* random noise (with frame starts and delimiters mixed in), then valid frames */
    t_reset();
    t_srand(99u);
    for (i = 0; i < 200000u; i++) {
        uint8_t b = (uint8_t)t_rand();
        uint32_t r = t_rand() % 16u;
        if (r == 0u) {
            b = 0;
        } else if (r == 1u) {
            b = 1;
        } else if (b == 's' || b == 't') {
            b = 'i'; /* keep the text stream off so the output stays small */
        }
        t_feed(&b, 1);
        if ((i & 63u) == 63u) {
            t_run_ms(1); /* one app_poll drains up to 64 bytes */
        }
    }
    t_run_ms(200);
    ping_ok(30);
    ping_ok(31);
    CHECK(t_parse(NULL, 0, &bad, NULL, 0) == 1 && bad == 0);
}

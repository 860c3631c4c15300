/* The application: text stream lines, tare, deferred SAMPLE, binary stream,
 * faults in the text and binary output, LED. */
#include <stdlib.h>
#include <string.h>

#include "app.h"
#include "app.h"
#include "app_state.h"
#include "dispatch.h"
#include "sc_bytes.h"
#include "mprls.h"
#include "sensors.h"
#include "sim_bus.h"
#include "smartcup.h"
#include "test_hal.h"

static char text[1u << 16];

/* First data line (not starting with '#') of the text output, or NULL. */
static const char *first_data_line(char *buf, size_t cap)
{
    char *s;
    t_parse(NULL, 0, NULL, text, sizeof text);
    s = text;
    while (*s) {
        char *e = strstr(s, "\r\n");
        if (!e) {
            return NULL;
        }
        if (*s != '#') {
            size_t n = (size_t)(e - s) + 2u;
            if (n >= cap) {
                return NULL;
            }
            memcpy(buf, s, n);
            buf[n] = 0;
            return buf;
        }
        s = e + 2;
    }
    return NULL;
}

/* The mux the firmware assumes after reset: a PCA9546A if N <= 4 and every port of the
 * channel map is below 4, else a PCA9548A. */
static uint8_t default_mux_ports(void)
{
    size_t i;
    if (SC_N_CH > 4u) {
        return SC_MUX_PORTS_PCA9548A;
    }
    for (i = 0; i < SC_N_CH; i++) {
        if (sc_channel_map[i] >= 4u) {
            return SC_MUX_PORTS_PCA9548A;
        }
    }
    return SC_MUX_PORTS_PCA9546A;
}

/* Appends " v" (or "v" at the start) to the string s of capacity cap. */
static void add_field(char *s, size_t cap, const char *v)
{
    size_t n = strlen(s);
    snprintf(s + n, cap - n, "%s%s", n ? " " : "", v);
}

/* The line l (NULL: none found) is exactly want; on a difference both are printed. */
static void check_line(const char *l, const char *want)
{
    CHECK(l && strcmp(l, want) == 0);
    if (l && strcmp(l, want) != 0) {
        fprintf(stderr, "got %s want %s", l, want);
    }
}

void test_app(void)
{
    char line[128];
    const char *l;
    t_frame_t f, fr[64];
    size_t n, i;
    uint8_t p[4u * SC_N_CH];
    char want[256], v[32];

    /* banner: human-readable lines starting with '#' */
    t_reset();
    t_parse(NULL, 0, NULL, text, sizeof text);
    CHECK(strncmp(text, "# smartcup firmware " SC_FW_VERSION_STRING " board test protocol 3\r\n",
                  strlen("# smartcup firmware " SC_FW_VERSION_STRING " board test protocol 3\r\n")) == 0);
    CHECK(strstr(text, "\r\n# model ") != NULL);

    /* IDLE: the automatic tare's window of 8 cycles at the chips' atmosphere,
     * then no sensor traffic; the LED blinks */
    t_run_ms(1200);
    CHECK_EQ(sim_bus_stats()->conversions, SC_N_CH * SC_AUTO_TARE_SAMPLES);
    CHECK_EQ(app_state()->tared, 1);
    CHECK_EQ(app_state()->auto_tared, 1);
    CHECK_EQ(app_state()->tare[0], (int32_t)mprls_counts_to_cpa(sim_counts_from_cpa(10132500u)));
    t_run_ms(1);
    {
        int before = t_led;
        t_run_ms(500);
        CHECK(t_led != before);
    }

    /* text stream: exact lines, untared (chambers 23 kPa apart: the automatic
     * tare refuses every window). Chamber 2 reads q2 cPa with q2 % 10 == 5: its
     * tenth of a Pa rounds half up; chambers 3.. read the full scale. */
    t_reset();
    {
        uint32_t x = 9000001u, q2;
        char exp[128];
        for (;; x++) {
            q2 = mprls_counts_to_cpa(sim_counts_from_cpa(x));
            if (q2 % 10u == 5u && q2 % 100u != 95u) {
                break;
            }
        }
        sim_bus_set_pressure(0, 10132500u);
        sim_bus_set_pressure(1, 10032500u);
        sim_bus_set_pressure(2, x);
        for (i = 3; i < SC_N_CH; i++) {
            sim_bus_set_pressure((uint8_t)i, 17236893u);
        }
        t_out_clear();
        t_feed_str("s");
        t_run_ms(7);
        CHECK_EQ(t_led, 1);
        l = first_data_line(line, sizeof line);
        CHECK(l != NULL);
        sprintf(exp, "101325.0 100325.0 %lu.%lu", (unsigned long)(q2 / 100u),
                (unsigned long)(q2 % 100u / 10u + 1u));
        for (i = 3; i < SC_N_CH; i++) {
            add_field(exp, sizeof exp, "172368.9");
        }
        strcat(exp, "\r\n");
        check_line(l, exp);
        /* 'e': the extended line, two decimals (no rounding), angles, status, state */
        t_feed_str("e");
        t_run_ms(8);
        t_out_clear();
        t_run_ms(8);
        l = first_data_line(line, sizeof line);
        sprintf(exp, "101325.00 100325.00 %lu.%02lu", (unsigned long)(q2 / 100u),
                (unsigned long)(q2 % 100u));
        for (i = 3; i < SC_N_CH; i++) {
            add_field(exp, sizeof exp, "172368.93");
        }
        strcat(exp, " nan nan 4800 unknown 0\r\n");
        check_line(l, exp);
        t_feed_str("e");
        t_run_ms(8);
    }
    /* 144 Hz on the sample grid: 1 s of streaming gives 144 lines (one may straddle) */
    t_out_clear();
    t_run_ms(1000);
    t_parse(NULL, 0, NULL, text, sizeof text);
    {
        size_t lines = 0;
        const char *s = text;
        while ((s = strstr(s, "\r\n")) != NULL) {
            lines++;
            s += 2;
        }
        CHECK(lines >= 143u && lines <= 145u);
    }
    CHECK_EQ(app_state()->missed, 0);
    /* a broken frame while the text stream is on: counted, not answered */
    {
        static const uint8_t b[] = {0x00, 0x01, 0x09, 0x02, 0x00};
        uint32_t before = app_state()->counters.framing_errors;
        t_out_clear();
        t_feed(b, sizeof b);
        t_run_ms(20);
        CHECK_EQ(app_state()->counters.framing_errors, before + 1u);
        CHECK_EQ(t_parse(fr, 64, NULL, NULL, 0), 0);
    }
    /* '?': '#' lines only, the measured rate among them */
    t_out_clear();
    t_feed_str("?");
    t_run_ms(1);
    t_parse(NULL, 0, NULL, text, sizeof text);
    CHECK(strncmp(text, "# smartcup firmware ", 20) == 0);
    snprintf(want, sizeof want, "\r\n# sensors %u, target 144 Hz, missed deadlines 0, mux %s\r\n",
             (unsigned)SC_N_CH,
             default_mux_ports() == SC_MUX_PORTS_PCA9546A ? "PCA9546A" : "PCA9548A");
    CHECK(strstr(text, want) != NULL);
    snprintf(want, sizeof want, "\r\n# chamber 3 (mux port %u): ok, read errors 0\r\n",
             (unsigned)sc_channel_map[2]);
    CHECK(strstr(text, want) != NULL);
    {
        unsigned port;
        snprintf(want, sizeof want, "\r\n# mux ports with an MPRLS (0x18):");
        for (port = 0; port < 8u; port++) {
            for (i = 0; i < SC_N_CH; i++) {
                if (sc_channel_map[i] == port) {
                    snprintf(want + strlen(want), sizeof want - strlen(want), " %u", port);
                }
            }
        }
        strcat(want, "\r\n");
        CHECK(strstr(text, want) != NULL);
    }
    CHECK(strstr(text, "\r\n# streamed ") != NULL && strstr(text, " Hz\r\n# thresholds") != NULL);
    CHECK(strstr(text, "\r\n# tare none\r\n# line lab\r\n") != NULL);
    CHECK_EQ(app_state()->tared, 0);
    t_feed_str("i");
    t_run_ms(10);
    t_out_clear();
    t_run_ms(50);
    CHECK_EQ(t_out_len(), 0);

    /* text tare: '# tare ...' then angles computed */
    for (i = 0; i < SC_N_CH; i++) {
        sim_bus_set_pressure((uint8_t)i, 10132500u);
    }
    t_out_clear();
    t_feed_str("t");
    t_run_ms(80);
    t_parse(NULL, 0, NULL, text, sizeof text);
    strcpy(want, "# tare");
    for (i = 0; i < SC_N_CH; i++) {
        strcat(want, " 101325.00");
    }
    strcat(want, "\r\n");
    CHECK(strstr(text, want) != NULL);
    CHECK_EQ(app_state()->tared, 1);

    /* SAMPLE after SET_SIM_PRESSURE sees the new pressures; angles = core. The first
     * half of the chambers 800 Pa below the atmosphere, the others 10 Pa. */
    for (i = 0; i < SC_N_CH; i++) {
        sc_put_u32(&p[4 * i], 10132500u - (i < SC_N_CH / 2u ? 80000u : 1000u));
    }
    t_send(SC_CMD_SET_SIM_PRESSURE, 40, p, SC_SET_SIM_PRESSURE_LEN);
    t_sample(&f, 41);
    {
        int32_t g[SC_N_CH];
        for (i = 0; i < SC_N_CH; i++) {
            uint32_t pc = sc_get_u32(&f.payload[SC_RECORD_OFF_P_CPA + 4 * i]);
            CHECK_EQ(pc, mprls_counts_to_cpa(sim_counts_from_cpa(sc_get_u32(&p[4 * i]))));
            g[i] = sc_get_i32(&f.payload[SC_RECORD_OFF_GAUGE_CPA + 4 * i]);
            CHECK_EQ(g[i], (int32_t)pc - 10132500);
        }
        CHECK_EQ(f.payload[SC_RECORD_OFF_VALID], SC_ALL_VALID);
        CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_STATUS]), 0);
        CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_EQ1]), sc_eq1_predict(g, SC_DEADBAND_DEFAULT_CPA));
        CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_MLP]), sc_mlp_predict(g));
        CHECK(sc_get_u16(&f.payload[SC_RECORD_OFF_EQ1]) != SC_NO_ANGLE);
    }
    /* a second SAMPLE while one is pending: BUSY, and the first still answered */
    t_out_clear();
    t_send(SC_CMD_SAMPLE, 42, NULL, 0);
    t_send(SC_CMD_SAMPLE, 43, NULL, 0);
    t_run_ms(15);
    n = t_parse(fr, 64, NULL, NULL, 0);
    CHECK_EQ(n, 2);
    CHECK(fr[0].cmd == SC_CMD_ERROR && fr[0].seq == 43 && fr[0].payload[0] == SC_ERR_BUSY);
    CHECK(fr[1].cmd == (SC_CMD_SAMPLE | SC_REPLY_FLAG) && fr[1].seq == 42);

    /* a faulty chamber: nan in the text line, status bits, no angle, no stale value */
    sim_bus_set_fault(2, SC_FAULT_NACK);
    t_sample(&f, 44);
    CHECK_EQ(f.payload[SC_RECORD_OFF_VALID], T_VALID_BUT(2));
    CHECK_EQ(sc_get_u32(&f.payload[SC_RECORD_OFF_P_CPA + 8]), 0);
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_STATUS]), 0x0004 | SC_ST_SENSOR_NACK | SC_ST_NO_ANGLE);
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_EQ1]), SC_NO_ANGLE);
    CHECK_EQ(f.payload[SC_RECORD_OFF_RAW_STATUS + 2], 0xFF);
    t_out_clear();
    t_feed_str("es");
    t_run_ms(7);
    l = first_data_line(line, sizeof line);
    CHECK(l != NULL && strstr(l, " nan nan 4024 unknown 0\r\n") != NULL);
    {
        /* the lab's client: float() of the first N fields; chamber 2 is NaN */
        char *tok = l ? strtok(line, " ") : NULL;
        int k = 0;
        while (tok && k < (int)SC_N_CH) {
            double v = strtod(tok, NULL);
            if (k == 2) {
                CHECK(v != v);
            } else {
                CHECK(v > 90000.0 && v < 110000.0);
            }
            tok = strtok(NULL, " ");
            k++;
        }
        CHECK_EQ(k, SC_N_CH);
    }
    t_feed_str("ie");
    sim_bus_set_fault(SC_FAULT_TARGET_ALL, SC_FAULT_NONE);
    t_run_ms(10);
    t_sample(&f, 45);
    CHECK_EQ(f.payload[SC_RECORD_OFF_VALID], SC_ALL_VALID);
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_STATUS]), 0);

    /* binary tare: averaging and explicit */
    t_out_clear();
    t_send(SC_CMD_TARE, 50, NULL, 0);
    t_send(SC_CMD_TARE, 51, NULL, 0); /* busy */
    t_run_ms(80);
    n = t_parse(fr, 64, NULL, NULL, 0);
    CHECK_EQ(n, 2);
    CHECK(fr[0].cmd == SC_CMD_ERROR && fr[0].seq == 51 && fr[0].payload[0] == SC_ERR_BUSY);
    CHECK(fr[1].cmd == (SC_CMD_TARE | SC_REPLY_FLAG) && fr[1].seq == 50 &&
          fr[1].len == SC_TARE_VALUES_LEN);
    CHECK_EQ(sc_get_i32(&fr[1].payload[0]),
             (int32_t)mprls_counts_to_cpa(sim_counts_from_cpa(10132500u - 80000u)));
    for (i = 0; i < SC_N_CH; i++) {
        sc_put_i32(&p[4 * i], 10000000 + (int32_t)i);
    }
    t_out_clear();
    t_send(SC_CMD_TARE, 52, p, SC_TARE_VALUES_LEN);
    t_run_ms(1);
    CHECK(t_last_frame(&f) && f.seq == 52 && f.len == SC_TARE_VALUES_LEN &&
          sc_get_i32(&f.payload[4u * (SC_N_CH - 1u)]) == 10000000 + (int32_t)SC_N_CH - 1);
    CHECK_EQ(app_state()->tare[SC_N_CH - 1u], 10000000 + (int32_t)SC_N_CH - 1);
    /* averaging tare with a dead sensor gives up with SENSOR, old tare kept */
    sim_bus_set_fault(0, SC_FAULT_NACK);
    t_out_clear();
    p[0] = 2;
    t_send(SC_CMD_TARE, 53, p, 1);
    t_run_ms(200);
    CHECK(t_last_frame(&f) && f.cmd == SC_CMD_ERROR && f.seq == 53 &&
          f.payload[0] == SC_ERR_SENSOR && f.payload[1] == SC_CMD_TARE);
    CHECK_EQ(app_state()->tare[SC_N_CH - 1u], 10000000 + (int32_t)SC_N_CH - 1);
    sim_bus_set_fault(SC_FAULT_TARGET_ALL, SC_FAULT_NONE);

    /* binary stream: decimation 2, seq counts up, stop reports the count */
    t_out_clear();
    p[0] = 2;
    t_send(SC_CMD_STREAM_START, 60, p, 1);
    t_run_ms(200);
    t_send(SC_CMD_STREAM_STOP, 61, NULL, 0);
    t_run_ms(2);
    n = t_parse(fr, 64, NULL, NULL, 0);
    CHECK(n >= 15u && n <= 25u);
    CHECK(fr[0].cmd == (SC_CMD_STREAM_START | SC_REPLY_FLAG));
    for (i = 1; i + 1 < n && i < 64; i++) {
        CHECK_EQ(fr[i].cmd, SC_CMD_STREAM_DATA);
        CHECK_EQ(fr[i].seq, i - 1);
        CHECK_EQ(fr[i].len, SC_RECORD_LEN);
        if (i > 1) {
            CHECK_EQ(sc_get_u32(fr[i].payload), sc_get_u32(fr[i - 1].payload) + 2u);
        }
    }
    CHECK(fr[n - 1].cmd == (SC_CMD_STREAM_STOP | SC_REPLY_FLAG) &&
          sc_get_u32(fr[n - 1].payload) == n - 2);
    t_out_clear();
    t_run_ms(50);
    CHECK_EQ(t_out_len(), 0);

    /* INFO counters see the sensor errors */
    t_out_clear();
    t_send(SC_CMD_INFO, 70, NULL, 0);
    t_run_ms(1);
    CHECK(t_last_frame(&f) && f.len == SC_INFO_LEN);
    CHECK(sc_get_u32(&f.payload[SC_INFO_OFF_COUNTERS + 32u]) > 0); /* i2c errors */
    CHECK_EQ(f.payload[SC_INFO_OFF_FLAGS] & 0x01, 0x01);            /* tared */
    CHECK_EQ(sc_get_i32(&f.payload[SC_INFO_OFF_TARE_CPA + 4u * (SC_N_CH - 1u)]),
             10000000 + (int32_t)SC_N_CH - 1);
    CHECK_EQ(sc_get_u16(&f.payload[SC_INFO_OFF_SAMPLE_HZ]), SC_SAMPLE_HZ_DEFAULT);
    CHECK_EQ(f.payload[SC_INFO_OFF_MUX_PORTS], default_mux_ports());
    CHECK(app_state()->read_errors[0] > 0); /* chamber 1's faults */

    /* a PCA9548A with the chips on ports 1, 3, 5, 7, 0, 2, 4, 6 (the first N) */
    t_reset();
    {
        static const uint8_t odd_first[8] = {1, 3, 5, 7, 0, 2, 4, 6};
        uint8_t ports[SC_N_CH], set[1 + SC_N_CH], ident[SC_N_CH], valid = 0;
        unsigned port;
        set[0] = 8;
        for (i = 0; i < SC_N_CH; i++) {
            ports[i] = set[1 + i] = odd_first[i];
            ident[i] = (uint8_t)i;
        }
        CHECK_EQ(sim_bus_set_mux(8, ports), 0);
        for (i = 0; i < SC_N_CH; i++) {
            sim_bus_set_pressure((uint8_t)i, 9000000u + 100000u * (uint32_t)i);
            if (memchr(ports, sc_channel_map[i], SC_N_CH) != NULL) {
                valid |= (uint8_t)(1u << i);
            }
        }
        /* the firmware still selects the channel map's ports: a chamber whose port has
         * no chip finds nothing */
        t_sample(&f, 80);
        CHECK_EQ(f.payload[SC_RECORD_OFF_VALID], valid);
        CHECK(valid != SC_ALL_VALID);
        t_out_clear();
        t_send(SC_CMD_SET_MUX, 81, set, sizeof set);
        t_run_ms(1);
        CHECK(t_last_frame(&f) && f.cmd == (SC_CMD_SET_MUX | SC_REPLY_FLAG) &&
              f.len == sizeof set && memcmp(f.payload, set, sizeof set) == 0);
        t_sample(&f, 82);
        CHECK_EQ(f.payload[SC_RECORD_OFF_VALID], SC_ALL_VALID);
        for (i = 0; i < SC_N_CH; i++) {
            CHECK_EQ(sc_get_u32(&f.payload[SC_RECORD_OFF_P_CPA + 4 * i]),
                     mprls_counts_to_cpa(sim_counts_from_cpa(9000000u + 100000u * (uint32_t)i)));
        }
        CHECK_EQ(sim_bus_stats()->mux_ctrl, 1u << ports[SC_N_CH - 1u]);
        t_out_clear();
        t_feed_str("?");
        t_run_ms(1);
        t_parse(NULL, 0, NULL, text, sizeof text);
        CHECK(strstr(text, ", mux PCA9548A\r\n") != NULL);
        /* no read error unless the chamber's old port had no chip */
        snprintf(want, sizeof want, "\r\n# chamber %u (mux port %u): ok, read errors %s",
                 (unsigned)SC_N_CH, (unsigned)ports[SC_N_CH - 1u],
                 (valid >> (SC_N_CH - 1u)) & 1u ? "0\r\n" : "");
        CHECK(strstr(text, want) != NULL);
        snprintf(want, sizeof want, "\r\n# mux ports with an MPRLS (0x18):");
        for (port = 0; port < 8u; port++) {
            if (memchr(ports, (int)port, SC_N_CH) != NULL) {
                snprintf(v, sizeof v, " %u", port);
                strcat(want, v);
            }
        }
        strcat(want, "\r\n");
        CHECK(strstr(text, want) != NULL);
        /* a PCA9546A does not implement bits 4..7: ports 5 and 7 cannot be reached (nor
         * more than 4 chambers) */
        t_reset();
        CHECK_EQ(sim_bus_set_mux(4, ident), SC_N_CH <= 4u ? 0 : -2);
        CHECK_EQ(sim_bus_set_mux(4, ports), -2);
        CHECK_EQ(sim_bus_set_mux(8, ident), 0);
        t_send(SC_CMD_SET_MUX, 83, set, sizeof set);
        t_sample(&f, 84);
        /* chips on ports 0..N-1, the firmware's chambers on the odd ports first: a
         * chamber reads the chip of its port if there is one */
        valid = 0;
        for (i = 0; i < SC_N_CH; i++) {
            valid |= (uint8_t)((ports[i] < SC_N_CH ? 1u : 0u) << i);
        }
        CHECK_EQ(f.payload[SC_RECORD_OFF_VALID], valid);
        CHECK(valid != SC_ALL_VALID);
        CHECK_EQ(sc_get_u32(&f.payload[SC_RECORD_OFF_P_CPA]),
                 mprls_counts_to_cpa(sim_counts_from_cpa(10132500u)));
        CHECK_EQ(app_state()->read_errors[0], 0);
        for (i = 0; i < SC_N_CH; i++) {
            if (!(valid & (1u << i))) {
                CHECK(app_state()->read_errors[i] > 0);
            }
        }
    }
}

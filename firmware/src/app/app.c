/*
 * Application layer: the main loop (receiver -> dispatcher, sensor cycle),
 * state machine (IDLE / STREAMING), LED, tare (explicit and automatic at
 * boot), cup state and inference on every sensor cycle, text stream and
 * binary stream, deferred replies. Owns the application's one state struct.
 * docs/protocol.md is the specification.
 */
#include <string.h>

#include "app.h"
#include "app_core.h"
#include "app_state.h"
#include "dispatch.h"
#include "hal.h"
#include "sc_bytes.h"
#include "smartcup.h"

#define LED_BLINK_MS 500u
#define RX_BURST 64u

static sc_app_t app;

struct sc_app_state *app_state(void)
{
    return &app;
}

/* ---- text output ---------------------------------------------------------- */

/* Constant strings live in flash on AVR (SC_PROGMEM from smartcup.h): RAM is
 * 2 KB there. put_fstr() reads them through SC_READ_U8. */
#define FSTR(name, text) static const char name[] SC_PROGMEM = text

FSTR(s_fw, "# smartcup firmware " SC_FW_VERSION_STRING " board ");
FSTR(s_proto, " protocol 2\r\n");
FSTR(s_model, "# model ");
FSTR(s_format, " format ");
FSTR(s_core, " core ");
FSTR(s_help, "# text: s=stream i=idle t=tare; fields: p0 p1 p2 p3 [Pa] eq1 mlp [deg] "
             "status [hex] state ooe\r\n");
FSTR(s_nan, "nan");
FSTR(s_crlf, "\r\n");
FSTR(s_tare, "# tare");
FSTR(s_tare_failed, "# tare failed\r\n");
FSTR(s_tare_busy, "# tare busy\r\n");
/* State names, 8 bytes apart, indexed by SC_STATE_*. */
FSTR(s_states, "unknown\0free\0\0\0\0contact\0sealed\0");

static void put_fstr(uint8_t *buf, uint8_t *pos, const char *s)
{
    uint8_t c;
    while ((c = SC_READ_U8((const uint8_t *)s)) != 0u) {
        buf[(*pos)++] = c;
        s++;
    }
}

static char hex_digit(uint8_t d)
{
    return (char)(d < 10u ? (unsigned)'0' + d : (unsigned)'a' + d - 10u);
}

static void put_dec(uint8_t *buf, uint8_t *pos, uint32_t v)
{
    char tmp[10];
    uint8_t n = 0;
    do {
        tmp[n++] = (char)('0' + (char)(v % 10u));
        v /= 10u;
    } while (v);
    while (n) {
        buf[(*pos)++] = (uint8_t)tmp[--n];
    }
}

/* v / 100 with exactly two decimals, no rounding. */
static void put_fixed2(uint8_t *buf, uint8_t *pos, uint32_t v)
{
    put_dec(buf, pos, v / 100u);
    buf[(*pos)++] = '.';
    buf[(*pos)++] = (uint8_t)('0' + (v / 10u) % 10u);
    buf[(*pos)++] = (uint8_t)('0' + v % 10u);
}

static void put_hex4(uint8_t *buf, uint8_t *pos, uint16_t v)
{
    int s;
    for (s = 12; s >= 0; s -= 4) {
        buf[(*pos)++] = (uint8_t)hex_digit((uint8_t)((v >> s) & 0xFu));
    }
}

static void write_fline(const char *s)
{
    uint8_t pos = 0;
    put_fstr(app.tx, &pos, s);
    hal_uart_write(app.tx, pos);
}

static void banner(void)
{
    app_core_info_t ci;
    uint8_t pos = 0, i;
    uint8_t *b = app.tx;
    const char *name = hal_board_name();
    app_core_info(&ci);
    put_fstr(b, &pos, s_fw);
    for (i = 0; i < 15u && name != NULL && name[i] != '\0'; i++) {
        b[pos++] = (uint8_t)name[i];
    }
    put_fstr(b, &pos, s_proto);
    hal_uart_write(b, pos);
    pos = 0;
    put_fstr(b, &pos, s_model);
    for (i = 0; i < 8u; i++) {
        b[pos++] = (uint8_t)hex_digit((uint8_t)(ci.hash[i] >> 4));
        b[pos++] = (uint8_t)hex_digit((uint8_t)(ci.hash[i] & 0xFu));
    }
    put_fstr(b, &pos, s_format);
    put_dec(b, &pos, ci.format_version);
    put_fstr(b, &pos, s_core);
    for (i = 0; i < 3u; i++) {
        put_dec(b, &pos, ci.core_version[i]);
        if (i < 2u) {
            b[pos++] = '.';
        }
    }
    put_fstr(b, &pos, s_crlf);
    hal_uart_write(b, pos);
    write_fline(s_help);
}

static void text_sample(const sc_sample_t *s)
{
    uint8_t pos = 0, i;
    uint8_t *b = app.tx;
    for (i = 0; i < SC_N_CH; i++) {
        if (s->valid & (1u << i)) {
            put_fixed2(b, &pos, s->p_cpa[i]);
        } else {
            put_fstr(b, &pos, s_nan);
        }
        b[pos++] = ' ';
    }
    if (s->eq1 == SC_NO_ANGLE_CDEG) {
        put_fstr(b, &pos, s_nan);
    } else {
        put_fixed2(b, &pos, s->eq1);
    }
    b[pos++] = ' ';
    if (s->mlp == SC_NO_ANGLE_CDEG) {
        put_fstr(b, &pos, s_nan);
    } else {
        put_fixed2(b, &pos, s->mlp);
    }
    b[pos++] = ' ';
    put_hex4(b, &pos, s->status);
    b[pos++] = ' ';
    put_fstr(b, &pos, &s_states[8u * (s->cup & SC_STATE_MASK)]);
    b[pos++] = ' ';
    b[pos++] = (s->cup & SC_CUP_MLP_OUT_OF_ENVELOPE) ? '1' : '0';
    b[pos++] = '\r';
    b[pos++] = '\n';
    hal_uart_write(b, pos);
}

static void text_tare(int ok)
{
    uint8_t pos = 0, i;
    uint8_t *b = app.tx;
    if (!ok) {
        write_fline(s_tare_failed);
        return;
    }
    put_fstr(b, &pos, s_tare);
    for (i = 0; i < SC_N_CH; i++) {
        b[pos++] = ' ';
        put_fixed2(b, &pos, (uint32_t)app.tare[i]);
    }
    put_fstr(b, &pos, s_crlf);
    hal_uart_write(b, pos);
}

/* ---- state ------------------------------------------------------------------- */

void app_init(void)
{
    memset(&app, 0, sizeof app);
    app.deadband_cpa = SC_DEADBAND_DEFAULT_CPA;
    app.contact_cpa = SC_DEFAULT_CONTACT_CPA;
    app.seal_cpa = SC_DEFAULT_SEAL_CPA;
    app.bin_decim = 1;
    app.led_state = 0;
    app.led_t = hal_millis();
    hal_led(0);
    sc_link_init(&app.link, hal_uart_write, &app.counters);
    sc_sensors_init(&app.sensors, &app.counters);
    banner();
}

int app_busy(void)
{
    return app.sample_pending || app.tare_pending || sc_sensors_busy(&app.sensors);
}

/* The automatic tare collects cycles while no tare is in force and no
 * explicit one is pending (an explicit TARE or 't' always wins). */
static int auto_tare_active(void)
{
    return !app.tared && !app.tare_pending;
}

static void text_command(uint8_t b)
{
    if (b == 's') {
        app.text_stream = 1;
    } else if (b == 'i') {
        app.text_stream = 0;
    } else if (b == 't') {
        if (app.tare_pending) {
            write_fline(s_tare_busy);
        } else {
            sc_start_tare(&app, SC_TARE_DEFAULT_N, SC_TARE_TEXT, 0);
        }
    }
}

static void encode_record(const sc_sample_t *s, uint8_t out[SC_RECORD_LEN])
{
    uint8_t i;
    sc_put_u32(&out[SC_RECORD_OFF_CYCLE], s->cycle);
    sc_put_u32(&out[SC_RECORD_OFF_T_MS], s->t_ms);
    for (i = 0; i < SC_N_CH; i++) {
        sc_put_u32(&out[SC_RECORD_OFF_P_CPA + 4u * i], s->p_cpa[i]);
        sc_put_i32(&out[SC_RECORD_OFF_GAUGE_CPA + 4u * i], s->g_cpa[i]);
        out[SC_RECORD_OFF_RAW_STATUS + i] = s->raw_status[i];
    }
    out[SC_RECORD_OFF_VALID] = s->valid;
    out[SC_RECORD_OFF_CUP] = s->cup;
    sc_put_u16(&out[SC_RECORD_OFF_STATUS], s->status);
    sc_put_u16(&out[SC_RECORD_OFF_EQ1], s->eq1);
    sc_put_u16(&out[SC_RECORD_OFF_MLP], s->mlp);
}

uint8_t app_classify(const int32_t g[4], uint32_t contact_cpa, uint32_t seal_cpa)
{
    /* |g_i| < 2^25, so the sum of the four vacuums fits int32 exactly; the
     * thresholds are <= SC_THRESHOLD_MAX_CPA < 2^31. */
    int32_t sum = 0;
    uint8_t i, sealed = 1;
    for (i = 0; i < SC_N_CH; i++) {
        if (-g[i] < (int32_t)seal_cpa) {
            sealed = 0;
        }
        sum -= g[i];
    }
    if (sealed) {
        return SC_STATE_SEALED;
    }
    return sum >= (int32_t)contact_cpa ? SC_STATE_CONTACT : SC_STATE_FREE;
}

int app_auto_tare_plausible(const int32_t mean[4])
{
    int32_t lo = mean[0], hi = mean[0];
    uint8_t i;
    for (i = 0; i < SC_N_CH; i++) {
        if (mean[i] < (int32_t)SC_AUTO_TARE_MIN_CPA || mean[i] > (int32_t)SC_AUTO_TARE_MAX_CPA) {
            return 0;
        }
        if (mean[i] < lo) {
            lo = mean[i];
        }
        if (mean[i] > hi) {
            hi = mean[i];
        }
    }
    return hi - lo <= (int32_t)SC_AUTO_TARE_SPREAD_CPA;
}

/* Order of the checks: chamber validity and tare give UNKNOWN; else the state
 * from the gauge pressures; both angles only in CONTACT (eq. 1 may still fall
 * in its dead-band there). */
static void compute(const sc_reading_t *r, uint32_t now, sc_sample_t *s)
{
    uint8_t i, ooe = 0;
    s->cycle = sc_sensors_started(&app.sensors);
    s->t_ms = now;
    s->valid = r->valid;
    s->status = r->status;
    s->cup = SC_STATE_UNKNOWN;
    s->eq1 = SC_NO_ANGLE_CDEG;
    s->mlp = SC_NO_ANGLE_CDEG;
    for (i = 0; i < SC_N_CH; i++) {
        s->p_cpa[i] = (r->valid & (1u << i)) ? r->p_cpa[i] : 0u;
        s->raw_status[i] = r->raw_status[i];
        s->g_cpa[i] = 0;
        if (app.tared && (r->valid & (1u << i))) {
            /* 0 <= p, tare <= SC_P_MAX_CPA: no overflow */
            s->g_cpa[i] = (int32_t)s->p_cpa[i] - app.tare[i];
            if (s->g_cpa[i] > SC_P_MAX_CPA || s->g_cpa[i] < -SC_P_MAX_CPA) {
                s->status |= SC_ST_CLAMPED;
            }
        }
    }
    if (!app.tared) {
        s->status |= SC_ST_NOT_TARED;
    } else if (app.auto_tared) {
        s->status |= SC_ST_AUTO_TARE;
    }
    if (app.tared && r->valid == 0x0Fu) {
        s->cup = app_classify(s->g_cpa, app.contact_cpa, app.seal_cpa);
    }
    if (s->cup == SC_STATE_CONTACT) {
        s->eq1 = sc_eq1_predict(s->g_cpa, app.deadband_cpa);
        if (s->eq1 == SC_NO_ANGLE) {
            s->status |= SC_ST_DEADBAND;
        }
        s->mlp = sc_mlp_predict_flags(s->g_cpa, &ooe);
        if (ooe != 0u) {
            s->cup |= SC_CUP_MLP_OUT_OF_ENVELOPE;
        }
    } else {
        s->status |= SC_ST_NO_ANGLE;
    }
}

/* One cycle of the automatic tare window (only while auto_tare_active()).
 * The candidate mean goes straight into app.tare (not in force while
 * tared == 0): no array on the stack of the sensor cycle, which is the
 * deepest path on the Uno. */
static void auto_tare_step(const sc_sample_t *s)
{
    uint8_t i;
    if (s->valid != 0x0Fu) {
        return;
    }
    for (i = 0; i < SC_N_CH; i++) {
        app.tare_sum[i] += s->p_cpa[i];
    }
    if (++app.tare_got < SC_AUTO_TARE_SAMPLES) {
        return;
    }
    for (i = 0; i < SC_N_CH; i++) {
        app.tare[i] = (int32_t)((app.tare_sum[i] + SC_AUTO_TARE_SAMPLES / 2u) /
                                   SC_AUTO_TARE_SAMPLES);
    }
    sc_app_tare_window_clear(&app);
    if (app_auto_tare_plausible(app.tare)) {
        app.tared = 1;
        app.auto_tared = 1;
    }
}

static void tare_step(const sc_sample_t *s)
{
    uint8_t i, n = app.tare_n, how = app.tare_pending;
    if (auto_tare_active()) {
        auto_tare_step(s);
        return;
    }
    if (!how || s->cycle <= app.tare_after) {
        return;
    }
    app.tare_tries++;
    if (s->valid == 0x0Fu) {
        for (i = 0; i < SC_N_CH; i++) {
            app.tare_sum[i] += s->p_cpa[i];
        }
        app.tare_got++;
    }
    if (app.tare_got >= n) {
        for (i = 0; i < SC_N_CH; i++) {
            app.tare[i] = (int32_t)((app.tare_sum[i] + n / 2u) / n);
        }
        app.tared = 1;
        app.auto_tared = 0;
        app.tare_pending = 0;
        if (how == SC_TARE_BINARY) {
            sc_reply_tare(&app, app.tare_seq);
        } else {
            text_tare(1);
        }
    } else if (app.tare_tries >= 4u * n + 4u) {
        app.tare_pending = 0;
        sc_app_tare_window_clear(&app); /* without a tare, the automatic one starts afresh */
        if (how == SC_TARE_BINARY) {
            sc_send_error(&app.link, app.tare_seq, SC_ERR_SENSOR, SC_CMD_TARE);
        } else {
            text_tare(0);
        }
    }
}

static void cycle_done(const sc_reading_t *r, uint32_t now)
{
    sc_sample_t s;
    compute(r, now, &s);
    if (app.text_stream) {
        text_sample(&s);
    }
    if (app.bin_stream) {
        if (app.bin_phase == 0u) {
            encode_record(&s, app.tx);
            sc_send_frame(&app.link, SC_CMD_STREAM_DATA, app.bin_seq, app.tx, SC_RECORD_LEN);
            app.bin_seq++;
            app.bin_sent++;
        }
        app.bin_phase++;
        if (app.bin_phase >= app.bin_decim) {
            app.bin_phase = 0;
        }
    }
    if (app.sample_pending && s.cycle > app.sample_after) {
        app.sample_pending = 0;
        encode_record(&s, app.tx);
        sc_send_frame(&app.link, SC_CMD_SAMPLE | SC_REPLY_FLAG, app.sample_seq, app.tx,
                      SC_RECORD_LEN);
    }
    tare_step(&s);
}

static void led_step(uint32_t now)
{
    if (app.text_stream || app.bin_stream) {
        if (!app.led_state) {
            app.led_state = 1;
            hal_led(1);
        }
        app.led_t = now;
    } else if ((uint32_t)(now - app.led_t) >= LED_BLINK_MS) {
        app.led_t = now;
        app.led_state = (uint8_t)!app.led_state;
        hal_led(app.led_state);
    }
}

void app_rx_byte(uint8_t b, uint32_t now_ms)
{
    size_t len = 0;
    int ev = sc_rx_byte(&app.link, b, now_ms, &len);
    if (ev == SC_RX_TEXT_CMD) {
        text_command(b);
    } else if (ev == SC_RX_RAW_FRAME) {
        sc_dispatch(&app, app.link.rx_buf, len);
    }
}

void app_poll(void)
{
    uint8_t b;
    uint8_t n = 0;
    uint32_t now;
    while (n < RX_BURST && hal_uart_read(&b)) {
        app_rx_byte(b, hal_millis());
        n++;
    }
    now = hal_millis();
    sc_rx_tick(&app.link, now);
    if (app.text_stream || app.bin_stream || app.sample_pending ||
        app.tare_pending || !app.tared || sc_sensors_busy(&app.sensors)) {
        sc_reading_t r;
        if (sc_sensors_poll(&app.sensors, now, &r)) {
            cycle_done(&r, now);
        }
    }
    led_step(now);
    if (n == 0u) {
        hal_idle();
    }
}

/*
 * Application layer: the main loop (receiver -> dispatcher, sensor cycle),
 * state machine (IDLE / STREAMING), LED, tare (explicit and automatic at
 * boot), cup state and inference on every sensor cycle on a fixed sample
 * grid, text stream (lab line or extended line, '?' status lines) and binary
 * stream, deferred replies. Owns the application's one state struct.
 * docs/protocol.md is the specification.
 */
#include <string.h>

#include "app.h"
#include "app_core.h"
#include "sc_policy.h"
#include "app_state.h"
#include "dispatch.h"
#include "hal.h"
#include "mprls.h"
#include "pca9546a.h"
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
FSTR(s_proto, " protocol 3\r\n");
FSTR(s_model, "# model ");
FSTR(s_format, " format ");
FSTR(s_core, " core ");
FSTR(s_help, "# text: s=stream i=idle t=tare ?=status e=extended line; line:");
FSTR(s_help_ext, " [Pa]; extended:");
FSTR(s_help_end, " [Pa] eq1 mlp [deg] status [hex] state ooe\r\n");
FSTR(s_nan, "nan");
FSTR(s_crlf, "\r\n");
FSTR(s_tare, "# tare");
FSTR(s_tare_failed, "# tare failed\r\n");
FSTR(s_tare_busy, "# tare busy\r\n");
FSTR(s_tare_none, "# tare none\r\n");
FSTR(s_tare_auto, " automatic");
FSTR(s_sensors, "# sensors ");
FSTR(s_target, ", target ");
FSTR(s_hz, " Hz");
FSTR(s_missed, ", missed deadlines ");
FSTR(s_mux, ", mux PCA954");
FSTR(s_chamber, "# chamber ");
FSTR(s_port, " (mux port ");
FSTR(s_ok, "): ok");
FSTR(s_absent, "): NOT RESPONDING");
FSTR(s_errors, ", read errors ");
FSTR(s_scan, "# mux ports with an MPRLS (0x18):");
FSTR(s_scan_fail, " mux?");
FSTR(s_streamed, "# streamed ");
FSTR(s_at, " samples at ");
FSTR(s_thr, "# thresholds contact ");
FSTR(s_seal, " Pa, seal ");
FSTR(s_db, " Pa, dead-band ");
FSTR(s_pa, " Pa\r\n");
FSTR(s_line_lab, "# line lab\r\n");
FSTR(s_line_ext, "# line extended\r\n");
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

/* Absolute pressure v cPa as Pa with one decimal: v / 10 rounded half up, then
 * that many tenths of a Pa (v >= 0, so halves go away from zero). */
static void put_fixed1(uint8_t *buf, uint8_t *pos, uint32_t v)
{
    uint32_t d = (v + 5u) / 10u;
    put_dec(buf, pos, d / 10u);
    buf[(*pos)++] = '.';
    buf[(*pos)++] = (uint8_t)('0' + d % 10u);
}

static void put_hex4(uint8_t *buf, uint8_t *pos, uint16_t v)
{
    int s;
    for (s = 12; s >= 0; s -= 4) {
        buf[(*pos)++] = (uint8_t)hex_digit((uint8_t)((v >> s) & 0xFu));
    }
}

/* " p1 p2 ... pN": the fields of a line, one per chamber. */
static void put_fields(uint8_t *buf, uint8_t *pos)
{
    uint8_t i;
    for (i = 0; i < SC_N_CH; i++) {
        buf[(*pos)++] = ' ';
        buf[(*pos)++] = 'p';
        put_dec(buf, pos, (uint32_t)i + 1u);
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
    pos = 0;
    put_fstr(b, &pos, s_help);
    put_fields(b, &pos);
    put_fstr(b, &pos, s_help_ext);
    put_fields(b, &pos);
    put_fstr(b, &pos, s_help_end);
    hal_uart_write(b, pos);
}

/* The lab line: the SC_N_CH absolute pressures, one decimal, nothing else. */
static void lab_sample(const sc_sample_t *s)
{
    uint8_t pos = 0, i;
    uint8_t *b = app.tx;
    for (i = 0; i < SC_N_CH; i++) {
        if (i) {
            b[pos++] = ' ';
        }
        if (s->valid & (1u << i)) {
            put_fixed1(b, &pos, s->p_cpa[i]);
        } else {
            put_fstr(b, &pos, s_nan);
        }
    }
    b[pos++] = '\r';
    b[pos++] = '\n';
    hal_uart_write(b, pos);
}

/* The extended line: pressures (two decimals), angles, status, cup state, flag. */
static void ext_sample(const sc_sample_t *s)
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

static void put_threshold_line(void)
{
    uint8_t pos = 0;
    uint8_t *b = app.tx;
    put_fstr(b, &pos, s_thr);
    put_fixed2(b, &pos, app.contact_cpa);
    put_fstr(b, &pos, s_seal);
    put_fixed2(b, &pos, app.seal_cpa);
    put_fstr(b, &pos, s_db);
    put_fixed2(b, &pos, app.deadband_cpa);
    put_fstr(b, &pos, s_pa);
    hal_uart_write(b, pos);
}

/* Text lines since the stream started per second, in tenths of a Hz, rounded
 * down (elapsed >= 1 ms; exact while samples * 10000 fits 32 bits). */
static uint32_t rate_tenths(uint32_t samples, uint32_t elapsed_ms)
{
    if (samples <= 429496u) {
        return samples * 10000u / elapsed_ms;
    }
    return elapsed_ms >= 100u ? samples * 100u / (elapsed_ms / 100u) : 0u;
}

/* The answer to '?': the banner again, then the sampling, each chamber, the
 * mux scan, the stream's measured rate (while streaming), thresholds, tare and
 * the line format. Every line starts with '#'. */
static void report(void)
{
    uint8_t pos = 0, i, found = 0, scan_ok = 1;
    uint8_t *b = app.tx;
    banner();
    put_fstr(b, &pos, s_sensors);
    put_dec(b, &pos, SC_N_CH);
    put_fstr(b, &pos, s_target);
    put_dec(b, &pos, app.rate_hz);
    put_fstr(b, &pos, s_hz);
    put_fstr(b, &pos, s_missed);
    put_dec(b, &pos, app.missed);
    put_fstr(b, &pos, s_mux);
    b[pos++] = app.sensors.mux_ports == SC_MUX_PORTS_PCA9548A ? '8' : '6';
    b[pos++] = 'A';
    put_fstr(b, &pos, s_crlf);
    hal_uart_write(b, pos);
    /* the scan first: its answers tell which chambers respond */
    for (i = 0; i < app.sensors.mux_ports; i++) {
        uint8_t st;
        if (pca9546a_select(i) != HAL_I2C_OK) {
            scan_ok = 0;
            break;
        }
        if (hal_i2c_read(MPRLS_ADDR, &st, 1) == HAL_I2C_OK) {
            found = (uint8_t)(found | (1u << i));
        }
    }
    for (i = 0; i < SC_N_CH; i++) {
        uint8_t port = app.sensors.port_next[i];
        pos = 0;
        put_fstr(b, &pos, s_chamber);
        put_dec(b, &pos, (uint32_t)i + 1u);
        put_fstr(b, &pos, s_port);
        put_dec(b, &pos, port);
        put_fstr(b, &pos, (found & (1u << port)) ? s_ok : s_absent);
        put_fstr(b, &pos, s_errors);
        put_dec(b, &pos, app.read_errors[i]);
        put_fstr(b, &pos, s_crlf);
        hal_uart_write(b, pos);
    }
    pos = 0;
    put_fstr(b, &pos, s_scan);
    for (i = 0; i < app.sensors.mux_ports; i++) {
        if (found & (1u << i)) {
            b[pos++] = ' ';
            put_dec(b, &pos, i);
        }
    }
    if (!scan_ok) {
        put_fstr(b, &pos, s_scan_fail);
    }
    put_fstr(b, &pos, s_crlf);
    hal_uart_write(b, pos);
    if (app.text_stream && app.text_samples > 1u) {
        uint32_t el = hal_millis() - app.text_t0, r;
        r = rate_tenths(app.text_samples, el ? el : 1u);
        pos = 0;
        put_fstr(b, &pos, s_streamed);
        put_dec(b, &pos, app.text_samples);
        put_fstr(b, &pos, s_at);
        put_dec(b, &pos, r / 10u);
        b[pos++] = '.';
        b[pos++] = (uint8_t)('0' + r % 10u);
        put_fstr(b, &pos, s_hz);
        put_fstr(b, &pos, s_crlf);
        hal_uart_write(b, pos);
    }
    put_threshold_line();
    if (app.tared) {
        pos = 0;
        put_fstr(b, &pos, s_tare);
        for (i = 0; i < SC_N_CH; i++) {
            b[pos++] = ' ';
            put_fixed2(b, &pos, (uint32_t)app.tare[i]);
        }
        if (app.auto_tared) {
            put_fstr(b, &pos, s_tare_auto);
        }
        put_fstr(b, &pos, s_crlf);
        hal_uart_write(b, pos);
    } else {
        write_fline(s_tare_none);
    }
    write_fline(app.text_ext ? s_line_ext : s_line_lab);
}

/* ---- state ------------------------------------------------------------------- */

void app_init(void)
{
    memset(&app, 0, sizeof app);
    app.deadband_cpa = SC_DEADBAND_DEFAULT_CPA;
    app.contact_cpa = SC_DEFAULT_CONTACT_CPA;
    app.seal_cpa = SC_DEFAULT_SEAL_CPA;
    app.bin_decim = 1;
    /* an ATmega328P cycle takes about 8 ms: 144 Hz would miss slots */
    app.rate_hz = (hal_board_id() == SC_BOARD_UNO || hal_board_id() == SC_BOARD_EMU_AVR)
                      ? SC_SAMPLE_HZ_DEFAULT_AVR
                      : SC_SAMPLE_HZ_DEFAULT;
    app.led_state = 0;
    app.led_t = hal_millis();
    hal_led(0);
    sc_link_init(&app.link, hal_uart_write, &app.counters);
    sc_sensors_init(&app.sensors, &app.counters);
    if (SC_POLICY_USABLE) {
        sc_policy_reset();
    }
    banner();
}

int app_busy(void)
{
    return app.sample_pending || app.policy_pending || app.tare_pending ||
           sc_sensors_busy(&app.sensors);
}

/* The automatic tare collects cycles while no tare is in force and no
 * explicit one is pending (an explicit TARE or 't' always wins). */
static int auto_tare_active(void)
{
    return !app.tared && !app.tare_pending;
}

static void text_command(uint8_t b)
{
    if (b == SC_TEXT_START) {
        if (!app.text_stream) {
            app.text_stream = 1;
            app.text_samples = 0;
            app.text_t0 = hal_millis();
        }
    } else if (b == SC_TEXT_IDLE) {
        app.text_stream = 0;
    } else if (b == SC_TEXT_STATUS) {
        report();
    } else if (b == SC_TEXT_EXTENDED) {
        app.text_ext = (uint8_t)!app.text_ext;
    } else if (b == SC_TEXT_TARE) {
        if (app.tare_pending) {
            write_fline(s_tare_busy);
        } else {
            sc_start_tare(&app, SC_TARE_DEFAULT_N, SC_TARE_TEXT, 0);
        }
    }
    /* framing errors are not answered while text lines go out */
    app.link.quiet = app.text_stream;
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

uint8_t app_classify(const int32_t *g, uint32_t contact_cpa, uint32_t seal_cpa)
{
    /* |g_i| < 2^25, so the sum of at most 8 vacuums fits int32 exactly; the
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

int app_auto_tare_plausible(const int32_t *mean)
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
    if (app.tared && r->valid == SC_ALL_VALID) {
        s->cup = app_classify(s->g_cpa, app.contact_cpa, app.seal_cpa);
    }
    if (s->cup == SC_STATE_CONTACT) {
        s->eq1 = app_core_eq1(s->g_cpa, app.deadband_cpa);
        if (s->eq1 == SC_NO_ANGLE) {
            s->status |= SC_ST_DEADBAND;
        }
        s->mlp = app_core_mlp(s->g_cpa, &ooe);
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
    if (s->valid != SC_ALL_VALID) {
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
        if (SC_POLICY_USABLE) {
            sc_policy_reset();
        }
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
    if (s->valid == SC_ALL_VALID) {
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
        if (SC_POLICY_USABLE) {
            sc_policy_reset();
        }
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

/* The POLICY_STEP reply of cycle s: the policy ticks in FREE and CONTACT (the history
 * takes the cycle's gauge frame); SEALED and UNKNOWN leave the history alone and
 * command no move. */
static void policy_reply(const sc_sample_t *s)
{
    uint8_t i, st = s->cup & SC_STATE_MASK;
    uint16_t cmd = SC_NO_ANGLE_CDEG;
    if (!SC_POLICY_USABLE) {
        return; /* never pending: dispatch.c refuses POLICY_STEP */
    }
    if (st == SC_STATE_FREE || st == SC_STATE_CONTACT) {
        cmd = sc_policy_step(s->g_cpa);
    }
    sc_put_u32(&app.tx[SC_POLICY_STEP_OFF_CYCLE], s->cycle);
    for (i = 0; i < SC_N_CH; i++) {
        sc_put_i32(&app.tx[SC_POLICY_STEP_OFF_GAUGE_CPA + 4u * i], s->g_cpa[i]);
    }
    app.tx[SC_POLICY_STEP_OFF_VALID] = s->valid;
    app.tx[SC_POLICY_STEP_OFF_CUP] = s->cup;
    sc_put_u16(&app.tx[SC_POLICY_STEP_OFF_STATUS], s->status);
    sc_put_u16(&app.tx[SC_POLICY_STEP_OFF_COMMAND], cmd);
    app.tx[SC_POLICY_STEP_OFF_FRAMES] = sc_policy_frames();
    sc_send_frame(&app.link, SC_CMD_POLICY_STEP | SC_REPLY_FLAG, app.policy_seq, app.tx,
                  SC_POLICY_STEP_LEN);
}

static void cycle_done(const sc_reading_t *r, uint32_t now)
{
    sc_sample_t s;
    uint8_t i;
    compute(r, now, &s);
    for (i = 0; i < SC_N_CH; i++) {
        if (!(s.valid & (1u << i))) {
            app.read_errors[i]++;
        }
    }
    if (app.text_stream) {
        if (app.text_ext) {
            ext_sample(&s);
        } else {
            lab_sample(&s);
        }
        app.text_samples++;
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
    if (app.policy_pending && s.cycle > app.policy_after) {
        app.policy_pending = 0;
        policy_reply(&s);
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

/* 1 when a sensor cycle may start at `now`: the grid's next slot has begun (or
 * rate_hz is 0). Slot k starts at grid_t0 + floor(k * 1000 / rate_hz) ms; a
 * cycle starting after later slots have begun skips them, counted in `missed`. */
static int slot_due(uint32_t now)
{
    uint32_t el, m, hz = app.rate_hz;
    if (hz == 0u) {
        return 1;
    }
    if (!app.grid_on) {
        app.grid_on = 1;
        app.grid_t0 = now;
        app.grid_n = 0;
    }
    el = now - app.grid_t0;
    /* grid_t0 may lie ahead of now (slot 0 of the next second) */
    if (el >= 0x80000000u || el < (uint32_t)app.grid_n * 1000u / hz) {
        return 0;
    }
    if (el >= 2000u) { /* whole seconds late: skip them at once */
        uint32_t k = el / 1000u - 1u;
        app.grid_t0 += k * 1000u;
        app.missed += k * hz;
        el -= k * 1000u;
    }
    /* the last slot begun by el: m = ceil((el + 1) * hz / 1000) - 1 (< 2000 * 200) */
    m = ((el + 1u) * hz + 999u) / 1000u - 1u;
    app.missed += m - app.grid_n;
    m++;
    while (m >= hz) {
        m -= hz;
        app.grid_t0 += 1000u;
    }
    app.grid_n = (uint16_t)m;
    return 1;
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
    if (app.text_stream || app.bin_stream || app.sample_pending || app.policy_pending ||
        app.tare_pending || !app.tared || sc_sensors_busy(&app.sensors)) {
        if ((sc_sensors_busy(&app.sensors) || slot_due(now)) &&
            sc_sensors_poll(&app.sensors, now, NULL)) {
            cycle_done(&app.sensors.cur, now); /* read in place: no copy on the stack */
        }
    } else {
        app.grid_on = 0;
    }
    led_step(now);
    if (n == 0u) {
        hal_idle();
    }
}

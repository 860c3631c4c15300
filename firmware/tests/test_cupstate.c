/* Cup state (free / contact / sealed / unknown), the thresholds and
 * SET_THRESHOLDS, and the automatic tare at boot. */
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

static char text[1u << 14];

/* What the firmware reads from a chip set to p. */
static uint32_t rt(uint32_t p)
{
    return mprls_counts_to_cpa(sim_counts_from_cpa(p));
}

/* The tests' four values a, b, c, d over the N chambers: chambers 0, 1 take a and b,
 * the last chamber d, every other chamber c (for N = 4 exactly a, b, c, d). */
static unsigned q4(unsigned i)
{
    return i + 1u == SC_N_CH ? 3u : (i < 2u ? i : 2u);
}

static void fill4(int32_t *g, int32_t a, int32_t b, int32_t c, int32_t d)
{
    const int32_t v[4] = {a, b, c, d};
    unsigned i;
    for (i = 0; i < SC_N_CH; i++) {
        g[i] = v[q4(i)];
    }
}

static void fill(int32_t *g, int32_t a)
{
    fill4(g, a, a, a, a);
}

static void set_all(uint32_t p0, uint32_t p1, uint32_t p2, uint32_t p3)
{
    const uint32_t v[4] = {p0, p1, p2, p3};
    unsigned i;
    for (i = 0; i < SC_N_CH; i++) {
        sim_bus_set_pressure((uint8_t)i, v[q4(i)]);
    }
}

static void info(t_frame_t *f)
{
    t_out_clear();
    t_send(SC_CMD_INFO, 90, NULL, 0);
    t_run_ms(1);
    CHECK(t_last_frame(f) && f->cmd == (SC_CMD_INFO | SC_REPLY_FLAG) && f->len == SC_INFO_LEN);
}

static void tare_values(const int32_t t[SC_N_CH])
{
    uint8_t p[SC_TARE_VALUES_LEN], i;
    t_frame_t f;
    for (i = 0; i < SC_N_CH; i++) {
        sc_put_i32(&p[4 * i], t[i]);
    }
    t_out_clear();
    t_send(SC_CMD_TARE, 91, p, sizeof p);
    t_run_ms(1);
    CHECK(t_last_frame(&f) && f.cmd == (SC_CMD_TARE | SC_REPLY_FLAG) &&
          f.len == SC_TARE_VALUES_LEN);
}

/* TARE with the values a, b, c, d over the chambers (fill4) */
static void tare4(int32_t a, int32_t b, int32_t c, int32_t d)
{
    int32_t t[SC_N_CH];
    fill4(t, a, b, c, d);
    tare_values(t);
}

/* SET_THRESHOLDS with len bytes of payload; returns the reply frame. */
static void thresholds(const uint8_t *p, size_t len, t_frame_t *f)
{
    t_out_clear();
    t_send(SC_CMD_SET_THRESHOLDS, 92, p, len);
    t_run_ms(2);
    CHECK(t_last_frame(f));
}

static void expect_thresholds(uint32_t contact, uint32_t seal)
{
    t_frame_t f;
    thresholds(NULL, 0, &f);
    CHECK(f.cmd == (SC_CMD_SET_THRESHOLDS | SC_REPLY_FLAG) && f.seq == 92 && f.len == 8);
    CHECK_EQ(sc_get_u32(&f.payload[0]), contact);
    CHECK_EQ(sc_get_u32(&f.payload[4]), seal);
    CHECK_EQ(app_state()->contact_cpa, contact);
    CHECK_EQ(app_state()->seal_cpa, seal);
}

/* Runs 1 ms at a time until the tare is in force (at most limit ms). */
static int run_until_tared(uint32_t limit)
{
    uint32_t k;
    for (k = 0; k < limit && !app_state()->tared; k++) {
        t_run_ms(1);
    }
    return app_state()->tared;
}

/* Runs until cycle n has started (its conversions latched the pressures). */
static void run_until_started(uint32_t n)
{
    uint32_t k;
    for (k = 0; k < 2000u && sc_app_cycles_started(app_state()) < n; k++) {
        t_run_ms(1);
    }
    CHECK_EQ(sc_app_cycles_started(app_state()), n);
}

/* The last text data line of the captured output ends with " <name>\r\n". */
static int last_line_state(const char *name)
{
    char want[16];
    const char *s, *last = NULL;
    t_parse(NULL, 0, NULL, text, sizeof text);
    for (s = text; (s = strstr(s, "\r\n")) != NULL; s += 2) {
        last = s;
    }
    if (last == NULL) {
        return 0;
    }
    want[0] = ' ';
    strcpy(&want[1], name); /* the field and the end of the line */
    last += 2;
    return (size_t)(last - text) >= strlen(want) &&
           strncmp(last - strlen(want), want, strlen(want)) == 0;
}

static void test_classify_edges(void)
{
    const int32_t S = (int32_t)SC_DEFAULT_SEAL_CPA, C = (int32_t)SC_DEFAULT_CONTACT_CPA;
    const uint32_t dc = SC_DEFAULT_CONTACT_CPA, ds = SC_DEFAULT_SEAL_CPA;
    int32_t g[SC_N_CH];
    {
        fill(g, -S);
        CHECK_EQ(app_classify(g, dc, ds), SC_STATE_SEALED);
        g[2] = -S + 1; /* one chamber 0.01 Pa short of the seal: contact */
        CHECK_EQ(app_classify(g, dc, ds), SC_STATE_CONTACT);
    }
    {
        fill4(g, -C, 0, 0, 0);
        CHECK_EQ(app_classify(g, dc, ds), SC_STATE_CONTACT);
        g[0] = -C + 1;
        CHECK_EQ(app_classify(g, dc, ds), SC_STATE_FREE);
    }
    {
        /* the sum counts: overpressure in one chamber offsets vacuum in another */
        fill(g, 0);
        g[0] = -C - 500;
        g[1] = 500;
        if (SC_N_CH >= 4u) {
            g[2] = -2;
            g[3] = 2;
        }
        CHECK_EQ(app_classify(g, dc, ds), SC_STATE_CONTACT);
        g[1] = 501;
        CHECK_EQ(app_classify(g, dc, ds), SC_STATE_FREE);
    }
    {
        fill(g, 0);
        CHECK_EQ(app_classify(g, dc, ds), SC_STATE_FREE);
        CHECK_EQ(app_classify(g, 1u, 1u), SC_STATE_FREE);
        g[SC_N_CH - 1u] = -1;
        CHECK_EQ(app_classify(g, 1u, 1u), SC_STATE_CONTACT);
        fill(g, -1);
        CHECK_EQ(app_classify(g, 1u, 1u), SC_STATE_SEALED);
    }
    {
        /* the extremes of the gauge range, and of the thresholds */
        fill(g, -17236893);
        CHECK_EQ(app_classify(g, SC_THRESHOLD_MAX_CPA, SC_THRESHOLD_MAX_CPA), SC_STATE_SEALED);
        g[0] = 17236893; /* the others' vacuum sums to (N - 2) x full scale >= the threshold */
        CHECK_EQ(app_classify(g, SC_THRESHOLD_MAX_CPA, SC_THRESHOLD_MAX_CPA), SC_STATE_CONTACT);
        fill(g, 17236893);
        CHECK_EQ(app_classify(g, 1u, 1u), SC_STATE_FREE);
    }
}

static void test_plausible_edges(void)
{
    const int32_t lo = (int32_t)SC_AUTO_TARE_MIN_CPA, hi = (int32_t)SC_AUTO_TARE_MAX_CPA;
    const int32_t sp = (int32_t)SC_AUTO_TARE_SPREAD_CPA;
    const unsigned L = SC_N_CH - 1u;
    int32_t m[SC_N_CH];
    fill(m, lo);
    CHECK(app_auto_tare_plausible(m));
    m[1] = lo - 1;
    CHECK(!app_auto_tare_plausible(m));
    fill(m, hi);
    CHECK(app_auto_tare_plausible(m));
    m[L] = hi + 1;
    CHECK(!app_auto_tare_plausible(m));
    fill(m, 10132500);
    m[L] = 10132500 + sp;
    CHECK(app_auto_tare_plausible(m));
    m[L] = 10132500 + sp + 1;
    CHECK(!app_auto_tare_plausible(m));
    m[L] = 10132500 - sp - 1;
    CHECK(!app_auto_tare_plausible(m));
    m[0] = 0;
    m[L] = 10132500;
    CHECK(!app_auto_tare_plausible(m));
}

static void test_auto_tare(void)
{
    static const uint32_t base[4] = {10132500u, 10131000u, 10134025u, 10129977u};
    t_frame_t f;
    uint8_t i;

    /* accepted: exactly the first 8 cycles, their mean, AUTO_TARE flagged */
    t_reset();
    set_all(base[0], base[1], base[2], base[3]);
    CHECK(run_until_tared(1000));
    CHECK_EQ(sc_app_cycles_started(app_state()), SC_AUTO_TARE_SAMPLES);
    CHECK_EQ(app_state()->auto_tared, 1);
    for (i = 0; i < SC_N_CH; i++) {
        CHECK_EQ(app_state()->tare[i], (int32_t)rt(base[q4(i)]));
    }
    t_sample(&f, 1);
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_STATUS]), SC_ST_AUTO_TARE | SC_ST_NO_ANGLE);
    CHECK_EQ(f.payload[SC_RECORD_OFF_CUP], SC_STATE_FREE);
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_EQ1]), SC_NO_ANGLE_CDEG);
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_MLP]), SC_NO_ANGLE_CDEG);
    info(&f);
    CHECK_EQ(f.payload[SC_INFO_OFF_FLAGS] & 0x21u, 0x21u);
    CHECK_EQ(sc_get_i32(&f.payload[SC_INFO_OFF_TARE_CPA + 8u]), (int32_t)rt(base[q4(2)]));
    /* a cup on a surface right after boot: contact and both angles, no 't' */
    set_all(base[0] - 80000u, base[1] - 80000u, base[2] - 1000u, base[3] - 1000u);
    t_sample(&f, 2);
    CHECK_EQ(f.payload[SC_RECORD_OFF_CUP], SC_STATE_CONTACT);
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_STATUS]), SC_ST_AUTO_TARE);
    CHECK(sc_get_u16(&f.payload[SC_RECORD_OFF_EQ1]) != SC_NO_ANGLE_CDEG);
    CHECK(sc_get_u16(&f.payload[SC_RECORD_OFF_MLP]) != SC_NO_ANGLE_CDEG);
    /* 't' replaces it: the bit and the INFO flag are cleared */
    set_all(base[0], base[1], base[2], base[3]);
    t_feed_str("t");
    t_run_ms(100);
    CHECK_EQ(app_state()->tared, 1);
    CHECK_EQ(app_state()->auto_tared, 0);
    t_sample(&f, 3);
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_STATUS]) & SC_ST_AUTO_TARE, 0);
    info(&f);
    CHECK_EQ(f.payload[SC_INFO_OFF_FLAGS] & 0x21u, 0x01u);

    /* refused: 80 kPa is not the atmosphere; cycles go on, state unknown */
    t_reset();
    set_all(8000000u, 8000000u, 8000000u, 8000000u);
    t_run_ms(500);
    CHECK_EQ(app_state()->tared, 0);
    CHECK(sc_app_cycles_started(app_state()) >= 4u * SC_AUTO_TARE_SAMPLES);
    t_sample(&f, 4);
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_STATUS]), SC_ST_NOT_TARED | SC_ST_NO_ANGLE);
    CHECK_EQ(f.payload[SC_RECORD_OFF_CUP], SC_STATE_UNKNOWN);
    info(&f);
    CHECK_EQ(f.payload[SC_INFO_OFF_FLAGS] & 0x21u, 0);
    /* refused: chambers 4 kPa apart */
    t_reset();
    set_all(10132500u, 10132500u, 10132500u, 10532500u);
    t_run_ms(500);
    CHECK_EQ(app_state()->tared, 0);

    /* retried: the first window is implausible, the second is taken */
    t_reset();
    set_all(8000000u, 8000000u, 8000000u, 8000000u);
    run_until_started(SC_AUTO_TARE_SAMPLES); /* cycle 8 latched 80 kPa */
    set_all(base[0], base[1], base[2], base[3]);
    CHECK(run_until_tared(1000));
    CHECK_EQ(sc_app_cycles_started(app_state()), 2u * SC_AUTO_TARE_SAMPLES);
    for (i = 0; i < SC_N_CH; i++) {
        CHECK_EQ(app_state()->tare[i], (int32_t)rt(base[q4(i)]));
    }
    /* a window straddling the change averages both (10132500 x 4 + 10140000 x 4) */
    t_reset();
    set_all(10132500u, 10132500u, 10132500u, 10132500u);
    run_until_started(SC_AUTO_TARE_SAMPLES / 2u);
    set_all(10140000u, 10140000u, 10140000u, 10140000u);
    CHECK(run_until_tared(1000));
    CHECK_EQ(sc_app_cycles_started(app_state()), SC_AUTO_TARE_SAMPLES);
    CHECK_EQ(app_state()->tare[0], (int32_t)((4u * rt(10132500u) + 4u * rt(10140000u) + 4u) / 8u));

    /* cycles with an invalid chamber are not counted */
    t_reset();
    sim_bus_set_fault(1, SC_FAULT_NACK);
    run_until_started(3);
    sim_bus_set_fault(SC_FAULT_TARGET_ALL, SC_FAULT_NONE);
    CHECK(run_until_tared(1000));
    /* cycles 1..3 invalid (cycle 3 had sent its start command to a NACKing chip) */
    CHECK_EQ(sc_app_cycles_started(app_state()), SC_AUTO_TARE_SAMPLES + 3u);
    CHECK_EQ(app_state()->auto_tared, 1);

    /* an explicit tare wins over a pending automatic one, even implausible */
    t_reset();
    set_all(8000000u, 8000000u, 8000000u, 8000000u);
    t_run_ms(20);
    tare4(8000000, 8000000, 8000000, 8000000);
    CHECK_EQ(app_state()->tared, 1);
    CHECK_EQ(app_state()->auto_tared, 0);
    /* a failed explicit averaging tare leaves no tare: the automatic one resumes */
    t_reset();
    set_all(8000000u, 8000000u, 8000000u, 8000000u);
    sim_bus_set_fault(0, SC_FAULT_NACK);
    t_out_clear();
    t_send(SC_CMD_TARE, 5, NULL, 0);
    t_run_ms(400);
    CHECK(t_last_frame(&f) && f.cmd == SC_CMD_ERROR && f.seq == 5 && f.payload[0] == SC_ERR_SENSOR);
    CHECK_EQ(app_state()->tared, 0);
    sim_bus_set_fault(SC_FAULT_TARGET_ALL, SC_FAULT_NONE);
    set_all(base[0], base[1], base[2], base[3]);
    CHECK(run_until_tared(1000));
    CHECK_EQ(app_state()->auto_tared, 1);
    CHECK_EQ(app_state()->tare[SC_N_CH - 1u], (int32_t)rt(base[3]));

    /* explicit tare bounds: the sensor's full scale */
    tare4(0, 17236893, 1, 10132500);
    CHECK_EQ(app_state()->tare[1], 17236893);
}

static void test_states_and_thresholds(void)
{
    const int32_t r = (int32_t)rt(10132500u);
    const int32_t S = (int32_t)SC_DEFAULT_SEAL_CPA, C = (int32_t)SC_DEFAULT_CONTACT_CPA;
    const int32_t EV = SC_N_CH >= 4u ? 2000 : 4000;
    t_frame_t f;
    uint8_t p[16];
    int32_t g[SC_N_CH];
    uint8_t i;

    t_reset();
    CHECK(run_until_tared(1000));
    expect_thresholds(SC_DEFAULT_CONTACT_CPA, SC_DEFAULT_SEAL_CPA);

    /* exactly at the contact threshold (chips at 101325 Pa, tare shifted) */
    tare4(r + C, r, r, r);
    t_sample(&f, 10);
    for (i = 0; i < SC_N_CH; i++) {
        g[i] = sc_get_i32(&f.payload[SC_RECORD_OFF_GAUGE_CPA + 4 * i]);
        CHECK_EQ(g[i], i == 0 ? -C : 0);
    }
    CHECK_EQ(f.payload[SC_RECORD_OFF_CUP], SC_STATE_CONTACT);
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_STATUS]), 0);
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_EQ1]), sc_eq1_predict(g, SC_DEADBAND_DEFAULT_CPA));
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_MLP]), sc_mlp_predict(g));
    CHECK(sc_get_u16(&f.payload[SC_RECORD_OFF_EQ1]) != SC_NO_ANGLE_CDEG);
    tare4(r + C - 1, r, r, r);
    t_sample(&f, 11);
    CHECK_EQ(f.payload[SC_RECORD_OFF_CUP], SC_STATE_FREE);
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_STATUS]), SC_ST_NO_ANGLE);
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_EQ1]), SC_NO_ANGLE_CDEG);
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_MLP]), SC_NO_ANGLE_CDEG);
    /* exactly at the seal threshold */
    tare4(r + S, r + S, r + S, r + S);
    t_sample(&f, 12);
    CHECK_EQ(f.payload[SC_RECORD_OFF_CUP], SC_STATE_SEALED);
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_STATUS]), SC_ST_NO_ANGLE);
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_MLP]), SC_NO_ANGLE_CDEG);
    tare4(r + S, r + S - 1, r + S, r + S);
    t_sample(&f, 13);
    {
        /* 15 kPa of vacuum is far beyond the calibrated inputs: the MLP still answers,
         * and the cup byte flags it out of its envelope, as the core does */
        int32_t go[SC_N_CH];
        uint8_t fl = 0;
        fill4(go, -S, -S + 1, -S, -S);
        CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_MLP]), sc_mlp_predict_flags(go, &fl));
        CHECK(fl != 0u);
        CHECK_EQ(f.payload[SC_RECORD_OFF_CUP], SC_STATE_CONTACT | SC_CUP_MLP_OUT_OF_ENVELOPE);
    }
    /* in contact with eq. 1 balanced: DEADBAND, the MLP still answers (every chamber at
     * the same vacuum, 20 Pa, 40 Pa for 3 chambers: the sum above the contact threshold) */
    tare4(r + EV, r + EV, r + EV, r + EV);
    t_sample(&f, 14);
    CHECK_EQ(f.payload[SC_RECORD_OFF_CUP], SC_STATE_CONTACT);
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_STATUS]), SC_ST_DEADBAND);
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_EQ1]), SC_NO_ANGLE_CDEG);
    fill(g, -EV);
    CHECK_EQ(sc_get_u16(&f.payload[SC_RECORD_OFF_MLP]), sc_mlp_predict(g));
    CHECK(sc_get_u16(&f.payload[SC_RECORD_OFF_MLP]) != SC_NO_ANGLE_CDEG);

    /* the extended text line names the state in field 8, the envelope flag in field 9 */
    t_out_clear();
    t_feed_str("es");
    t_run_ms(30);
    CHECK(last_line_state("contact 0\r\n"));
    tare4(r + S, r + S, r + S, r + S);
    t_out_clear();
    t_run_ms(30);
    CHECK(last_line_state("sealed 0\r\n"));
    tare4(r, r, r, r);
    t_out_clear();
    t_run_ms(30);
    CHECK(last_line_state("free 0\r\n"));
    sim_bus_set_fault(SC_N_CH - 1u, SC_FAULT_NACK);
    t_out_clear();
    t_run_ms(30);
    CHECK(last_line_state("unknown 0\r\n"));
    sim_bus_set_fault(SC_FAULT_TARGET_ALL, SC_FAULT_NONE);
    t_feed_str("ie");
    t_run_ms(20);

    /* SET_THRESHOLDS: set, read back, INFO, used by the classification */
    sc_put_u32(&p[0], 1u);
    sc_put_u32(&p[4], SC_THRESHOLD_MAX_CPA);
    thresholds(p, 8, &f);
    CHECK(f.cmd == (SC_CMD_SET_THRESHOLDS | SC_REPLY_FLAG) && f.len == 8 &&
          sc_get_u32(&f.payload[0]) == 1u && sc_get_u32(&f.payload[4]) == SC_THRESHOLD_MAX_CPA);
    expect_thresholds(1u, SC_THRESHOLD_MAX_CPA);
    info(&f);
    CHECK_EQ(sc_get_u32(&f.payload[SC_INFO_OFF_CONTACT_CPA]), 1u);
    CHECK_EQ(sc_get_u32(&f.payload[SC_INFO_OFF_SEAL_CPA]), SC_THRESHOLD_MAX_CPA);
    tare4(r + 1, r, r, r); /* a TARE keeps the thresholds */
    expect_thresholds(1u, SC_THRESHOLD_MAX_CPA);
    t_sample(&f, 15);
    CHECK_EQ(f.payload[SC_RECORD_OFF_CUP], SC_STATE_CONTACT);
    sc_put_u32(&p[0], 2u);
    sc_put_u32(&p[4], 1u);
    thresholds(p, 8, &f);
    t_sample(&f, 16);
    CHECK_EQ(f.payload[SC_RECORD_OFF_CUP], SC_STATE_FREE);
    tare4(r + 1, r + 1, r + 1, r + 1);
    t_sample(&f, 17);
    CHECK_EQ(f.payload[SC_RECORD_OFF_CUP], SC_STATE_SEALED);

    /* malformed payloads: nothing changes */
    {
        static const size_t lens[] = {1, 4, 7, 9, 16};
        static const uint32_t bad[][2] = {
            {0u, 1500000u}, {8000u, 0u}, {17236894u, 1500000u}, {8000u, 17236894u},
            {0xFFFFFFFFu, 1u}, {1u, 0x80000000u}, {0u, 0u}};
        uint8_t big[16];
        size_t k;
        memset(big, 0x11, sizeof big);
        for (k = 0; k < sizeof lens / sizeof lens[0]; k++) {
            thresholds(big, lens[k], &f);
            CHECK(f.cmd == SC_CMD_ERROR && f.seq == 92 && f.payload[0] == SC_ERR_BAD_LENGTH &&
                  f.payload[1] == SC_CMD_SET_THRESHOLDS);
        }
        for (k = 0; k < sizeof bad / sizeof bad[0]; k++) {
            sc_put_u32(&p[0], bad[k][0]);
            sc_put_u32(&p[4], bad[k][1]);
            thresholds(p, 8, &f);
            CHECK(f.cmd == SC_CMD_ERROR && f.seq == 92 && f.payload[0] == SC_ERR_BAD_VALUE &&
                  f.payload[1] == SC_CMD_SET_THRESHOLDS);
        }
        expect_thresholds(2u, 1u);
    }
    /* reset restores the defaults */
    t_reset();
    expect_thresholds(SC_DEFAULT_CONTACT_CPA, SC_DEFAULT_SEAL_CPA);
}

static void send_tare_all(uint8_t seq, int32_t t)
{
    uint8_t p[SC_TARE_VALUES_LEN], i;
    for (i = 0; i < SC_N_CH; i++) {
        sc_put_i32(&p[4 * i], t);
    }
    t_send(SC_CMD_TARE, seq, p, sizeof p);
}

static void test_record_byte(void)
{
    /* bits 2..7 of the cup-state byte are 0 in every record of a stream that
     * crosses all four states, and bits 0..1 follow the state */
    t_frame_t fr[200];
    size_t n, k, seen[4] = {0, 0, 0, 0};
    t_reset();
    set_all(8000000u, 8000000u, 8000000u, 8000000u); /* no automatic tare */
    t_out_clear();
    t_send(SC_CMD_STREAM_START, 1, NULL, 0);
    t_run_ms(60);                        /* unknown */
    send_tare_all(2, 8000000 + 4000);    /* N x 40 Pa: contact */
    t_run_ms(60);
    send_tare_all(3, 8000000 + 1600000); /* sealed */
    t_run_ms(60);
    send_tare_all(4, 8000000);           /* free */
    t_run_ms(60);
    t_send(SC_CMD_STREAM_STOP, 5, NULL, 0);
    t_run_ms(2);
    n = t_parse(fr, 200, NULL, NULL, 0);
    CHECK(n > 20u && n < 200u);
    for (k = 0; k < n; k++) {
        if (fr[k].cmd == SC_CMD_STREAM_DATA) {
            CHECK_EQ(fr[k].payload[SC_RECORD_OFF_CUP] & 0xF8u, 0);
            CHECK(!(fr[k].payload[SC_RECORD_OFF_CUP] & SC_CUP_MLP_OUT_OF_ENVELOPE) ||
                  (fr[k].payload[SC_RECORD_OFF_CUP] & SC_STATE_MASK) == SC_STATE_CONTACT);
            seen[fr[k].payload[SC_RECORD_OFF_CUP] & 3u]++;
        }
    }
    for (k = 0; k < 4; k++) {
        CHECK(seen[k] >= 5u);
    }
}

void test_cupstate(void)
{
    test_classify_edges();
    test_plausible_edges();
    test_auto_tare();
    test_states_and_thresholds();
    test_record_byte();
}

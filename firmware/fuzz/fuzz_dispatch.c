/*
 * libFuzzer target: the command dispatcher, with the application running
 * (sensor cycles over the host port's simulated PCA9546A / PCA9548A + N MPRLS bus,
 * deferred replies, streams, tare, faults), on a virtual clock that starts
 * 256 ms before hal_millis() wraps.
 *
 * Input: a sequence of records
 *   [sel] [seq] [len] [flags] [len bytes]
 *   sel < 0xE0: cmd = sel % 15 (0 and 14 are unknown commands); else cmd = sel,
 *     except 0xF0..0xFF: "line noise": the len bytes go to the receiver as
 *     text/garbage (0x01 replaced by 0x02, so no frame starts);
 *   flags bits 0..1: how the request enters: 0 sc_dispatch (raw frame, good
 *     CRC), 1 sc_dispatch_cmd, 2 the receiver (COBS-encoded bytes),
 *     3 a corrupted raw frame (bad CRC, bad sync or too short);
 *   flags bits 2..7: milliseconds of app_poll() to run afterwards.
 * The payload is copied into a heap block of exactly len bytes, so any read
 * past it is an ASan error: no command reads memory it was not given.
 *
 * Invariants checked on every output (beyond fz_take_output):
 *  - exactly one immediate reply per request, with its seq, except a SAMPLE /
 *    averaging TARE that became pending; the error code is the one an
 *    independent model of docs/protocol.md predicts (lengths, ranges, BUSY);
 *  - PING echoes, PREDICT / TRACE equal the C core on the request's vectors,
 *    SET_* replies echo what is in force, INFO's counters equal the model's;
 *  - every sample record (SAMPLE, STREAM_DATA) of a cycle during which the
 *    simulated faults did not change is exactly what the faults and
 *    pressures at its start imply: which chambers are valid, which reason
 *    bits, the pressures (no stale value), gauge = p - tare, the angles of
 *    those gauges, and the error counters moved by exactly that cycle's
 *    failures; every record's cup state is the one the thresholds in force
 *    give (an independent copy of the rule), angles only in CONTACT;
 *  - the automatic tare: taken only as the mean of 8 all-valid cycles that
 *    passed the plausibility rule, flagged AUTO_TARE until an explicit tare;
 *  - STREAM_DATA seq has no gaps, cycle steps by the decimation, none after
 *    STREAM_STOP, whose count matches; SAMPLE is served by a later cycle;
 *  - at the end, with faults cleared, every pending reply arrives within
 *    3.5 s, a SAMPLE shows all chambers recovered, and a PING is answered.
 */
#include <stdlib.h>
#include <string.h>

#include "app.h"
#include "app_state.h"
#include "dispatch.h"
#include "fuzz_common.h"
#include "mprls.h"
#include "sensors.h"
#include "sim_bus.h"
#include "smartcup.h"

static fz_frame_t frames[FZ_MAX_FRAMES];

typedef struct {
    uint8_t mux;
    uint8_t sens[SC_N_CH];  /* the fault of chamber i's MPRLS */
    uint32_t p[SC_N_CH];    /* the pressure of chamber i's MPRLS */
    uint8_t port[SC_N_CH];  /* the firmware's mux port of chamber i (SET_MUX) */
} simstate_t;

/* The chips of the image's cup: chamber i's MPRLS on mux port chip_port[i] (the model's
 * channel map) of a PCA9546A if N <= 4 and every port is below 4, else a PCA9548A. SET_MUX
 * moves the ports the firmware selects, never the chips. */
static const uint8_t chip_port[SC_N_CH] = SC_MODEL_CHANNEL_MAP_INIT;

static unsigned chip_mux_ports(void)
{
    unsigned i;
    for (i = 0; i < SC_N_CH; i++) {
        if (SC_N_CH > 4u || chip_port[i] >= 4u) {
            return SC_MUX_PORTS_PCA9548A;
        }
    }
    return SC_MUX_PORTS_PCA9546A;
}

static struct {
    simstate_t sim;
    /* counters */
    uint32_t frames_ok, crc_errors, framing_errors, oversize, unknown_cmd, bad_length, garbage;
    /* current cycle */
    uint32_t cyc_no;
    int cyc_clean;
    simstate_t cyc_sim;
    sc_counters_t cyc_cnt;
    /* streams and deferred replies */
    int stream_on;
    uint32_t stream_seq, stream_sent, stream_last_cycle;
    uint8_t stream_decim;
    int sample_pending;
    uint8_t sample_seq;
    uint32_t sample_after;
    int tare_pending; /* binary averaging TARE awaiting its reply */
    /* the automatic tare's window as the model sees it */
    unsigned auto_got;
    int auto_unknown; /* a cycle of the window ran while the faults changed */
    uint32_t auto_sum[SC_N_CH];
    uint8_t tare_seq;
    /* last record seen by the final recovery check */
    int got_sample;
    fz_record_t last_sample;
} m;

static uint16_t trace_total(void)
{
    sc_model_info_t mi;
    memset(&mi, 0, sizeof mi);
    sc_model_info(&mi);
    return mi.trace_len;
}

static uint16_t le16(const uint8_t *p)
{
    return (uint16_t)(p[0] | (p[1] << 8));
}

static uint32_t le32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

static int32_t lei32(const uint8_t *p)
{
    return (int32_t)le32(p);
}

static int fault_valid(uint8_t target, uint8_t fault)
{
    if (fault > SC_FAULT_MAX) {
        return 0;
    }
    if (target < SC_N_CH) {
        return 1;
    }
    if (target == SC_FAULT_TARGET_MUX) {
        return fault == SC_FAULT_NONE || fault == SC_FAULT_NACK || fault == SC_FAULT_BUS_ERROR;
    }
    return target == SC_FAULT_TARGET_ALL && fault == SC_FAULT_NONE;
}

/* The error code docs/protocol.md prescribes (0: success or deferred). */
static uint8_t expected_code(uint8_t cmd, const uint8_t *p, size_t len)
{
    size_t i;
    if (len > SC_MAX_PAYLOAD) {
        return SC_ERR_OVERSIZE;
    }
    switch (cmd) {
    case SC_CMD_PING:
        return 0;
    case SC_CMD_INFO:
    case SC_CMD_SELFTEST:
    case SC_CMD_STREAM_STOP:
        return len == 0u ? 0 : SC_ERR_BAD_LENGTH;
    case SC_CMD_TARE:
        if (len != 0u && len != SC_TARE_AVERAGE_LEN && len != SC_TARE_VALUES_LEN) {
            return SC_ERR_BAD_LENGTH;
        }
        if (app_state()->tare_pending) {
            return SC_ERR_BUSY;
        }
        if (len == SC_TARE_VALUES_LEN) {
            for (i = 0; i < SC_N_CH; i++) {
                int32_t t = lei32(p + SC_TARE_VALUES_OFF_TARE_CPA + 4 * i);
                if (t < 0 || t > SC_TARE_MAX_CPA) {
                    return SC_ERR_BAD_VALUE;
                }
            }
        }
        if (len == SC_TARE_AVERAGE_LEN &&
            (p[SC_TARE_AVERAGE_OFF_N] == 0u || p[SC_TARE_AVERAGE_OFF_N] > SC_TARE_MAX_N)) {
            return SC_ERR_BAD_VALUE;
        }
        return 0;
    case SC_CMD_PREDICT:
        if (len < SC_PREDICT_REQUEST_LEN) {
            return SC_ERR_BAD_LENGTH;
        }
        if (p[SC_PREDICT_REQUEST_OFF_N] == 0u || p[SC_PREDICT_REQUEST_OFF_N] > SC_PREDICT_MAX) {
            return SC_ERR_BAD_VALUE;
        }
        return len == SC_PREDICT_REQUEST_LEN + SC_PREDICT_VECTOR_LEN * p[SC_PREDICT_REQUEST_OFF_N]
                   ? 0
                   : SC_ERR_BAD_LENGTH;
    case SC_CMD_SAMPLE:
        if (len != 0u) {
            return SC_ERR_BAD_LENGTH;
        }
        return m.sample_pending ? SC_ERR_BUSY : 0;
    case SC_CMD_SET_SIM_PRESSURE:
        return len == SC_SET_SIM_PRESSURE_LEN ? 0 : SC_ERR_BAD_LENGTH;
    case SC_CMD_SET_FAULT:
        if (len != SC_SET_FAULT_LEN) {
            return SC_ERR_BAD_LENGTH;
        }
        return fault_valid(p[SC_SET_FAULT_OFF_TARGET], p[SC_SET_FAULT_OFF_FAULT]) ? 0
                                                                              : SC_ERR_BAD_VALUE;
    case SC_CMD_STREAM_START:
        if (len != 0u && len != SC_STREAM_START_LEN) {
            return SC_ERR_BAD_LENGTH;
        }
        return (len == SC_STREAM_START_LEN && p[SC_STREAM_START_OFF_DECIMATION] == 0u)
                   ? SC_ERR_BAD_VALUE
                   : 0;
    case SC_CMD_TRACE:
        if (len != SC_TRACE_REQUEST_LEN) {
            return SC_ERR_BAD_LENGTH;
        }
        return (uint16_t)(p[SC_TRACE_REQUEST_OFF_OFFSET] | (p[SC_TRACE_REQUEST_OFF_OFFSET + 1] << 8)) >=
                       trace_total()
                   ? SC_ERR_BAD_VALUE
                   : 0;
    case SC_CMD_SET_DEADBAND:
        if (len != SC_SET_DEADBAND_LEN) {
            return SC_ERR_BAD_LENGTH;
        }
        return le32(p + SC_SET_DEADBAND_OFF_DEADBAND_CPA) > SC_DEADBAND_MAX_CPA ? SC_ERR_BAD_VALUE : 0;
    case SC_CMD_SET_RATE:
        if (len != 0u && len != SC_SET_RATE_LEN) {
            return SC_ERR_BAD_LENGTH;
        }
        return (len == SC_SET_RATE_LEN && le16(p + SC_SET_RATE_OFF_HZ) > SC_SAMPLE_HZ_MAX)
                   ? SC_ERR_BAD_VALUE
                   : 0;
    case SC_CMD_SET_MUX:
        if (len != 0u && len != SC_SET_MUX_LEN) {
            return SC_ERR_BAD_LENGTH;
        }
        if (len == SC_SET_MUX_LEN) {
            unsigned k, seen = 0;
            if (p[SC_SET_MUX_OFF_PORTS] != SC_MUX_PORTS_PCA9546A && p[SC_SET_MUX_OFF_PORTS] != SC_MUX_PORTS_PCA9548A) {
                return SC_ERR_BAD_VALUE;
            }
            for (k = 0; k < SC_N_CH; k++) {
                if (p[SC_SET_MUX_OFF_PORT + k] >= p[SC_SET_MUX_OFF_PORTS] || (seen & (1u << p[SC_SET_MUX_OFF_PORT + k]))) {
                    return SC_ERR_BAD_VALUE;
                }
                seen |= 1u << p[SC_SET_MUX_OFF_PORT + k];
            }
        }
        return 0;
    case SC_CMD_POLICY_STEP:
        /* the fuzz image carries no search policy (src/app/sc_policy.c without one) */
        return (len != 0u && len != SC_POLICY_STEP_REQUEST_LEN) ? SC_ERR_BAD_LENGTH
                                                                  : SC_ERR_NO_POLICY;
    case SC_CMD_SET_THRESHOLDS:
        if (len != 0u && len != SC_SET_THRESHOLDS_LEN) {
            return SC_ERR_BAD_LENGTH;
        }
        if (len == SC_SET_THRESHOLDS_LEN &&
            (le32(p + SC_SET_THRESHOLDS_OFF_CONTACT_CPA) < SC_THRESHOLD_MIN_CPA ||
             le32(p + SC_SET_THRESHOLDS_OFF_CONTACT_CPA) > SC_THRESHOLD_MAX_CPA ||
             le32(p + SC_SET_THRESHOLDS_OFF_SEAL_CPA) < SC_THRESHOLD_MIN_CPA ||
             le32(p + SC_SET_THRESHOLDS_OFF_SEAL_CPA) > SC_THRESHOLD_MAX_CPA)) {
            return SC_ERR_BAD_VALUE;
        }
        return 0;
    default:
        return SC_ERR_UNKNOWN_CMD;
    }
}

static void count_code(uint8_t code)
{
    switch (code) {
    case SC_ERR_BAD_LENGTH:
        m.bad_length++;
        break;
    case SC_ERR_UNKNOWN_CMD:
        m.unknown_cmd++;
        break;
    case SC_ERR_OVERSIZE:
        m.oversize++;
        break;
    case SC_ERR_BAD_CRC:
        m.crc_errors++;
        break;
    case SC_ERR_BAD_COBS:
    case SC_ERR_TOO_SHORT:
    case SC_ERR_BAD_SYNC:
        m.framing_errors++;
        break;
    default:
        break;
    }
}

static void count_error(const fz_frame_t *f)
{
    if (f->cmd == SC_CMD_ERROR) {
        count_code(f->payload[0]);
    }
}

static void check_counters(const sc_counters_t *c)
{
    FZ_ASSERT(c->frames_ok == m.frames_ok, "counter frames_ok");
    FZ_ASSERT(c->crc_errors == m.crc_errors, "counter crc_errors");
    FZ_ASSERT(c->framing_errors == m.framing_errors, "counter framing_errors");
    FZ_ASSERT(c->oversize == m.oversize, "counter oversize");
    FZ_ASSERT(c->unknown_cmd == m.unknown_cmd, "counter unknown_cmd");
    FZ_ASSERT(c->bad_length == m.bad_length, "counter bad_length");
    FZ_ASSERT(c->garbage == m.garbage, "counter garbage");
    FZ_ASSERT(c->rx_timeouts == 0u, "counter rx_timeouts without a pause");
}

/* What the cycle's start state implies for chamber i: SC_ST_* reason bits
 * (0: valid) and the pressure. */
static uint16_t expect_chamber(const simstate_t *s, unsigned c, uint32_t *p)
{
    /* the firmware reads chamber c on port[c]: the MPRLS of the chamber whose chip is on
     * that port, if the chips' switch has that port (chip_port, chip_mux_ports) */
    unsigned q = s->port[c], i = SC_N_CH, j;
    uint32_t counts;
    uint16_t bits = 0;
    *p = 0;
    for (j = 0; j < SC_N_CH; j++) {
        if (chip_port[j] == q && q < chip_mux_ports()) {
            i = j;
        }
    }
    if (s->mux != SC_FAULT_NONE) {
        return SC_ST_MUX_NACK;
    }
    if (i == SC_N_CH) {
        return SC_ST_SENSOR_NACK;
    }
    counts = sim_counts_from_cpa(s->p[i]);
    switch (s->sens[i]) {
    case SC_FAULT_NACK:
    case SC_FAULT_BUS_ERROR:
        return SC_ST_SENSOR_NACK;
    case SC_FAULT_BUSY_FOREVER:
        return SC_ST_BUSY_TIMEOUT;
    case SC_FAULT_INTEGRITY:
        bits = SC_ST_INTEGRITY;
        break;
    case SC_FAULT_SATURATION:
        bits = SC_ST_SATURATION;
        break;
    case SC_FAULT_NOT_POWERED:
        bits = SC_ST_NOT_POWERED;
        break;
    default:
        break;
    }
    if (counts < MPRLS_COUNTS_MIN || counts > MPRLS_COUNTS_MAX) {
        bits |= SC_ST_OUT_OF_RANGE;
    }
    if (!bits) {
        *p = mprls_counts_to_cpa(counts);
    }
    return bits;
}

typedef struct {
    int tared, auto_tared;
    int32_t tare[SC_N_CH];
    uint32_t deadband, contact, seal;
} pre_t;

/* The cup-state rule of docs/protocol.md, written again from the text. */
static unsigned model_state(const fz_record_t *r, const pre_t *pre)
{
    int64_t sum = 0;
    int sealed = 1;
    unsigned i;
    if (!pre->tared || r->valid != SC_ALL_VALID) {
        return SC_STATE_UNKNOWN;
    }
    for (i = 0; i < SC_N_CH; i++) {
        int64_t vac = -(int64_t)r->g[i];
        sum += vac;
        if (vac < (int64_t)pre->seal) {
            sealed = 0;
        }
    }
    if (sealed) {
        return SC_STATE_SEALED;
    }
    return sum >= (int64_t)pre->contact ? SC_STATE_CONTACT : SC_STATE_FREE;
}

static void check_record(const fz_record_t *r, const pre_t *pre)
{
    unsigned i;
    uint16_t clamp = 0;
    FZ_ASSERT(r->cycle == m.cyc_no && r->cycle == sc_app_cycles_started(app_state()),
              "record of a cycle other than the one just completed");
    FZ_ASSERT(r->t_ms == fz_now, "record timestamp is not the end of its cycle");
    FZ_ASSERT(((r->status & SC_ST_NOT_TARED) != 0u) == !pre->tared, "NOT_TARED wrong");
    FZ_ASSERT(((r->status & SC_ST_AUTO_TARE) != 0u) == (pre->tared && pre->auto_tared),
              "AUTO_TARE wrong");
    if (m.cyc_clean) {
        uint16_t why = 0;
        uint8_t valid = 0;
        uint32_t i2c = 0, busy = 0, stat = 0;
        for (i = 0; i < SC_N_CH; i++) {
            uint32_t p;
            uint16_t b = expect_chamber(&m.cyc_sim, i, &p);
            why |= b;
            if (!b) {
                valid |= (uint8_t)(1u << i);
                FZ_ASSERT(r->p[i] == p, "fresh pressure differs from the simulated one (stale?)");
            } else if (b == SC_ST_BUSY_TIMEOUT) {
                busy++;
            } else if (b == SC_ST_SENSOR_NACK || b == SC_ST_MUX_NACK) {
                i2c++;
                FZ_ASSERT(r->raw_status[i] == 0xFFu, "status byte reported for an unread chamber");
            } else {
                stat++;
            }
        }
        FZ_ASSERT(r->valid == valid, "valid mask differs from the injected faults");
        FZ_ASSERT((r->status & 0x07F0u) == why, "reason bits differ from the injected faults");
        FZ_ASSERT(app_state()->counters.i2c_errors - m.cyc_cnt.i2c_errors == i2c, "i2c error counter");
        FZ_ASSERT(app_state()->counters.busy_timeouts - m.cyc_cnt.busy_timeouts == busy,
                  "busy timeout counter");
        FZ_ASSERT(app_state()->counters.status_errors - m.cyc_cnt.status_errors == stat,
                  "status error counter");
    }
    for (i = 0; i < SC_N_CH; i++) {
        if (pre->tared && (r->valid & (1u << i))) {
            int32_t g = (int32_t)r->p[i] - pre->tare[i];
            FZ_ASSERT(r->g[i] == g, "gauge is not p - tare");
            if (g > SC_P_MAX_CPA || g < -SC_P_MAX_CPA) {
                clamp = SC_ST_CLAMPED;
            }
        }
    }
    FZ_ASSERT((r->status & SC_ST_CLAMPED) == clamp, "CLAMPED wrong");
    FZ_ASSERT((r->cup & SC_STATE_MASK) == model_state(r, pre), "cup state differs from the rule");
    if ((r->cup & SC_STATE_MASK) == SC_STATE_CONTACT) {
        FZ_ASSERT(r->eq1 == sc_eq1_predict(r->g, pre->deadband), "eq1 is not of these gauges");
        uint8_t ooe = 0;
        FZ_ASSERT(r->mlp == sc_mlp_predict_flags(r->g, &ooe), "mlp is not of these gauges");
        FZ_ASSERT(((r->cup & SC_CUP_MLP_OUT_OF_ENVELOPE) != 0u) == (ooe != 0u),
                  "MLP_OUT_OF_ENVELOPE differs from the core's flags for these gauges");
    }
}

static void handle_async(const fz_frame_t *f, const pre_t *pre)
{
    fz_record_t r;
    if (f->cmd == SC_CMD_STREAM_DATA) {
        FZ_ASSERT(m.stream_on, "STREAM_DATA while the stream is off");
        FZ_ASSERT(f->seq == (uint8_t)m.stream_seq, "STREAM_DATA seq gap");
        fz_record(f->payload, &r);
        check_record(&r, pre);
        if (m.stream_seq > 0u) {
            FZ_ASSERT(r.cycle == m.stream_last_cycle + m.stream_decim,
                      "STREAM_DATA cycle does not step by the decimation");
        }
        m.stream_last_cycle = r.cycle;
        m.stream_seq++;
        m.stream_sent++;
    } else if (f->cmd == (SC_CMD_SAMPLE | SC_REPLY_FLAG)) {
        FZ_ASSERT(m.sample_pending && f->seq == m.sample_seq, "unexpected SAMPLE reply");
        fz_record(f->payload, &r);
        check_record(&r, pre);
        FZ_ASSERT(r.cycle > m.sample_after, "SAMPLE served by a cycle started before it");
        m.sample_pending = 0;
        m.got_sample = 1;
        m.last_sample = r;
    } else if (f->cmd == (SC_CMD_TARE | SC_REPLY_FLAG) ||
               (f->cmd == SC_CMD_ERROR && f->payload[0] == SC_ERR_SENSOR)) {
        unsigned i;
        FZ_ASSERT(m.tare_pending && f->seq == m.tare_seq, "unexpected TARE reply");
        m.tare_pending = 0;
        if (f->cmd == SC_CMD_ERROR) {
            FZ_ASSERT(f->payload[1] == SC_CMD_TARE, "SENSOR error not naming TARE");
        } else {
            FZ_ASSERT(app_state()->tared, "TARE reply but not tared");
            for (i = 0; i < SC_N_CH; i++) {
                FZ_ASSERT(lei32(f->payload + 4 * i) == app_state()->tare[i], "TARE reply value");
            }
        }
    } else {
        fz_fail("unsolicited frame that is no stream record or deferred reply");
    }
}

/* A cycle just completed while the automatic tare was collecting: the model
 * adds it to its own window (chambers and pressures from the faults and
 * pressures at the cycle's start) and predicts acceptance or refusal. */
static void auto_cycle_done(void)
{
    uint32_t p[SC_N_CH];
    uint8_t valid = 0;
    unsigned i;
    int32_t mean[SC_N_CH], lo, hi;
    int ok;
    if (!m.cyc_clean) {
        m.auto_unknown = 1;
    }
    for (i = 0; i < SC_N_CH; i++) {
        if (!expect_chamber(&m.cyc_sim, i, &p[i])) {
            valid |= (uint8_t)(1u << i);
        }
    }
    if (m.auto_unknown) {
        FZ_ASSERT(!app_state()->tared || app_state()->auto_tared, "a tare appeared, not flagged AUTO");
        return; /* the window's alignment is not known any more */
    }
    if (valid != SC_ALL_VALID) {
        FZ_ASSERT(!app_state()->tared, "automatic tare taken on a cycle with an invalid chamber");
        return;
    }
    for (i = 0; i < SC_N_CH; i++) {
        m.auto_sum[i] += p[i];
    }
    if (++m.auto_got < 8u) {
        FZ_ASSERT(!app_state()->tared, "automatic tare of a short window");
        return;
    }
    ok = 1;
    for (i = 0; i < SC_N_CH; i++) {
        mean[i] = (int32_t)((m.auto_sum[i] + 4u) / 8u);
        ok = ok && mean[i] >= 9000000 && mean[i] <= 10600000;
    }
    lo = hi = mean[0];
    for (i = 1; i < SC_N_CH; i++) {
        lo = mean[i] < lo ? mean[i] : lo;
        hi = mean[i] > hi ? mean[i] : hi;
    }
    ok = ok && hi - lo <= 300000;
    FZ_ASSERT(app_state()->tared == ok, "automatic tare accepted/refused against the rule");
    if (ok) {
        FZ_ASSERT(app_state()->auto_tared, "automatic tare not flagged");
        for (i = 0; i < SC_N_CH; i++) {
            FZ_ASSERT(app_state()->tare[i] == mean[i], "automatic tare is not the window's mean");
        }
    }
    m.auto_got = 0;
    memset(m.auto_sum, 0, sizeof m.auto_sum);
}

static void poll_ms(unsigned ms)
{
    unsigned k;
    for (k = 0; k < ms; k++) {
        pre_t pre;
        size_t nf, j;
        uint32_t started = sc_app_cycles_started(app_state());
        sc_counters_t before = app_state()->counters;
        unsigned i;
        int was_busy = sc_sensors_busy(&app_state()->sensors), auto_on = !app_state()->tared && !app_state()->tare_pending;
        pre.tared = app_state()->tared;
        pre.auto_tared = app_state()->auto_tared;
        for (i = 0; i < SC_N_CH; i++) {
            pre.tare[i] = app_state()->tare[i];
        }
        pre.deadband = app_state()->deadband_cpa;
        pre.contact = app_state()->contact_cpa;
        pre.seal = app_state()->seal_cpa;
        fz_now += 1u;
        app_poll();
        if (!auto_on) {
            m.auto_got = 0;
            m.auto_unknown = 0;
            memset(m.auto_sum, 0, sizeof m.auto_sum);
        } else if (was_busy && !sc_sensors_busy(&app_state()->sensors)) {
            auto_cycle_done();
        }
        nf = fz_take_output(frames, FZ_MAX_FRAMES);
        for (j = 0; j < nf; j++) {
            handle_async(&frames[j], &pre);
        }
        if (sc_app_cycles_started(app_state()) != started) {
            FZ_ASSERT(sc_app_cycles_started(app_state()) == started + 1u, "cycle counter jumped");
            m.cyc_no = sc_app_cycles_started(app_state());
            m.cyc_clean = 1;
            m.cyc_sim = m.sim;
            m.cyc_cnt = before;
        }
    }
}

static void check_immediate(uint8_t cmd, uint8_t seq, const uint8_t *p, size_t len,
                            uint8_t code, size_t nf)
{
    const fz_frame_t *f = &frames[0];
    FZ_ASSERT(nf == 1u, "request did not get exactly one immediate reply");
    FZ_ASSERT(f->seq == seq, "reply seq");
    if (code) {
        FZ_ASSERT(f->cmd == SC_CMD_ERROR && f->len == SC_ERROR_LEN &&
                      f->payload[SC_ERROR_OFF_CODE] == code && f->payload[SC_ERROR_OFF_CMD] == cmd,
                  "error reply differs from the specification");
        return;
    }
    FZ_ASSERT(f->cmd == (cmd | SC_REPLY_FLAG), "success reply cmd");
    switch (cmd) {
    case SC_CMD_PING:
        FZ_ASSERT(fz_same_frame(f, cmd | SC_REPLY_FLAG, seq, p, len), "PING echo");
        break;
    case SC_CMD_INFO: {
        sc_counters_t c;
        FZ_ASSERT(f->len == SC_INFO_LEN, "INFO reply length");
        FZ_ASSERT(le32(f->payload + SC_INFO_OFF_CONTACT_CPA) == app_state()->contact_cpa &&
                      le32(f->payload + SC_INFO_OFF_SEAL_CPA) == app_state()->seal_cpa,
                  "INFO thresholds");
        FZ_ASSERT(((f->payload[SC_INFO_OFF_FLAGS] & SC_INFO_FLAG_AUTO_TARED) != 0u) ==
                      (app_state()->tared && app_state()->auto_tared),
                  "INFO auto-tare flag");
        const uint8_t *q = f->payload + SC_INFO_OFF_COUNTERS;
        c.frames_ok = le32(q);
        c.crc_errors = le32(q + 4);
        c.framing_errors = le32(q + 8);
        c.oversize = le32(q + 12);
        c.unknown_cmd = le32(q + 16);
        c.bad_length = le32(q + 20);
        c.garbage = le32(q + 24);
        c.rx_timeouts = le32(q + 28);
        check_counters(&c);
        FZ_ASSERT(le32(q + 32) == app_state()->counters.i2c_errors &&
                      le32(q + 36) == app_state()->counters.busy_timeouts &&
                      le32(q + 40) == app_state()->counters.status_errors,
                  "INFO sensor counters");
        FZ_ASSERT(le32(f->payload + SC_INFO_OFF_CYCLES) == sc_app_cycles_started(app_state()),
                  "INFO cycles");
        FZ_ASSERT(le32(f->payload + SC_INFO_OFF_UPTIME_MS) == fz_now, "INFO uptime");
        FZ_ASSERT(((f->payload[SC_INFO_OFF_FLAGS] & SC_INFO_FLAG_BINARY_STREAM) != 0u) ==
                      (m.stream_on != 0),
                  "INFO stream flag");
        FZ_ASSERT(le32(f->payload + SC_INFO_OFF_DEADBAND_CPA) == app_state()->deadband_cpa,
                  "INFO dead-band");
        break;
    }
    case SC_CMD_TARE: {
        unsigned i;
        FZ_ASSERT(len == SC_TARE_VALUES_LEN, "immediate TARE reply to an averaging request");
        FZ_ASSERT(f->len == SC_TARE_VALUES_LEN, "TARE reply length");
        for (i = 0; i < SC_N_CH; i++) {
            FZ_ASSERT(le32(f->payload + SC_TARE_VALUES_OFF_TARE_CPA + 4 * i) ==
                          le32(p + SC_TARE_VALUES_OFF_TARE_CPA + 4 * i),
                      "explicit TARE echo");
        }
        break;
    }
    case SC_CMD_PREDICT: {
        unsigned k, i;
        unsigned n = p[SC_PREDICT_REQUEST_OFF_N];
        FZ_ASSERT(f->payload[SC_PREDICT_REPLY_OFF_N] == n, "PREDICT count");
        FZ_ASSERT(f->len == SC_PREDICT_REPLY_LEN + SC_PREDICT_RESULT_LEN * n, "PREDICT reply length");
        for (k = 0; k < n; k++) {
            int32_t g[SC_N_CH];
            const uint8_t *o = f->payload + SC_PREDICT_REPLY_LEN + SC_PREDICT_RESULT_LEN * k;
            const uint8_t *v = p + SC_PREDICT_REQUEST_LEN + SC_PREDICT_VECTOR_LEN * k;
            for (i = 0; i < SC_N_CH; i++) {
                g[i] = lei32(v + SC_PREDICT_VECTOR_OFF_G_CPA + 4 * i);
            }
            FZ_ASSERT((uint16_t)(o[SC_PREDICT_RESULT_OFF_EQ1] | (o[SC_PREDICT_RESULT_OFF_EQ1 + 1] << 8)) ==
                          sc_eq1_predict(g, app_state()->deadband_cpa),
                      "PREDICT eq1");
            FZ_ASSERT((uint16_t)(o[SC_PREDICT_RESULT_OFF_MLP] | (o[SC_PREDICT_RESULT_OFF_MLP + 1] << 8)) ==
                          sc_mlp_predict(g),
                      "PREDICT mlp");
        }
        break;
    }
    case SC_CMD_TRACE: {
        const uint8_t *h = f->payload;
        unsigned total = (unsigned)(h[SC_TRACE_REPLY_OFF_TOTAL] | (h[SC_TRACE_REPLY_OFF_TOTAL + 1] << 8)), i;
        unsigned off = (unsigned)(h[SC_TRACE_REPLY_OFF_OFFSET] | (h[SC_TRACE_REPLY_OFF_OFFSET + 1] << 8));
        unsigned count = h[SC_TRACE_REPLY_OFF_COUNT];
        int32_t g[SC_N_CH];
        FZ_ASSERT(total == trace_total() &&
                      off == (unsigned)(p[SC_TRACE_REQUEST_OFF_OFFSET] |
                                        (p[SC_TRACE_REQUEST_OFF_OFFSET + 1] << 8)),
                  "TRACE header");
        FZ_ASSERT(count >= 1u && count <= SC_TRACE_WINDOW &&
                      f->len == SC_TRACE_REPLY_LEN + SC_TRACE_VALUE_LEN * count,
                  "TRACE reply length");
        for (i = 0; i < SC_N_CH; i++) {
            g[i] = lei32(p + SC_TRACE_REQUEST_OFF_G_CPA + 4 * i);
        }
        if (off + count == total) {
            FZ_ASSERT(lei32(h + SC_TRACE_REPLY_LEN + SC_TRACE_VALUE_LEN * (count - 1u) +
                            SC_TRACE_VALUE_OFF_VALUE) == (int32_t)sc_mlp_predict(g),
                      "TRACE angle differs from PREDICT");
        }
        break;
    }
    case SC_CMD_SET_DEADBAND:
        FZ_ASSERT(f->len == SC_SET_DEADBAND_LEN &&
                      le32(f->payload + SC_SET_DEADBAND_OFF_DEADBAND_CPA) ==
                          le32(p + SC_SET_DEADBAND_OFF_DEADBAND_CPA) &&
                      app_state()->deadband_cpa == le32(p + SC_SET_DEADBAND_OFF_DEADBAND_CPA),
                  "dead-band");
        break;
    case SC_CMD_SET_THRESHOLDS:
        FZ_ASSERT(f->len == SC_SET_THRESHOLDS_LEN, "SET_THRESHOLDS reply length");
        if (len == SC_SET_THRESHOLDS_LEN) {
            FZ_ASSERT(le32(f->payload + SC_SET_THRESHOLDS_OFF_CONTACT_CPA) ==
                              le32(p + SC_SET_THRESHOLDS_OFF_CONTACT_CPA) &&
                          le32(f->payload + SC_SET_THRESHOLDS_OFF_SEAL_CPA) ==
                              le32(p + SC_SET_THRESHOLDS_OFF_SEAL_CPA),
                      "SET_THRESHOLDS echo");
        }
        FZ_ASSERT(le32(f->payload + SC_SET_THRESHOLDS_OFF_CONTACT_CPA) == app_state()->contact_cpa &&
                      le32(f->payload + SC_SET_THRESHOLDS_OFF_SEAL_CPA) == app_state()->seal_cpa,
                  "SET_THRESHOLDS reply is not what is in force");
        break;
    case SC_CMD_STREAM_STOP:
        FZ_ASSERT(f->len == SC_STREAM_STOP_LEN &&
                      le32(f->payload + SC_STREAM_STOP_OFF_SENT) == m.stream_sent,
                  "STREAM_STOP count");
        break;
    case SC_CMD_SET_RATE:
        FZ_ASSERT(f->len == SC_SET_RATE_LEN &&
                      le16(f->payload + SC_SET_RATE_OFF_HZ) == app_state()->rate_hz &&
                      (len == 0u || memcmp(f->payload, p, SC_SET_RATE_LEN) == 0),
                  "SET_RATE reply is not what was set");
        break;
    case SC_CMD_SET_MUX:
        FZ_ASSERT(f->len == SC_SET_MUX_LEN && (len == 0u || memcmp(f->payload, p, SC_SET_MUX_LEN) == 0),
                  "SET_MUX reply is not what was set");
        break;
    default:
        break;
    }
}

/* The model's view of a successful command. */
static void apply_success(uint8_t cmd, const uint8_t *p, size_t len)
{
    unsigned i;
    switch (cmd) {
    case SC_CMD_SET_MUX:
        if (len == SC_SET_MUX_LEN) {
            /* in force from the next cycle (cyc_sim) */
            memcpy(m.sim.port, &p[SC_SET_MUX_OFF_PORT], SC_N_CH);
        }
        break;
    case SC_CMD_SET_FAULT:
        if (p[SC_SET_FAULT_OFF_TARGET] == SC_FAULT_TARGET_ALL) {
            m.sim.mux = 0;
            memset(m.sim.sens, 0, sizeof m.sim.sens);
        } else if (p[SC_SET_FAULT_OFF_TARGET] == SC_FAULT_TARGET_MUX) {
            m.sim.mux = p[SC_SET_FAULT_OFF_FAULT];
        } else {
            m.sim.sens[p[SC_SET_FAULT_OFF_TARGET]] = p[SC_SET_FAULT_OFF_FAULT];
        }
        if (sc_sensors_busy(&app_state()->sensors)) {
            m.cyc_clean = 0; /* the faults changed during this cycle */
        }
        break;
    case SC_CMD_SET_SIM_PRESSURE:
        for (i = 0; i < SC_N_CH; i++) {
            m.sim.p[i] = le32(p + SC_SET_SIM_PRESSURE_OFF_P_CPA + 4 * i);
        }
        break;
    case SC_CMD_STREAM_START:
        m.stream_on = 1;
        m.stream_seq = 0;
        m.stream_sent = 0;
        m.stream_decim = len == SC_STREAM_START_LEN ? p[SC_STREAM_START_OFF_DECIMATION] : 1u;
        break;
    case SC_CMD_STREAM_STOP:
        m.stream_on = 0;
        break;
    default:
        break;
    }
}

static void request(uint8_t cmd, uint8_t seq, const uint8_t *src, size_t len, unsigned how)
{
    uint8_t *p = (uint8_t *)malloc(len ? len : 1u);
    uint8_t code = 0;
    int was_sample = app_state()->sample_pending, was_tare = app_state()->tare_pending != 0;
    size_t nf;
    if (len) {
        memcpy(p, src, len);
    }
    if (how != 3u) {
        code = expected_code(cmd, p, len);
    }
    if (how == 0u || how == 3u) {
        size_t n = len + 5u;
        uint8_t *raw = (uint8_t *)malloc(n);
        uint16_t crc;
        raw[0] = 0;
        raw[1] = cmd;
        raw[2] = seq;
        if (len) {
            memcpy(raw + 3, p, len);
        }
        crc = fz_crc16(raw, n - 2u);
        raw[n - 2u] = (uint8_t)crc;
        raw[n - 1u] = (uint8_t)(crc >> 8);
        if (how == 3u) {
            switch (seq % 3u) {
            case 0:
                raw[n - 1u] ^= (uint8_t)(1u + (seq >> 2)); /* bad CRC */
                if (n > SC_MAX_RAW) {
                    code = SC_ERR_OVERSIZE;
                } else {
                    code = SC_ERR_BAD_CRC;
                }
                break;
            case 1:
                raw[0] = (uint8_t)(1u + (seq >> 2)); /* bad sync, CRC over it good */
                crc = fz_crc16(raw, n - 2u);
                raw[n - 2u] = (uint8_t)crc;
                raw[n - 1u] = (uint8_t)(crc >> 8);
                code = n > SC_MAX_RAW ? SC_ERR_OVERSIZE : SC_ERR_BAD_SYNC;
                break;
            default:
                n = len % 5u; /* too short */
                code = SC_ERR_TOO_SHORT;
                break;
            }
        } else if (n <= SC_MAX_RAW) {
            m.frames_ok++;
        }
        {
            uint8_t *exact = (uint8_t *)malloc(n ? n : 1u);
            memcpy(exact, raw, n);
            sc_dispatch(app_state(), exact, n);
            free(exact);
        }
        free(raw);
        if (n > SC_MAX_RAW) {
            code = SC_ERR_OVERSIZE;
        }
    } else if (how == 1u) {
        sc_dispatch_cmd(app_state(), cmd, seq, p, len);
    } else {
        static uint8_t wire[600];
        size_t wn = fz_encode_frame(cmd, seq, p, len, 0, wire), i;
        if (wn - 2u > SC_MAX_ENCODED) {
            code = SC_ERR_OVERSIZE;
        } else {
            m.frames_ok++;
        }
        for (i = 0; i < wn; i++) {
            app_rx_byte(wire[i], fz_now);
        }
    }
    nf = fz_take_output(frames, FZ_MAX_FRAMES);
    if (nf > 0u) {
        count_error(&frames[0]);
    }
    if ((how == 3u || (how != 1u && code == SC_ERR_OVERSIZE)) && app_state()->text_stream) {
        /* framing error while the text stream is on: counted, not answered */
        FZ_ASSERT(nf == 0u, "framing error answered while the text stream is on");
        count_code(code);
    } else if (how == 3u || (how != 1u && code == SC_ERR_OVERSIZE)) {
        /* framing error: seq 0, cmd 0 */
        FZ_ASSERT(nf == 1u && frames[0].cmd == SC_CMD_ERROR && frames[0].seq == 0u &&
                      frames[0].payload[0] == code && frames[0].payload[1] == 0u,
                  "corrupted frame: wrong framing error");
    } else if (!was_sample && app_state()->sample_pending) {
        FZ_ASSERT(cmd == SC_CMD_SAMPLE && code == 0u && nf == 0u, "SAMPLE deferral");
        m.sample_pending = 1;
        m.sample_seq = seq;
        m.sample_after = sc_app_cycles_started(app_state());
    } else if (!was_tare && app_state()->tare_pending) {
        FZ_ASSERT(cmd == SC_CMD_TARE && code == 0u && len <= 1u && nf == 0u, "TARE deferral");
        m.tare_pending = 1;
        m.tare_seq = seq;
    } else {
        check_immediate(cmd, seq, p, len, code, nf);
        if (code == 0u) {
            apply_success(cmd, p, len);
        }
    }
    check_counters(&app_state()->counters);
    free(p);
}

static void line_noise(const uint8_t *src, size_t len)
{
    size_t i;
    int was_tare = app_state()->tare_pending != 0;
    for (i = 0; i < len; i++) {
        uint8_t b = src[i] == 0x01u ? 0x02u : src[i];
        if (b != 0u && b != SC_TEXT_START && b != SC_TEXT_IDLE && b != SC_TEXT_TARE &&
            b != SC_TEXT_STATUS && b != SC_TEXT_EXTENDED && b != '\r' && b != '\n' && b != ' ') {
            m.garbage++;
        }
        app_rx_byte(b, fz_now);
    }
    FZ_ASSERT(fz_take_output(frames, FZ_MAX_FRAMES) == 0u, "line noise produced a frame");
    (void)was_tare;
    check_counters(&app_state()->counters);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    size_t pos = 0;
    unsigned i, k;
    uint8_t wire[64];
    size_t wn, nf;

    memset(&m, 0, sizeof m);
    for (i = 0; i < SC_N_CH; i++) {
        m.sim.p[i] = SIM_DEFAULT_P_CPA;
        m.sim.port[i] = chip_port[i];
    }
    fz_now = 0xFFFFFF00u;
    fz_out_len = 0;
    fz_in = NULL;
    sim_bus_reset();
    app_init();
    fz_take_output(frames, FZ_MAX_FRAMES);

    while (pos + 4u <= size) {
        uint8_t sel = data[pos], seq = data[pos + 1], flags = data[pos + 3];
        size_t len = data[pos + 2];
        pos += 4u;
        if (len > size - pos) {
            len = size - pos;
        }
        if (sel >= 0xF0u) {
            line_noise(data + pos, len);
        } else {
            uint8_t cmd = sel < 0xE0u ? (uint8_t)(sel % 15u) : sel;
            request(cmd, seq, data + pos, len, flags & 3u);
        }
        pos += len;
        poll_ms(flags >> 2);
    }

    /* Recovery and liveness: clear every fault, let pending replies arrive. */
    {
        static const uint8_t clear[2] = {SC_FAULT_TARGET_ALL, SC_FAULT_NONE};
        /* the default rate: at 1 Hz a TARE of 32 cycles would outlast the bound below */
        static const uint8_t rate[2] = {(uint8_t)SC_SAMPLE_HZ_DEFAULT, 0};
        request(SC_CMD_SET_FAULT, 0xF1u, clear, 2, 1);
        request(SC_CMD_SET_RATE, 0xF0u, rate, 2, 1);
    }
    for (k = 0; k < 3500u && (m.sample_pending || m.tare_pending); k++) {
        poll_ms(1);
    }
    FZ_ASSERT(!m.sample_pending && !m.tare_pending, "a deferred reply never came");
    m.got_sample = 0;
    request(SC_CMD_SAMPLE, 0xF2u, NULL, 0, 1);
    for (k = 0; k < 100u && !m.got_sample; k++) {
        poll_ms(1);
    }
    FZ_ASSERT(m.got_sample, "SAMPLE after clearing the faults never answered");
    if (m.cyc_clean) {
        uint8_t expect = 0;
        for (i = 0; i < SC_N_CH; i++) {
            uint32_t p;
            if (!expect_chamber(&m.sim, i, &p)) {
                expect |= (uint8_t)(1u << i);
            }
        }
        FZ_ASSERT(m.last_sample.valid == expect, "chambers did not recover after the faults cleared");
    }
    wn = fz_encode_frame(SC_CMD_PING, 0xF3u, (const uint8_t *)"ok", 2, 0, wire);
    for (i = 0; i < wn; i++) {
        app_rx_byte(wire[i], fz_now);
    }
    nf = fz_take_output(frames, FZ_MAX_FRAMES);
    FZ_ASSERT(nf == 1u && fz_same_frame(&frames[0], SC_CMD_PING | SC_REPLY_FLAG, 0xF3u,
                                        (const uint8_t *)"ok", 2),
              "final PING not answered");
    return 0;
}

/*
 * Command dispatcher (docs/protocol.md "Commands"). Every path sends exactly
 * one reply or registers a deferred one (SAMPLE, averaging TARE). No command
 * touches memory outside the state's fixed buffers: every length is checked
 * before any payload byte is read. Replies are built in the state's tx buffer.
 * Payloads are read and written by the spec's layouts (sc_proto.h:
 * SC_<LAYOUT>_LEN, SC_<LAYOUT>_OFF_<FIELD>); an i32/u32 array's element i sits
 * 4 * i bytes after its field's offset.
 */
#include <string.h>

#include "dispatch.h"

#include "app_core.h"
#include "hal.h"
#include "sc_bytes.h"
#include "sc_policy.h"
#include "sc_version.h"
#include "smartcup.h"

static void bad_length(sc_app_t *a, uint8_t seq, uint8_t cmd)
{
    a->counters.bad_length++;
    sc_send_error(&a->link, seq, SC_ERR_BAD_LENGTH, cmd);
}

static void do_info(sc_app_t *a, uint8_t seq)
{
    app_core_info_t ci;
    const char *name = hal_board_name();
    uint8_t i, flags = 0;
    memset(a->tx, 0, SC_INFO_LEN);
    app_core_info(&ci);
    a->tx[SC_INFO_OFF_PROTOCOL_VERSION] = SC_PROTO_VERSION;
    a->tx[SC_INFO_OFF_FIRMWARE_VERSION] = SC_FW_VERSION_MAJOR;
    a->tx[SC_INFO_OFF_FIRMWARE_VERSION + 1u] = SC_FW_VERSION_MINOR;
    a->tx[SC_INFO_OFF_FIRMWARE_VERSION + 2u] = SC_FW_VERSION_PATCH;
    memcpy(&a->tx[SC_INFO_OFF_CORE_VERSION], ci.core_version, 3);
    a->tx[SC_INFO_OFF_BOARD_ID] = hal_board_id();
    for (i = 0; i < 15u && name != NULL && name[i] != '\0'; i++) {
        a->tx[SC_INFO_OFF_BOARD_NAME + i] = (uint8_t)name[i];
    }
    memcpy(&a->tx[SC_INFO_OFF_MODEL_HASH], ci.hash, 8);
    a->tx[SC_INFO_OFF_FORMAT_VERSION] = ci.format_version;
    a->tx[SC_INFO_OFF_HEAD] = ci.head;
    a->tx[SC_INFO_OFF_N_LAYERS] = ci.n_layers;
    memcpy(&a->tx[SC_INFO_OFF_DIMS], ci.dims, 8);
    a->tx[SC_INFO_OFF_DIMS] = SC_N_CH; /* the chamber count: the MLP's inputs */
    if (a->tared) {
        flags |= SC_INFO_FLAG_TARED;
    }
    if (a->text_stream) {
        flags |= SC_INFO_FLAG_TEXT_STREAM;
    }
    if (a->bin_stream) {
        flags |= SC_INFO_FLAG_BINARY_STREAM;
    }
    /* Simulated sensor chips: the host and emulated boards (probing through
     * hal_sim_set_fault would change the fault state). */
    if (a->tx[SC_INFO_OFF_BOARD_ID] == SC_BOARD_HOST ||
        a->tx[SC_INFO_OFF_BOARD_ID] == SC_BOARD_EMU_ARM ||
        a->tx[SC_INFO_OFF_BOARD_ID] == SC_BOARD_EMU_AVR) {
        flags |= SC_INFO_FLAG_SIMULATED;
    }
    if (app_core_trace_supported()) {
        flags |= SC_INFO_FLAG_TRACE;
    }
    if (a->tared && a->auto_tared) {
        flags |= SC_INFO_FLAG_AUTO_TARED;
    }
    if (a->text_ext) {
        flags |= SC_INFO_FLAG_EXTENDED_TEXT;
    }
    a->tx[SC_INFO_OFF_FLAGS] = flags;
    sc_put_u16(&a->tx[SC_INFO_OFF_MAX_PAYLOAD], SC_MAX_PAYLOAD);
    sc_put_u16(&a->tx[SC_INFO_OFF_TRACE_LEN], ci.trace_len);
    a->tx[SC_INFO_OFF_N_TESTS] = ci.n_tests;
    sc_put_u32(&a->tx[SC_INFO_OFF_DEADBAND_CPA], a->deadband_cpa);
    for (i = 0; i < SC_N_CH; i++) {
        sc_put_i32(&a->tx[SC_INFO_OFF_TARE_CPA + 4u * i], a->tared ? a->tare[i] : 0);
    }
    sc_put_u32(&a->tx[SC_INFO_OFF_STACK_UNUSED], hal_stack_unused());
    sc_put_u32(&a->tx[SC_INFO_OFF_UPTIME_MS], hal_millis());
    sc_put_u32(&a->tx[SC_INFO_OFF_CYCLES], sc_app_cycles_started(a));
    sc_put_counters(&a->tx[SC_INFO_OFF_COUNTERS], &a->counters);
    sc_put_u32(&a->tx[SC_INFO_OFF_CONTACT_CPA], a->contact_cpa);
    sc_put_u32(&a->tx[SC_INFO_OFF_SEAL_CPA], a->seal_cpa);
    sc_put_u16(&a->tx[SC_INFO_OFF_SAMPLE_HZ], a->rate_hz);
    a->tx[SC_INFO_OFF_MUX_PORTS] = a->sensors.mux_ports;
    sc_put_u32(&a->tx[SC_INFO_OFF_MISSED_DEADLINES], a->missed);
    for (i = 0; i < SC_N_CH; i++) {
        a->tx[SC_INFO_OFF_MUX_PORT + i] = a->sensors.port_next[i];
    }
    sc_send_frame(&a->link, SC_CMD_INFO | SC_REPLY_FLAG, seq, a->tx, SC_INFO_LEN);
}

void sc_reply_tare(sc_app_t *a, uint8_t seq)
{
    uint8_t i;
    for (i = 0; i < SC_N_CH; i++) {
        sc_put_i32(&a->tx[SC_TARE_VALUES_OFF_TARE_CPA + 4u * i], a->tare[i]);
    }
    sc_send_frame(&a->link, SC_CMD_TARE | SC_REPLY_FLAG, seq, a->tx, SC_TARE_VALUES_LEN);
}

static void do_tare(sc_app_t *a, uint8_t seq, const uint8_t *p, size_t len)
{
    uint8_t i;
    if (len != 0u && len != SC_TARE_AVERAGE_LEN && len != SC_TARE_VALUES_LEN) {
        bad_length(a, seq, SC_CMD_TARE);
        return;
    }
    if (a->tare_pending) {
        sc_send_error(&a->link, seq, SC_ERR_BUSY, SC_CMD_TARE);
        return;
    }
    if (len == SC_TARE_VALUES_LEN) {
        int32_t t[SC_N_CH];
        for (i = 0; i < SC_N_CH; i++) {
            t[i] = sc_get_i32(&p[SC_TARE_VALUES_OFF_TARE_CPA + 4u * i]);
            if (t[i] < 0 || t[i] > SC_TARE_MAX_CPA) {
                sc_send_error(&a->link, seq, SC_ERR_BAD_VALUE, SC_CMD_TARE);
                return;
            }
        }
        for (i = 0; i < SC_N_CH; i++) {
            a->tare[i] = t[i];
        }
        a->tared = 1;
        a->auto_tared = 0;
        if (SC_POLICY_USABLE) {
            sc_policy_reset();
        }
        sc_reply_tare(a, seq);
        return;
    }
    if (len == SC_TARE_AVERAGE_LEN &&
        (p[SC_TARE_AVERAGE_OFF_N] == 0u || p[SC_TARE_AVERAGE_OFF_N] > SC_TARE_MAX_N)) {
        sc_send_error(&a->link, seq, SC_ERR_BAD_VALUE, SC_CMD_TARE);
        return;
    }
    sc_start_tare(a, len == SC_TARE_AVERAGE_LEN ? p[SC_TARE_AVERAGE_OFF_N]
                                                : (uint8_t)SC_TARE_DEFAULT_N,
                  SC_TARE_BINARY, seq);
}

void sc_start_tare(sc_app_t *a, uint8_t n, uint8_t how, uint8_t seq)
{
    a->tare_pending = how;
    a->tare_seq = seq;
    a->tare_n = n;
    a->tare_tries = 0;
    a->tare_after = sc_app_cycles_started(a);
    sc_app_tare_window_clear(a);
}

static void do_predict(sc_app_t *a, uint8_t seq, const uint8_t *p, size_t len)
{
    uint8_t n, k, i;
    if (len < SC_PREDICT_REQUEST_LEN) {
        bad_length(a, seq, SC_CMD_PREDICT);
        return;
    }
    n = p[SC_PREDICT_REQUEST_OFF_N];
    if (n == 0u || n > SC_PREDICT_MAX) {
        sc_send_error(&a->link, seq, SC_ERR_BAD_VALUE, SC_CMD_PREDICT);
        return;
    }
#ifndef SC_TEST_PREDICT_NO_LENGTH_CHECK /* mutant: PREDICT reads past its payload */
    if (len != SC_PREDICT_REQUEST_LEN + SC_PREDICT_VECTOR_LEN * (size_t)n) {
        bad_length(a, seq, SC_CMD_PREDICT);
        return;
    }
#endif
    a->tx[SC_PREDICT_REPLY_OFF_N] = n;
    for (k = 0; k < n; k++) {
        const uint8_t *v = &p[SC_PREDICT_REQUEST_LEN + SC_PREDICT_VECTOR_LEN * (size_t)k];
        uint8_t *r = &a->tx[SC_PREDICT_REPLY_LEN + SC_PREDICT_RESULT_LEN * (size_t)k];
        int32_t g[SC_N_CH];
        for (i = 0; i < SC_N_CH; i++) {
            g[i] = sc_get_i32(&v[SC_PREDICT_VECTOR_OFF_G_CPA + 4u * i]);
        }
        sc_put_u16(&r[SC_PREDICT_RESULT_OFF_EQ1], app_core_eq1(g, a->deadband_cpa));
        sc_put_u16(&r[SC_PREDICT_RESULT_OFF_MLP], app_core_mlp(g, NULL));
    }
    sc_send_frame(&a->link, SC_CMD_PREDICT | SC_REPLY_FLAG, seq, a->tx,
                  SC_PREDICT_REPLY_LEN + SC_PREDICT_RESULT_LEN * (size_t)n);
}

static void do_sim_pressure(sc_app_t *a, uint8_t seq, const uint8_t *p, size_t len)
{
    uint8_t i;
    if (len != SC_SET_SIM_PRESSURE_LEN) {
        bad_length(a, seq, SC_CMD_SET_SIM_PRESSURE);
        return;
    }
    for (i = 0; i < SC_N_CH; i++) {
        if (hal_sim_set_pressure(i, sc_get_u32(&p[SC_SET_SIM_PRESSURE_OFF_P_CPA + 4u * i])) != 0) {
            sc_send_error(&a->link, seq, SC_ERR_UNSUPPORTED, SC_CMD_SET_SIM_PRESSURE);
            return;
        }
    }
    sc_send_frame(&a->link, SC_CMD_SET_SIM_PRESSURE | SC_REPLY_FLAG, seq, NULL, 0);
}

static void do_fault(sc_app_t *a, uint8_t seq, const uint8_t *p, size_t len)
{
    uint8_t target, fault;
    int r;
    if (len != SC_SET_FAULT_LEN) {
        bad_length(a, seq, SC_CMD_SET_FAULT);
        return;
    }
    target = p[SC_SET_FAULT_OFF_TARGET];
    fault = p[SC_SET_FAULT_OFF_FAULT];
    if (fault > SC_FAULT_MAX ||
        (target == SC_FAULT_TARGET_ALL && fault != SC_FAULT_NONE) ||
        (target == SC_FAULT_TARGET_MUX && fault != SC_FAULT_NONE && fault != SC_FAULT_NACK &&
         fault != SC_FAULT_BUS_ERROR) ||
        (target > SC_FAULT_TARGET_MUX && target != SC_FAULT_TARGET_ALL)) {
        sc_send_error(&a->link, seq, SC_ERR_BAD_VALUE, SC_CMD_SET_FAULT);
        return;
    }
    r = hal_sim_set_fault(target, fault);
    if (r == -1) {
        sc_send_error(&a->link, seq, SC_ERR_UNSUPPORTED, SC_CMD_SET_FAULT);
    } else if (r != 0) {
        sc_send_error(&a->link, seq, SC_ERR_BAD_VALUE, SC_CMD_SET_FAULT);
    } else {
        sc_send_frame(&a->link, SC_CMD_SET_FAULT | SC_REPLY_FLAG, seq, NULL, 0);
    }
}

static void do_selftest(sc_app_t *a, uint8_t seq)
{
    uint16_t n = 0, passed = 0;
    uint8_t first = app_core_selftest(&n, &passed);
    sc_put_u16(&a->tx[SC_SELFTEST_OFF_N_VECTORS], n);
    sc_put_u16(&a->tx[SC_SELFTEST_OFF_N_PASSED], passed);
    a->tx[SC_SELFTEST_OFF_FIRST_FAILED] = first;
    sc_send_frame(&a->link, SC_CMD_SELFTEST | SC_REPLY_FLAG, seq, a->tx, SC_SELFTEST_LEN);
}

static void do_stream_start(sc_app_t *a, uint8_t seq, const uint8_t *p, size_t len)
{
    uint8_t decim = 1;
    if (len != 0u && len != SC_STREAM_START_LEN) {
        bad_length(a, seq, SC_CMD_STREAM_START);
        return;
    }
    if (len == SC_STREAM_START_LEN) {
        decim = p[SC_STREAM_START_OFF_DECIMATION];
        if (decim == 0u) {
            sc_send_error(&a->link, seq, SC_ERR_BAD_VALUE, SC_CMD_STREAM_START);
            return;
        }
    }
    a->bin_decim = decim;
    a->bin_phase = 0;
    a->bin_seq = 0;
    a->bin_sent = 0;
    a->bin_stream = 1;
    sc_send_frame(&a->link, SC_CMD_STREAM_START | SC_REPLY_FLAG, seq, NULL, 0);
}

static void do_stream_stop(sc_app_t *a, uint8_t seq)
{
    a->bin_stream = 0;
    sc_put_u32(&a->tx[SC_STREAM_STOP_OFF_SENT], a->bin_sent);
    sc_send_frame(&a->link, SC_CMD_STREAM_STOP | SC_REPLY_FLAG, seq, a->tx, SC_STREAM_STOP_LEN);
}

static void do_trace(sc_app_t *a, uint8_t seq, const uint8_t *p, size_t len)
{
    int32_t g[SC_N_CH];
    const int32_t *vals = NULL;
    uint16_t total, offset, count, i;
    if (len != SC_TRACE_REQUEST_LEN) {
        bad_length(a, seq, SC_CMD_TRACE);
        return;
    }
    if (!app_core_trace_supported()) {
        sc_send_error(&a->link, seq, SC_ERR_UNSUPPORTED, SC_CMD_TRACE);
        return;
    }
    offset = sc_get_u16(&p[SC_TRACE_REQUEST_OFF_OFFSET]);
    for (i = 0; i < SC_N_CH; i++) {
        g[i] = sc_get_i32(&p[SC_TRACE_REQUEST_OFF_G_CPA + 4u * i]);
    }
    total = app_core_trace(g, &vals);
    if (total == 0u || vals == NULL) {
        sc_send_error(&a->link, seq, SC_ERR_UNSUPPORTED, SC_CMD_TRACE);
        return;
    }
    if (offset >= total) {
        sc_send_error(&a->link, seq, SC_ERR_BAD_VALUE, SC_CMD_TRACE);
        return;
    }
    count = (uint16_t)(total - offset);
    if (count > SC_TRACE_WINDOW) {
        count = SC_TRACE_WINDOW;
    }
    sc_put_u16(&a->tx[SC_TRACE_REPLY_OFF_TOTAL], total);
    sc_put_u16(&a->tx[SC_TRACE_REPLY_OFF_OFFSET], offset);
    a->tx[SC_TRACE_REPLY_OFF_COUNT] = (uint8_t)count;
    for (i = 0; i < count; i++) {
        sc_put_i32(&a->tx[SC_TRACE_REPLY_LEN + SC_TRACE_VALUE_LEN * (size_t)i +
                          SC_TRACE_VALUE_OFF_VALUE],
                   vals[offset + i]);
    }
    sc_send_frame(&a->link, SC_CMD_TRACE | SC_REPLY_FLAG, seq, a->tx,
                  SC_TRACE_REPLY_LEN + SC_TRACE_VALUE_LEN * (size_t)count);
}

static void do_deadband(sc_app_t *a, uint8_t seq, const uint8_t *p, size_t len)
{
    uint32_t d;
    if (len != SC_SET_DEADBAND_LEN) {
        bad_length(a, seq, SC_CMD_SET_DEADBAND);
        return;
    }
    d = sc_get_u32(&p[SC_SET_DEADBAND_OFF_DEADBAND_CPA]);
    if (d > SC_DEADBAND_MAX_CPA) {
        sc_send_error(&a->link, seq, SC_ERR_BAD_VALUE, SC_CMD_SET_DEADBAND);
        return;
    }
    a->deadband_cpa = d;
    sc_put_u32(&a->tx[SC_SET_DEADBAND_OFF_DEADBAND_CPA], d);
    sc_send_frame(&a->link, SC_CMD_SET_DEADBAND | SC_REPLY_FLAG, seq, a->tx, SC_SET_DEADBAND_LEN);
}

static void send_thresholds(sc_app_t *a, uint8_t seq)
{
    sc_put_u32(&a->tx[SC_SET_THRESHOLDS_OFF_CONTACT_CPA], a->contact_cpa);
    sc_put_u32(&a->tx[SC_SET_THRESHOLDS_OFF_SEAL_CPA], a->seal_cpa);
    sc_send_frame(&a->link, SC_CMD_SET_THRESHOLDS | SC_REPLY_FLAG, seq, a->tx,
                  SC_SET_THRESHOLDS_LEN);
}

/* 0 bytes: read; SC_SET_THRESHOLDS_LEN bytes: contact_cpa, seal_cpa, each checked
 * before either is changed. */
static void do_thresholds(sc_app_t *a, uint8_t seq, const uint8_t *p, size_t len)
{
    uint32_t contact, seal;
    if (len != 0u && len != SC_SET_THRESHOLDS_LEN) {
        bad_length(a, seq, SC_CMD_SET_THRESHOLDS);
        return;
    }
    if (len == SC_SET_THRESHOLDS_LEN) {
        contact = sc_get_u32(&p[SC_SET_THRESHOLDS_OFF_CONTACT_CPA]);
        seal = sc_get_u32(&p[SC_SET_THRESHOLDS_OFF_SEAL_CPA]);
        if (contact < SC_THRESHOLD_MIN_CPA || contact > SC_THRESHOLD_MAX_CPA ||
            seal < SC_THRESHOLD_MIN_CPA || seal > SC_THRESHOLD_MAX_CPA) {
            sc_send_error(&a->link, seq, SC_ERR_BAD_VALUE, SC_CMD_SET_THRESHOLDS);
            return;
        }
        a->contact_cpa = contact;
        a->seal_cpa = seal;
    }
    send_thresholds(a, seq);
}

/* 0 bytes: read; 2 bytes: u16 rate in Hz, 0 (cycles back to back) or
 * 1..SC_SAMPLE_HZ_MAX. A new rate restarts the grid. Reply: the rate in force. */
static void do_rate(sc_app_t *a, uint8_t seq, const uint8_t *p, size_t len)
{
    if (len != 0u && len != SC_SET_RATE_LEN) {
        bad_length(a, seq, SC_CMD_SET_RATE);
        return;
    }
    if (len == SC_SET_RATE_LEN) {
        uint16_t hz = sc_get_u16(p + SC_SET_RATE_OFF_HZ);
        if (hz > SC_SAMPLE_HZ_MAX) {
            sc_send_error(&a->link, seq, SC_ERR_BAD_VALUE, SC_CMD_SET_RATE);
            return;
        }
        a->rate_hz = hz;
        a->grid_on = 0;
    }
    sc_put_u16(&a->tx[SC_SET_RATE_OFF_HZ], a->rate_hz);
    sc_send_frame(&a->link, SC_CMD_SET_RATE | SC_REPLY_FLAG, seq, a->tx, SC_SET_RATE_LEN);
}

/* 0 bytes: read; 1 + SC_N_CH bytes: u8 mux ports (4: PCA9546A, 8: PCA9548A), u8
 * port of chambers 1..N (distinct, each < ports). In force from the next cycle.
 * Reply: the 1 + SC_N_CH bytes in force. */
static void do_mux(sc_app_t *a, uint8_t seq, const uint8_t *p, size_t len)
{
    uint8_t i;
    if (len != 0u && len != SC_SET_MUX_LEN) {
        bad_length(a, seq, SC_CMD_SET_MUX);
        return;
    }
    if (len == SC_SET_MUX_LEN &&
        sc_sensors_set_mux(&a->sensors, p[SC_SET_MUX_OFF_PORTS], &p[SC_SET_MUX_OFF_PORT]) != 0) {
        sc_send_error(&a->link, seq, SC_ERR_BAD_VALUE, SC_CMD_SET_MUX);
        return;
    }
    a->tx[SC_SET_MUX_OFF_PORTS] = a->sensors.mux_ports;
    for (i = 0; i < SC_N_CH; i++) {
        a->tx[SC_SET_MUX_OFF_PORT + i] = a->sensors.port_next[i];
    }
    sc_send_frame(&a->link, SC_CMD_SET_MUX | SC_REPLY_FLAG, seq, a->tx, SC_SET_MUX_LEN);
}

/* POLICY_STEP: deferred to the next sensor cycle (cycle_done in app.c); the request's
 * reset byte 1 forgets the history first. */
static void do_policy_step(sc_app_t *a, uint8_t seq, const uint8_t *p, size_t len)
{
    if (len != 0u && len != SC_POLICY_STEP_REQUEST_LEN) {
        bad_length(a, seq, SC_CMD_POLICY_STEP);
        return;
    }
    if (!SC_POLICY_USABLE || sc_policy_chambers() != SC_N_CH) {
        sc_send_error(&a->link, seq, SC_ERR_NO_POLICY, SC_CMD_POLICY_STEP);
        return;
    }
    if (len == SC_POLICY_STEP_REQUEST_LEN && p[SC_POLICY_STEP_REQUEST_OFF_RESET] > 1u) {
        sc_send_error(&a->link, seq, SC_ERR_BAD_VALUE, SC_CMD_POLICY_STEP);
        return;
    }
    if (a->policy_pending) {
        sc_send_error(&a->link, seq, SC_ERR_BUSY, SC_CMD_POLICY_STEP);
        return;
    }
    if (SC_POLICY_USABLE && len == SC_POLICY_STEP_REQUEST_LEN &&
        p[SC_POLICY_STEP_REQUEST_OFF_RESET] == 1u) {
        sc_policy_reset();
    }
    a->policy_pending = 1;
    a->policy_seq = seq;
    a->policy_after = sc_app_cycles_started(a);
}

void sc_dispatch_cmd(sc_app_t *a, uint8_t cmd, uint8_t seq, const uint8_t *payload,
                     size_t len)
{
    if (len > SC_MAX_PAYLOAD) {
        a->counters.oversize++;
        sc_send_error(&a->link, seq, SC_ERR_OVERSIZE, cmd);
        return;
    }
    switch (cmd) {
    case SC_CMD_PING:
        sc_send_frame(&a->link, SC_CMD_PING | SC_REPLY_FLAG, seq, payload, len);
        break;
    case SC_CMD_INFO:
        if (len != 0u) {
            bad_length(a, seq, cmd);
        } else {
            do_info(a, seq);
        }
        break;
    case SC_CMD_TARE:
        do_tare(a, seq, payload, len);
        break;
    case SC_CMD_PREDICT:
        do_predict(a, seq, payload, len);
        break;
    case SC_CMD_SAMPLE:
        if (len != 0u) {
            bad_length(a, seq, cmd);
        } else if (a->sample_pending) {
            sc_send_error(&a->link, seq, SC_ERR_BUSY, cmd);
        } else {
            a->sample_pending = 1;
            a->sample_seq = seq;
            a->sample_after = sc_app_cycles_started(a);
        }
        break;
    case SC_CMD_SET_SIM_PRESSURE:
        do_sim_pressure(a, seq, payload, len);
        break;
    case SC_CMD_SET_FAULT:
        do_fault(a, seq, payload, len);
        break;
    case SC_CMD_SELFTEST:
        if (len != 0u) {
            bad_length(a, seq, cmd);
        } else {
            do_selftest(a, seq);
        }
        break;
    case SC_CMD_STREAM_START:
        do_stream_start(a, seq, payload, len);
        break;
    case SC_CMD_STREAM_STOP:
        if (len != 0u) {
            bad_length(a, seq, cmd);
        } else {
            do_stream_stop(a, seq);
        }
        break;
    case SC_CMD_TRACE:
        do_trace(a, seq, payload, len);
        break;
    case SC_CMD_SET_DEADBAND:
        do_deadband(a, seq, payload, len);
        break;
    case SC_CMD_SET_THRESHOLDS:
        do_thresholds(a, seq, payload, len);
        break;
    case SC_CMD_SET_RATE:
        do_rate(a, seq, payload, len);
        break;
    case SC_CMD_SET_MUX:
        do_mux(a, seq, payload, len);
        break;
    case SC_CMD_POLICY_STEP:
        do_policy_step(a, seq, payload, len);
        break;
    default:
        a->counters.unknown_cmd++;
        sc_send_error(&a->link, seq, SC_ERR_UNKNOWN_CMD, cmd);
        break;
    }
}

void sc_dispatch(sc_app_t *a, const uint8_t *raw, size_t len)
{
    if (sc_frame_check(&a->link, raw, len)) {
        sc_dispatch_cmd(a, raw[1], raw[2], &raw[3], len - SC_RAW_OVERHEAD);
    }
}

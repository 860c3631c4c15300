/*
 * Command dispatcher (docs/protocol.md "Commands"). Every path sends exactly
 * one reply or registers a deferred one (SAMPLE, averaging TARE). No command
 * touches memory outside the fixed buffers below: every length is checked
 * before any payload byte is read.
 */
#include <string.h>

#include "app.h"
#include "app_internal.h"
#include "crc16.h"
#include "hal.h"
#include "smartcup.h"

uint8_t sc_txbuf[SC_REPLY_MAX];
#define reply sc_txbuf

static void bad_length(uint8_t seq, uint8_t cmd)
{
    sc_counters.bad_length++;
    sc_send_error(seq, SC_ERR_BAD_LENGTH, cmd);
}

static void do_info(uint8_t seq)
{
    app_core_info_t ci;
    const char *name = hal_board_name();
    uint8_t i, flags = 0;
    memset(reply, 0, SC_INFO_LEN);
    app_core_info(&ci);
    reply[SC_INFO_OFF_PROTOCOL_VERSION] = SC_PROTO_VERSION;
    reply[SC_INFO_OFF_FIRMWARE_VERSION] = SC_FW_VERSION_MAJOR;
    reply[SC_INFO_OFF_FIRMWARE_VERSION + 1u] = SC_FW_VERSION_MINOR;
    reply[SC_INFO_OFF_FIRMWARE_VERSION + 2u] = SC_FW_VERSION_PATCH;
    memcpy(&reply[SC_INFO_OFF_CORE_VERSION], ci.core_version, 3);
    reply[SC_INFO_OFF_BOARD_ID] = hal_board_id();
    for (i = 0; i < 15u && name != NULL && name[i] != '\0'; i++) {
        reply[SC_INFO_OFF_BOARD_NAME + i] = (uint8_t)name[i];
    }
    memcpy(&reply[SC_INFO_OFF_MODEL_HASH], ci.hash, 8);
    reply[SC_INFO_OFF_FORMAT_VERSION] = ci.format_version;
    reply[SC_INFO_OFF_HEAD] = ci.head;
    reply[SC_INFO_OFF_N_LAYERS] = ci.n_layers;
    memcpy(&reply[SC_INFO_OFF_DIMS], ci.dims, 8);
    if (sc_app.tared) {
        flags |= SC_INFO_FLAG_TARED;
    }
    if (sc_app.text_stream) {
        flags |= SC_INFO_FLAG_TEXT_STREAM;
    }
    if (sc_app.bin_stream) {
        flags |= SC_INFO_FLAG_BINARY_STREAM;
    }
    /* Simulated sensor chips: the host and emulated boards (probing through
     * hal_sim_set_fault would change the fault state). */
    if (reply[SC_INFO_OFF_BOARD_ID] == SC_BOARD_HOST ||
        reply[SC_INFO_OFF_BOARD_ID] == SC_BOARD_EMU_ARM ||
        reply[SC_INFO_OFF_BOARD_ID] == SC_BOARD_EMU_AVR) {
        flags |= SC_INFO_FLAG_SIMULATED;
    }
    if (app_core_trace_supported()) {
        flags |= SC_INFO_FLAG_TRACE;
    }
    if (sc_app.tared && sc_app.auto_tared) {
        flags |= SC_INFO_FLAG_AUTO_TARED;
    }
    reply[SC_INFO_OFF_FLAGS] = flags;
    sc_put_u16(&reply[SC_INFO_OFF_MAX_PAYLOAD], SC_MAX_PAYLOAD);
    sc_put_u16(&reply[SC_INFO_OFF_TRACE_LEN], ci.trace_len);
    reply[SC_INFO_OFF_N_TESTS] = ci.n_tests;
    sc_put_u32(&reply[SC_INFO_OFF_DEADBAND_CPA], sc_app.deadband_cpa);
    for (i = 0; i < SC_N_CH; i++) {
        sc_put_i32(&reply[SC_INFO_OFF_TARE_CPA + 4u * i], sc_app.tared ? sc_app.tare[i] : 0);
    }
    sc_put_u32(&reply[SC_INFO_OFF_STACK_UNUSED], hal_stack_unused());
    sc_put_u32(&reply[SC_INFO_OFF_UPTIME_MS], hal_millis());
    sc_put_u32(&reply[SC_INFO_OFF_CYCLES], app_cycles_started());
    sc_put_counters(&reply[SC_INFO_OFF_COUNTERS], &sc_counters);
    sc_put_u32(&reply[SC_INFO_OFF_CONTACT_CPA], sc_app.contact_cpa);
    sc_put_u32(&reply[SC_INFO_OFF_SEAL_CPA], sc_app.seal_cpa);
    sc_send_frame(SC_CMD_INFO | SC_REPLY_FLAG, seq, reply, SC_INFO_LEN);
}

static void send_tare(uint8_t seq)
{
    uint8_t i;
    for (i = 0; i < SC_N_CH; i++) {
        sc_put_i32(&reply[4u * i], sc_app.tare[i]);
    }
    sc_send_frame(SC_CMD_TARE | SC_REPLY_FLAG, seq, reply, 16);
}

static void do_tare(uint8_t seq, const uint8_t *p, size_t len)
{
    uint8_t i;
    if (len != 0u && len != 1u && len != 16u) {
        bad_length(seq, SC_CMD_TARE);
        return;
    }
    if (sc_app.tare_pending) {
        sc_send_error(seq, SC_ERR_BUSY, SC_CMD_TARE);
        return;
    }
    if (len == 16u) {
        int32_t t[SC_N_CH];
        for (i = 0; i < SC_N_CH; i++) {
            t[i] = sc_get_i32(&p[4u * i]);
            if (t[i] < 0 || t[i] > SC_TARE_MAX_CPA) {
                sc_send_error(seq, SC_ERR_BAD_VALUE, SC_CMD_TARE);
                return;
            }
        }
        for (i = 0; i < SC_N_CH; i++) {
            sc_app.tare[i] = t[i];
        }
        sc_app.tared = 1;
        sc_app.auto_tared = 0;
        send_tare(seq);
        return;
    }
    if (len == 1u && (p[0] == 0u || p[0] > SC_TARE_MAX_N)) {
        sc_send_error(seq, SC_ERR_BAD_VALUE, SC_CMD_TARE);
        return;
    }
    app_start_tare(len == 1u ? p[0] : (uint8_t)SC_TARE_DEFAULT_N, 1, seq);
}

static void do_predict(uint8_t seq, const uint8_t *p, size_t len)
{
    uint8_t n, k, i;
    if (len < 1u) {
        bad_length(seq, SC_CMD_PREDICT);
        return;
    }
    n = p[0];
    if (n == 0u || n > SC_PREDICT_MAX) {
        sc_send_error(seq, SC_ERR_BAD_VALUE, SC_CMD_PREDICT);
        return;
    }
#ifndef SC_TEST_PREDICT_NO_LENGTH_CHECK /* mutant: PREDICT reads past its payload */
    if (len != 1u + 16u * (size_t)n) {
        bad_length(seq, SC_CMD_PREDICT);
        return;
    }
#endif
    reply[0] = n;
    for (k = 0; k < n; k++) {
        int32_t g[SC_N_CH];
        for (i = 0; i < SC_N_CH; i++) {
            g[i] = sc_get_i32(&p[1u + 16u * k + 4u * i]);
        }
        sc_put_u16(&reply[1u + 4u * k], sc_eq1_predict(g, sc_app.deadband_cpa));
        sc_put_u16(&reply[3u + 4u * k], sc_mlp_predict_flags(g, NULL));
    }
    sc_send_frame(SC_CMD_PREDICT | SC_REPLY_FLAG, seq, reply, 1u + 4u * (size_t)n);
}

static void do_sim_pressure(uint8_t seq, const uint8_t *p, size_t len)
{
    uint8_t i;
    if (len != 16u) {
        bad_length(seq, SC_CMD_SET_SIM_PRESSURE);
        return;
    }
    for (i = 0; i < SC_N_CH; i++) {
        if (hal_sim_set_pressure(i, sc_get_u32(&p[4u * i])) != 0) {
            sc_send_error(seq, SC_ERR_UNSUPPORTED, SC_CMD_SET_SIM_PRESSURE);
            return;
        }
    }
    sc_send_frame(SC_CMD_SET_SIM_PRESSURE | SC_REPLY_FLAG, seq, NULL, 0);
}

static void do_fault(uint8_t seq, const uint8_t *p, size_t len)
{
    uint8_t target, fault;
    int r;
    if (len != 2u) {
        bad_length(seq, SC_CMD_SET_FAULT);
        return;
    }
    target = p[0];
    fault = p[1];
    if (fault > SC_FAULT_MAX ||
        (target == SC_FAULT_TARGET_ALL && fault != SC_FAULT_NONE) ||
        (target == SC_FAULT_TARGET_MUX && fault != SC_FAULT_NONE && fault != SC_FAULT_NACK &&
         fault != SC_FAULT_BUS_ERROR) ||
        (target > SC_FAULT_TARGET_MUX && target != SC_FAULT_TARGET_ALL)) {
        sc_send_error(seq, SC_ERR_BAD_VALUE, SC_CMD_SET_FAULT);
        return;
    }
    r = hal_sim_set_fault(target, fault);
    if (r == -1) {
        sc_send_error(seq, SC_ERR_UNSUPPORTED, SC_CMD_SET_FAULT);
    } else if (r != 0) {
        sc_send_error(seq, SC_ERR_BAD_VALUE, SC_CMD_SET_FAULT);
    } else {
        sc_send_frame(SC_CMD_SET_FAULT | SC_REPLY_FLAG, seq, NULL, 0);
    }
}

static void do_selftest(uint8_t seq)
{
    uint16_t n = 0, passed = 0;
    uint8_t first = app_core_selftest(&n, &passed);
    sc_put_u16(&reply[0], n);
    sc_put_u16(&reply[2], passed);
    reply[4] = first;
    sc_send_frame(SC_CMD_SELFTEST | SC_REPLY_FLAG, seq, reply, 5);
}

static void do_stream_start(uint8_t seq, const uint8_t *p, size_t len)
{
    uint8_t decim = 1;
    if (len > 1u) {
        bad_length(seq, SC_CMD_STREAM_START);
        return;
    }
    if (len == 1u) {
        decim = p[0];
        if (decim == 0u) {
            sc_send_error(seq, SC_ERR_BAD_VALUE, SC_CMD_STREAM_START);
            return;
        }
    }
    sc_app.bin_decim = decim;
    sc_app.bin_phase = 0;
    sc_app.bin_seq = 0;
    sc_app.bin_sent = 0;
    sc_app.bin_stream = 1;
    sc_send_frame(SC_CMD_STREAM_START | SC_REPLY_FLAG, seq, NULL, 0);
}

static void do_stream_stop(uint8_t seq)
{
    sc_app.bin_stream = 0;
    sc_put_u32(reply, sc_app.bin_sent);
    sc_send_frame(SC_CMD_STREAM_STOP | SC_REPLY_FLAG, seq, reply, 4);
}

#define TRACE_WINDOW 28u

static void do_trace(uint8_t seq, const uint8_t *p, size_t len)
{
    int32_t g[SC_N_CH];
    const int32_t *vals = NULL;
    uint16_t total, offset, count, i;
    if (len != 18u) {
        bad_length(seq, SC_CMD_TRACE);
        return;
    }
    if (!app_core_trace_supported()) {
        sc_send_error(seq, SC_ERR_UNSUPPORTED, SC_CMD_TRACE);
        return;
    }
    offset = sc_get_u16(p);
    for (i = 0; i < SC_N_CH; i++) {
        g[i] = sc_get_i32(&p[2u + 4u * i]);
    }
    total = app_core_trace(g, &vals);
    if (total == 0u || vals == NULL) {
        sc_send_error(seq, SC_ERR_UNSUPPORTED, SC_CMD_TRACE);
        return;
    }
    if (offset >= total) {
        sc_send_error(seq, SC_ERR_BAD_VALUE, SC_CMD_TRACE);
        return;
    }
    count = (uint16_t)(total - offset);
    if (count > TRACE_WINDOW) {
        count = TRACE_WINDOW;
    }
    sc_put_u16(&reply[0], total);
    sc_put_u16(&reply[2], offset);
    reply[4] = (uint8_t)count;
    for (i = 0; i < count; i++) {
        sc_put_i32(&reply[5u + 4u * i], vals[offset + i]);
    }
    sc_send_frame(SC_CMD_TRACE | SC_REPLY_FLAG, seq, reply, 5u + 4u * (size_t)count);
}

static void do_deadband(uint8_t seq, const uint8_t *p, size_t len)
{
    uint32_t d;
    if (len != 4u) {
        bad_length(seq, SC_CMD_SET_DEADBAND);
        return;
    }
    d = sc_get_u32(p);
    if (d > SC_DEADBAND_MAX_CPA) {
        sc_send_error(seq, SC_ERR_BAD_VALUE, SC_CMD_SET_DEADBAND);
        return;
    }
    sc_app.deadband_cpa = d;
    sc_put_u32(reply, d);
    sc_send_frame(SC_CMD_SET_DEADBAND | SC_REPLY_FLAG, seq, reply, 4);
}

static void send_thresholds(uint8_t seq)
{
    sc_put_u32(&reply[0], sc_app.contact_cpa);
    sc_put_u32(&reply[4], sc_app.seal_cpa);
    sc_send_frame(SC_CMD_SET_THRESHOLDS | SC_REPLY_FLAG, seq, reply, 8);
}

/* 0 bytes: read; 8 bytes: u32 contact_cpa, u32 seal_cpa, each checked before
 * either is changed. */
static void do_thresholds(uint8_t seq, const uint8_t *p, size_t len)
{
    uint32_t contact, seal;
    if (len != 0u && len != 8u) {
        bad_length(seq, SC_CMD_SET_THRESHOLDS);
        return;
    }
    if (len == 8u) {
        contact = sc_get_u32(&p[0]);
        seal = sc_get_u32(&p[4]);
        if (contact < SC_THRESHOLD_MIN_CPA || contact > SC_THRESHOLD_MAX_CPA ||
            seal < SC_THRESHOLD_MIN_CPA || seal > SC_THRESHOLD_MAX_CPA) {
            sc_send_error(seq, SC_ERR_BAD_VALUE, SC_CMD_SET_THRESHOLDS);
            return;
        }
        sc_app.contact_cpa = contact;
        sc_app.seal_cpa = seal;
    }
    send_thresholds(seq);
}

void sc_dispatch_cmd(uint8_t cmd, uint8_t seq, const uint8_t *payload, size_t len)
{
    if (len > SC_MAX_PAYLOAD) {
        sc_counters.oversize++;
        sc_send_error(seq, SC_ERR_OVERSIZE, cmd);
        return;
    }
    switch (cmd) {
    case SC_CMD_PING:
        sc_send_frame(SC_CMD_PING | SC_REPLY_FLAG, seq, payload, len);
        break;
    case SC_CMD_INFO:
        if (len != 0u) {
            bad_length(seq, cmd);
        } else {
            do_info(seq);
        }
        break;
    case SC_CMD_TARE:
        do_tare(seq, payload, len);
        break;
    case SC_CMD_PREDICT:
        do_predict(seq, payload, len);
        break;
    case SC_CMD_SAMPLE:
        if (len != 0u) {
            bad_length(seq, cmd);
        } else if (sc_app.sample_pending) {
            sc_send_error(seq, SC_ERR_BUSY, cmd);
        } else {
            sc_app.sample_pending = 1;
            sc_app.sample_seq = seq;
            sc_app.sample_after = app_cycles_started();
        }
        break;
    case SC_CMD_SET_SIM_PRESSURE:
        do_sim_pressure(seq, payload, len);
        break;
    case SC_CMD_SET_FAULT:
        do_fault(seq, payload, len);
        break;
    case SC_CMD_SELFTEST:
        if (len != 0u) {
            bad_length(seq, cmd);
        } else {
            do_selftest(seq);
        }
        break;
    case SC_CMD_STREAM_START:
        do_stream_start(seq, payload, len);
        break;
    case SC_CMD_STREAM_STOP:
        if (len != 0u) {
            bad_length(seq, cmd);
        } else {
            do_stream_stop(seq);
        }
        break;
    case SC_CMD_TRACE:
        do_trace(seq, payload, len);
        break;
    case SC_CMD_SET_DEADBAND:
        do_deadband(seq, payload, len);
        break;
    case SC_CMD_SET_THRESHOLDS:
        do_thresholds(seq, payload, len);
        break;
    default:
        sc_counters.unknown_cmd++;
        sc_send_error(seq, SC_ERR_UNKNOWN_CMD, cmd);
        break;
    }
}

void sc_dispatch(const uint8_t *raw, size_t len)
{
    uint16_t crc;
    if (len < SC_RAW_OVERHEAD) {
        sc_counters.framing_errors++;
        sc_send_error(0, SC_ERR_TOO_SHORT, 0);
        return;
    }
    if (len > SC_MAX_RAW) {
        sc_counters.oversize++;
        sc_send_error(0, SC_ERR_OVERSIZE, 0);
        return;
    }
    crc = sc_crc16_update(SC_CRC16_INIT, raw, len - 2u);
    if (crc != sc_get_u16(&raw[len - 2u])) {
        sc_counters.crc_errors++;
        sc_send_error(0, SC_ERR_BAD_CRC, 0);
        return;
    }
    if (raw[0] != 0x00u) {
        sc_counters.framing_errors++;
        sc_send_error(0, SC_ERR_BAD_SYNC, 0);
        return;
    }
    sc_counters.frames_ok++;
    sc_dispatch_cmd(raw[1], raw[2], &raw[3], len - SC_RAW_OVERHEAD);
}

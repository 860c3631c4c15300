#include "fuzz_common.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sc_chambers.h"
#include "sc_cupstate.h"
#include "sc_proto.h"
#include "sc_status.h"

/* The oracle checks an image of any chamber count N = SC_N_CH (its records, text lines
 * and tares of N chambers); the status word has CHi_INVALID bits for chambers 0..3 only. */
#define FZ_CH_BITS(valid) ((uint16_t)(~(unsigned)(valid)&SC_ALL_VALID & SC_ST_CH_INVALID_MASK))


void fz_fail(const char *msg)
{
    fprintf(stderr, "smartcup fuzz invariant violated: %s\n", msg);
    abort();
}

uint16_t fz_crc16(const uint8_t *d, size_t n)
{
    /* CRC-16/CCITT-FALSE, MSB first, table-less; a different formulation
     * from the firmware's (bit loop on the data byte). */
    uint16_t crc = 0xFFFFu;
    size_t i;
    int k;
    for (i = 0; i < n; i++) {
        for (k = 7; k >= 0; k--) {
            unsigned bit = ((d[i] >> k) & 1u) ^ ((crc >> 15) & 1u);
            crc = (uint16_t)(crc << 1);
            if (bit) {
                crc ^= 0x1021u;
            }
        }
    }
    return crc;
}

long fz_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap)
{
    size_t i = 0, o = 0;
    while (i < n) {
        unsigned c = in[i++], k;
        if (c == 0u || i + (c - 1u) > n) {
            return -1;
        }
        for (k = 1; k < c; k++) {
            if (in[i] == 0u || o >= cap) {
                return -1;
            }
            out[o++] = in[i++];
        }
        if (c < 0xFFu && i < n) {
            if (o >= cap) {
                return -1;
            }
            out[o++] = 0;
        }
    }
    return (long)o;
}

size_t fz_encode_frame(uint8_t cmd, uint8_t seq, const uint8_t *p, size_t len, uint16_t crc_xor,
                       uint8_t *out)
{
    uint8_t raw[3 + 256 + 2];
    size_t n = 0, i, o = 0, code_pos;
    uint16_t crc;
    raw[n++] = 0;
    raw[n++] = cmd;
    raw[n++] = seq;
    for (i = 0; i < len && i < 256u; i++) {
        raw[n++] = p[i];
    }
    crc = (uint16_t)(fz_crc16(raw, n) ^ crc_xor);
    raw[n++] = (uint8_t)crc;
    raw[n++] = (uint8_t)(crc >> 8);
    out[o++] = 0;
    code_pos = o++;
    for (i = 0; i < n; i++) {
        if (raw[i] == 0) {
            out[code_pos] = (uint8_t)(o - code_pos);
            code_pos = o++;
        } else {
            out[o++] = raw[i];
            if (o - code_pos == 0xFFu) {
                out[code_pos] = 0xFFu;
                code_pos = o++;
            }
        }
    }
    out[code_pos] = (uint8_t)(o - code_pos);
    out[o++] = 0;
    return o;
}

static uint32_t le32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

static uint16_t le16(const uint8_t *p)
{
    return (uint16_t)(p[0] | (p[1] << 8));
}

static void check_angle(uint16_t a)
{
    FZ_ASSERT(a < 36000u || a == SC_NO_ANGLE_CDEG, "angle out of range");
}

void fz_record(const uint8_t *p, fz_record_t *r)
{
    unsigned i;
    r->cycle = le32(p + SC_RECORD_OFF_CYCLE);
    r->t_ms = le32(p + SC_RECORD_OFF_T_MS);
    for (i = 0; i < SC_N_CH; i++) {
        r->p[i] = le32(p + SC_RECORD_OFF_P_CPA + 4 * i);
        r->g[i] = (int32_t)le32(p + SC_RECORD_OFF_GAUGE_CPA + 4 * i);
        r->raw_status[i] = p[SC_RECORD_OFF_RAW_STATUS + i];
    }
    r->valid = p[SC_RECORD_OFF_VALID];
    r->cup = p[SC_RECORD_OFF_CUP];
    r->status = le16(p + SC_RECORD_OFF_STATUS);
    r->eq1 = le16(p + SC_RECORD_OFF_EQ1);
    r->mlp = le16(p + SC_RECORD_OFF_MLP);
    FZ_ASSERT((r->valid & ~SC_ALL_VALID) == 0u, "record: valid mask has bits above N - 1");
    FZ_ASSERT((r->cup & ~(SC_STATE_MASK | SC_CUP_MLP_OUT_OF_ENVELOPE)) == 0u,
              "record: cup-state byte has reserved bits set");
    FZ_ASSERT(!(r->cup & SC_CUP_MLP_OUT_OF_ENVELOPE) ||
                  (r->cup & SC_STATE_MASK) == SC_STATE_CONTACT,
              "record: MLP_OUT_OF_ENVELOPE outside CONTACT (no MLP ran)");
    FZ_ASSERT(!((r->status & SC_ST_AUTO_TARE) && (r->status & SC_ST_NOT_TARED)),
              "record: AUTO_TARE without a tare");
    FZ_ASSERT((r->status & SC_ST_CH_INVALID_MASK) == FZ_CH_BITS(r->valid),
              "record: CHi_INVALID bits disagree with the valid mask");
    FZ_ASSERT(((r->status & 0x07F0u) != 0u) == (r->valid != SC_ALL_VALID),
              "record: an invalid chamber without a reason bit (or a reason without one)");
    for (i = 0; i < SC_N_CH; i++) {
        if (!(r->valid & (1u << i))) {
            FZ_ASSERT(r->p[i] == 0u && r->g[i] == 0, "record: invalid chamber reports a value");
        } else {
            FZ_ASSERT(r->p[i] <= SC_FULL_SCALE_CPA, "record: pressure above full scale");
            FZ_ASSERT(r->raw_status[i] == 0x40u, "record: valid chamber with a bad status byte");
        }
    }
    check_angle(r->eq1);
    check_angle(r->mlp);
    FZ_ASSERT(((r->cup & SC_STATE_MASK) == SC_STATE_UNKNOWN) ==
                  (r->valid != SC_ALL_VALID || (r->status & SC_ST_NOT_TARED) != 0u),
              "record: state UNKNOWN iff a chamber is invalid or no tare");
    if ((r->cup & SC_STATE_MASK) != SC_STATE_CONTACT) {
        FZ_ASSERT(r->eq1 == SC_NO_ANGLE_CDEG && r->mlp == SC_NO_ANGLE_CDEG,
                  "record: angle sent outside CONTACT");
        FZ_ASSERT((r->status & SC_ST_NO_ANGLE) != 0u, "record: NO_ANGLE missing");
        FZ_ASSERT((r->status & SC_ST_DEADBAND) == 0u, "record: DEADBAND outside CONTACT");
    } else {
        FZ_ASSERT((r->status & SC_ST_NO_ANGLE) == 0u, "record: NO_ANGLE with angles computed");
        FZ_ASSERT(r->mlp != SC_NO_ANGLE_CDEG, "record: no MLP angle although computable");
        FZ_ASSERT((r->eq1 == SC_NO_ANGLE_CDEG) == ((r->status & SC_ST_DEADBAND) != 0u),
                  "record: DEADBAND disagrees with eq1");
    }
    if (r->status & SC_ST_NOT_TARED) {
        for (i = 0; i < SC_N_CH; i++) {
            FZ_ASSERT(r->g[i] == 0, "record: gauge pressure without a tare");
        }
    }
}

static void check_frame(const fz_frame_t *f)
{
    const uint8_t *p = f->payload;
    size_t n = f->len;
    fz_record_t r;
    unsigned k;
    FZ_ASSERT(n <= SC_MAX_PAYLOAD, "reply payload longer than 240");
    switch (f->cmd) {
    case SC_CMD_PING | SC_REPLY_FLAG:
        break;
    case SC_CMD_INFO | SC_REPLY_FLAG:
        FZ_ASSERT(n == SC_INFO_LEN, "INFO length");
        FZ_ASSERT(le16(p + SC_INFO_OFF_SAMPLE_HZ) <= SC_SAMPLE_HZ_MAX, "INFO sample rate");
        FZ_ASSERT(p[SC_INFO_OFF_MUX_PORTS] == SC_MUX_PORTS_PCA9546A ||
                      p[SC_INFO_OFF_MUX_PORTS] == SC_MUX_PORTS_PCA9548A,
                  "INFO mux ports");
        FZ_ASSERT(le32(p + SC_INFO_OFF_CONTACT_CPA) >= SC_THRESHOLD_MIN_CPA &&
                      le32(p + SC_INFO_OFF_CONTACT_CPA) <= SC_THRESHOLD_MAX_CPA &&
                      le32(p + SC_INFO_OFF_SEAL_CPA) >= SC_THRESHOLD_MIN_CPA &&
                      le32(p + SC_INFO_OFF_SEAL_CPA) <= SC_THRESHOLD_MAX_CPA,
                  "INFO thresholds out of range");
        FZ_ASSERT(!(p[SC_INFO_OFF_FLAGS] & SC_INFO_FLAG_AUTO_TARED) ||
                      (p[SC_INFO_OFF_FLAGS] & SC_INFO_FLAG_TARED),
                  "INFO auto-tare flag without a tare");
        FZ_ASSERT(p[SC_INFO_OFF_PROTOCOL_VERSION] == SC_PROTO_VERSION, "INFO protocol version");
        FZ_ASSERT(le16(p + SC_INFO_OFF_MAX_PAYLOAD) == SC_MAX_PAYLOAD, "INFO max payload");
        FZ_ASSERT(p[SC_INFO_OFF_RESERVED] == 0 && p[SC_INFO_OFF_RESERVED + 1] == 0 &&
                      p[SC_INFO_OFF_RESERVED + 2] == 0,
                  "INFO reserved bytes");
        FZ_ASSERT(le32(p + SC_INFO_OFF_DEADBAND_CPA) <= SC_DEADBAND_MAX_CPA, "INFO dead-band");
        FZ_ASSERT(p[SC_INFO_OFF_MODEL_HASH - 1u] == 0, "INFO board name not NUL-terminated");
        break;
    case SC_CMD_TARE | SC_REPLY_FLAG:
        FZ_ASSERT(n == SC_TARE_VALUES_LEN, "TARE length");
        for (k = 0; k < SC_N_CH; k++) {
            FZ_ASSERT(le32(p + SC_TARE_VALUES_OFF_TARE_CPA + 4 * k) <= (uint32_t)SC_TARE_MAX_CPA,
                      "TARE value range");
        }
        break;
    case SC_CMD_PREDICT | SC_REPLY_FLAG:
        FZ_ASSERT(n >= SC_PREDICT_REPLY_LEN + SC_PREDICT_RESULT_LEN && p[SC_PREDICT_REPLY_OFF_N] >= 1u &&
                      p[SC_PREDICT_REPLY_OFF_N] <= SC_PREDICT_MAX &&
                      n == SC_PREDICT_REPLY_LEN + SC_PREDICT_RESULT_LEN * p[SC_PREDICT_REPLY_OFF_N],
                  "PREDICT reply length");
        for (k = 0; k < p[SC_PREDICT_REPLY_OFF_N]; k++) {
            const uint8_t *o = p + SC_PREDICT_REPLY_LEN + SC_PREDICT_RESULT_LEN * k;
            check_angle(le16(o + SC_PREDICT_RESULT_OFF_EQ1));
            FZ_ASSERT(le16(o + SC_PREDICT_RESULT_OFF_MLP) < 36000u, "PREDICT: MLP gave no angle");
        }
        break;
    case SC_CMD_SAMPLE | SC_REPLY_FLAG:
    case SC_CMD_STREAM_DATA:
        FZ_ASSERT(n == SC_RECORD_LEN, "sample record length");
        fz_record(p, &r);
        break;
    case SC_CMD_SET_SIM_PRESSURE | SC_REPLY_FLAG:
    case SC_CMD_SET_FAULT | SC_REPLY_FLAG:
    case SC_CMD_STREAM_START | SC_REPLY_FLAG:
        FZ_ASSERT(n == 0u, "empty reply has a payload");
        break;
    case SC_CMD_SELFTEST | SC_REPLY_FLAG:
        FZ_ASSERT(n == SC_SELFTEST_LEN, "SELFTEST length");
        FZ_ASSERT(le16(p + SC_SELFTEST_OFF_N_VECTORS) == le16(p + SC_SELFTEST_OFF_N_PASSED) &&
                      p[SC_SELFTEST_OFF_FIRST_FAILED] == 0xFFu,
                  "SELFTEST failed");
        break;
    case SC_CMD_STREAM_STOP | SC_REPLY_FLAG:
        FZ_ASSERT(n == SC_STREAM_STOP_LEN, "STREAM_STOP length");
        break;
    case SC_CMD_TRACE | SC_REPLY_FLAG: {
        unsigned total, off, count;
        FZ_ASSERT(n >= SC_TRACE_REPLY_LEN, "TRACE length");
        total = le16(p + SC_TRACE_REPLY_OFF_TOTAL);
        off = le16(p + SC_TRACE_REPLY_OFF_OFFSET);
        count = p[SC_TRACE_REPLY_OFF_COUNT];
        FZ_ASSERT(off < total, "TRACE offset");
        FZ_ASSERT(count == (total - off < SC_TRACE_WINDOW ? total - off : SC_TRACE_WINDOW),
                  "TRACE count");
        FZ_ASSERT(n == SC_TRACE_REPLY_LEN + SC_TRACE_VALUE_LEN * count, "TRACE length/count");
        break;
    }
    case SC_CMD_SET_DEADBAND | SC_REPLY_FLAG:
        FZ_ASSERT(n == SC_SET_DEADBAND_LEN &&
                      le32(p + SC_SET_DEADBAND_OFF_DEADBAND_CPA) <= SC_DEADBAND_MAX_CPA,
                  "SET_DEADBAND reply");
        break;
    case SC_CMD_SET_THRESHOLDS | SC_REPLY_FLAG:
        FZ_ASSERT(n == SC_SET_THRESHOLDS_LEN &&
                      le32(p + SC_SET_THRESHOLDS_OFF_CONTACT_CPA) >= SC_THRESHOLD_MIN_CPA &&
                      le32(p + SC_SET_THRESHOLDS_OFF_CONTACT_CPA) <= SC_THRESHOLD_MAX_CPA &&
                      le32(p + SC_SET_THRESHOLDS_OFF_SEAL_CPA) >= SC_THRESHOLD_MIN_CPA &&
                      le32(p + SC_SET_THRESHOLDS_OFF_SEAL_CPA) <= SC_THRESHOLD_MAX_CPA,
                  "SET_THRESHOLDS reply");
        break;
    case SC_CMD_SET_RATE | SC_REPLY_FLAG:
        FZ_ASSERT(n == 2u && le16(p) <= SC_SAMPLE_HZ_MAX, "SET_RATE reply");
        break;
    case SC_CMD_SET_MUX | SC_REPLY_FLAG:
        FZ_ASSERT(n == SC_SET_MUX_LEN &&
                      (p[0] == SC_MUX_PORTS_PCA9546A || p[0] == SC_MUX_PORTS_PCA9548A),
                  "SET_MUX reply");
        for (k = 0; k < SC_N_CH; k++) {
            FZ_ASSERT(p[1 + k] < p[0], "SET_MUX port out of range");
        }
        break;
    case SC_CMD_POLICY_STEP | SC_REPLY_FLAG:
        FZ_ASSERT(n == SC_POLICY_STEP_LEN && p[SC_POLICY_STEP_OFF_FRAMES] <= 4u,
                  "POLICY_STEP reply");
        break;
    case SC_CMD_ERROR:
        FZ_ASSERT(n == SC_ERROR_LEN, "error reply length");
        FZ_ASSERT(p[SC_ERROR_OFF_CODE] >= SC_ERR_BAD_CRC && p[SC_ERROR_OFF_CODE] <= SC_ERR_NO_POLICY,
                  "unknown error code");
        if (p[SC_ERROR_OFF_CODE] == SC_ERR_BAD_CRC || p[SC_ERROR_OFF_CODE] == SC_ERR_BAD_COBS ||
            p[SC_ERROR_OFF_CODE] == SC_ERR_TOO_SHORT || p[SC_ERROR_OFF_CODE] == SC_ERR_BAD_SYNC) {
            FZ_ASSERT(f->seq == 0u && p[SC_ERROR_OFF_CMD] == 0u, "framing error with a seq or cmd");
        }
        break;
    default:
        fz_fail("reply with an unknown cmd");
    }
}

/* "123.45" / "nan" (2 decimals, no sign); returns the value in 1/100 or -1 for nan. */
static long parse_fixed2(const uint8_t *s, size_t n)
{
    long v = 0;
    size_t i;
    if (n == 3u && memcmp(s, "nan", 3) == 0) {
        return -1;
    }
    FZ_ASSERT(n >= 4u && s[n - 3] == '.', "text: number without 2 decimals");
    for (i = 0; i < n; i++) {
        if (i == n - 3) {
            continue;
        }
        FZ_ASSERT(s[i] >= '0' && s[i] <= '9', "text: bad digit");
        FZ_ASSERT(v < 100000000L, "text: number too long");
        v = v * 10 + (s[i] - '0');
    }
    FZ_ASSERT(n - 3 == 1u || s[0] != '0', "text: leading zero");
    return v;
}

/* The lab line: exactly N fields, each "nan" or a pressure in Pa with one
 * decimal (no sign, no leading zero), at most the full scale rounded to 0.1 Pa. */
static void check_lab_line(const uint8_t *s, size_t n)
{
    size_t i, f = 0, start = 0;
    for (i = 0; i <= n; i++) {
        if (i == n || s[i] == ' ') {
            size_t k, m = i - start;
            long v = 0;
            FZ_ASSERT(m > 0u, "text: empty field");
            if (!(m == 3u && memcmp(s + start, "nan", 3) == 0)) {
                FZ_ASSERT(m >= 3u && s[i - 2] == '.', "text: pressure without 1 decimal");
                FZ_ASSERT(m == 3u || s[start] != '0', "text: leading zero");
                for (k = start; k < i; k++) {
                    if (k == i - 2) {
                        continue;
                    }
                    FZ_ASSERT(s[k] >= '0' && s[k] <= '9', "text: bad digit");
                    FZ_ASSERT(v < 100000000L, "text: number too long");
                    v = v * 10 + (s[k] - '0');
                }
                FZ_ASSERT(v <= ((long)SC_FULL_SCALE_CPA + 5L) / 10L, "text: pressure above full scale");
            }
            f++;
            start = i + 1;
        }
    }
    FZ_ASSERT(f == SC_N_CH, "text: lab line without N fields");
}

static void check_text_line(const uint8_t *s, size_t n)
{
    /* the extended line: N pressures, eq1, mlp (fields N, N + 1), the status (N + 2), the
     * state (N + 3) and the out-of-envelope flag (N + 4) */
    const size_t F_EQ1 = SC_N_CH, F_MLP = SC_N_CH + 1u, F_STATUS = SC_N_CH + 2u;
    const size_t F_STATE = SC_N_CH + 3u, F_OOE = SC_N_CH + 4u, FIELDS = SC_N_CH + 5u;
    size_t i, f = 0, start = 0, spaces = 0;
    long v[SC_N_CH + 2u];
    unsigned status = 0, state = 4, ooe = 0, any_nan = 0;
    static const char *const names[4] = {"unknown", "free", "contact", "sealed"};
    if (n > 0 && s[0] == '#') {
        for (i = 0; i < n; i++) {
            FZ_ASSERT(s[i] >= 0x20u && s[i] < 0x7Fu, "text: comment not printable");
        }
        return;
    }
    for (i = 0; i < n; i++) {
        spaces += s[i] == ' ';
    }
    if (spaces == SC_N_CH - 1u) {
        check_lab_line(s, n);
        return;
    }
    for (i = 0; i <= n; i++) {
        if (i == n || s[i] == ' ') {
            FZ_ASSERT(f < FIELDS, "text: more than N + 5 fields");
            if (f == F_OOE) {
                FZ_ASSERT(i - start == 1u && (s[start] == '0' || s[start] == '1'),
                          "text: the last field is not 0 or 1");
                ooe = s[start] == '1';
            } else if (f <= F_MLP) {
                v[f] = parse_fixed2(s + start, i - start);
            } else if (f == F_STATE) {
                unsigned k;
                for (k = 0; k < 4u; k++) {
                    if (i - start == strlen(names[k]) &&
                        memcmp(s + start, names[k], i - start) == 0) {
                        state = k;
                    }
                }
                FZ_ASSERT(state < 4u, "text: field N + 4 is no state name");
            } else if (f == F_STATUS) {
                size_t k;
                FZ_ASSERT(i - start == 4u, "text: status not 4 hex digits");
                for (k = start; k < i; k++) {
                    unsigned d;
                    if (s[k] >= '0' && s[k] <= '9') {
                        d = (unsigned)(s[k] - '0');
                    } else {
                        FZ_ASSERT(s[k] >= 'a' && s[k] <= 'f', "text: status not lower hex");
                        d = (unsigned)(s[k] - 'a' + 10);
                    }
                    status = status * 16u + d;
                }
            }
            f++;
            start = i + 1;
        }
    }
    FZ_ASSERT(f == FIELDS, "text: data line without N + 5 fields");
    FZ_ASSERT(!ooe || (state == SC_STATE_CONTACT && v[F_MLP] >= 0),
              "text: out-of-envelope flag without an MLP angle");
    for (i = 0; i < SC_N_CH; i++) {
        if (i < 4u) {
            FZ_ASSERT((v[i] < 0) == ((status & (1u << i)) != 0u), "text: nan disagrees with status");
        }
        any_nan |= v[i] < 0;
        FZ_ASSERT(v[i] <= (long)SC_FULL_SCALE_CPA, "text: pressure above full scale");
    }
    FZ_ASSERT(((status & 0x07F0u) != 0u) == (any_nan != 0u),
              "text: a nan without a reason bit (or a reason without one)");
    FZ_ASSERT(v[F_EQ1] < 36000 && v[F_MLP] < 36000, "text: angle out of range");
    if (any_nan) {
        FZ_ASSERT(v[F_EQ1] < 0 && v[F_MLP] < 0, "text: angle printed with an invalid chamber");
    }
    FZ_ASSERT(((status & SC_ST_NO_ANGLE) != 0u) == (state != SC_STATE_CONTACT),
              "text: NO_ANGLE disagrees with the state");
    FZ_ASSERT((state == SC_STATE_UNKNOWN) == (any_nan || (status & SC_ST_NOT_TARED) != 0u),
              "text: state unknown iff a chamber is invalid or no tare");
    if (status & SC_ST_NO_ANGLE) {
        FZ_ASSERT(v[F_EQ1] < 0 && v[F_MLP] < 0, "text: angle printed with NO_ANGLE");
    } else {
        FZ_ASSERT(v[F_MLP] >= 0, "text: no MLP angle without NO_ANGLE");
    }
}

static void check_text(const uint8_t *s, size_t n)
{
    size_t i, start = 0;
    FZ_ASSERT(s[0] != 0x01u, "text chunk starting with 0x01");
    FZ_ASSERT(n >= 2u && s[n - 2] == '\r' && s[n - 1] == '\n', "text chunk not whole lines");
    for (i = 0; i + 1 < n; i++) {
        if (s[i] == '\r') {
            FZ_ASSERT(s[i + 1] == '\n', "text: CR without LF");
            check_text_line(s + start, i - start);
            start = i + 2;
            i++;
        } else {
            FZ_ASSERT(s[i] != '\n', "text: LF without CR");
        }
    }
}

size_t fz_take_output(fz_frame_t *frames, size_t cap)
{
    static uint8_t raw[FZ_OUT_CAP];
    size_t i = 0, nf = 0;
    while (i < fz_out_len) {
        size_t j = i;
        if (fz_out[i] == 0u) {
            i++;
            continue;
        }
        while (j < fz_out_len && fz_out[j] != 0u) {
            j++;
        }
        if (fz_out[i] == 0x01u) {
            long n = fz_cobs_decode(&fz_out[i], j - i, raw, sizeof raw);
            fz_frame_t f;
            FZ_ASSERT(j < fz_out_len, "frame not terminated by 0x00");
            FZ_ASSERT(i > 0 && fz_out[i - 1] == 0u, "frame not preceded by 0x00");
            FZ_ASSERT(n >= 0, "reply is not valid COBS");
            FZ_ASSERT(n >= 5, "reply shorter than 5 bytes");
            FZ_ASSERT(raw[0] == 0u, "reply sync byte not 0");
            FZ_ASSERT(fz_crc16(raw, (size_t)n - 2u) == le16(&raw[n - 2]), "reply CRC bad");
            f.cmd = raw[1];
            f.seq = raw[2];
            f.len = (size_t)n - 5u;
            FZ_ASSERT(f.len <= sizeof f.payload, "reply too long");
            memcpy(f.payload, &raw[3], f.len);
            check_frame(&f);
            if (nf < cap) {
                frames[nf] = f;
            }
            nf++;
        } else {
            check_text(&fz_out[i], j - i);
        }
        i = j;
    }
    fz_out_len = 0;
    return nf < cap ? nf : cap;
}

int fz_same_frame(const fz_frame_t *f, uint8_t cmd, uint8_t seq, const uint8_t *p, size_t len)
{
    return f->cmd == cmd && f->seq == seq && f->len == len && (len == 0 || memcmp(f->payload, p, len) == 0);
}

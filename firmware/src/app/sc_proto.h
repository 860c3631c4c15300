/*
 * Binary protocol constants (protocol version 3). GENERATED from
 * codegen/protocol.toml by `python -m smartcup.codegen.render_protocol`: edit the
 * spec, not this file. The same numbers reach Python as smartcup.protocol_spec;
 * docs/protocol.md describes what they mean.
 */
#ifndef SMARTCUP_SC_PROTO_H
#define SMARTCUP_SC_PROTO_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#define SC_PROTO_VERSION 3u

/* Per-chamber arrays: every payload array of count N (the image's chamber count,
 * 3..8, INFO dims[0]) has SC_N_CH elements, so the lengths and offsets after one
 * are expressions of SC_N_CH. SC_N_CH is the firmware's (sc_chambers.h): include that
 * header before using them. */

/* Limits and defaults. */
#define SC_FULL_SCALE_CPA 17236893uL /* 25 psi in cPa, rounded half up: the MPRLS full scale (= SC_P_MAX_CPA) */
#define SC_MAX_PAYLOAD 240u /* largest payload of a frame, bytes */
#define SC_RAW_OVERHEAD 5u /* sync + cmd + seq + 2 CRC bytes */
#define SC_RX_TIMEOUT_MS 100u /* a frame's bytes must arrive within this many ms of each other */
#define SC_REPLY_FLAG 128u /* a reply's command byte is the request's | REPLY_FLAG */
#define SC_TRACE_WINDOW 28u /* TRACE: most trace values per reply */
#define SC_TARE_DEFAULT_N 8u /* TARE averaging: cycles averaged by default */
#define SC_TARE_MAX_N 32u /* TARE averaging: most cycles averaged */
#define SC_TARE_MAX_CPA 17236893L /* = FULL_SCALE_CPA: explicit tare range 0..TARE_MAX_CPA */
#define SC_DEADBAND_DEFAULT_CPA 1000u /* eq. 1 dead-band after reset, 10 Pa */
#define SC_DEADBAND_MAX_CPA 17236893uL /* = FULL_SCALE_CPA: largest eq. 1 dead-band */
/* Raw frame: [0x00 sync][cmd][seq][payload 0..SC_MAX_PAYLOAD][crc16 LE] */
#define SC_MAX_RAW (SC_MAX_PAYLOAD + SC_RAW_OVERHEAD)
#define SC_MAX_ENCODED (SC_MAX_RAW + (SC_MAX_RAW + 253u) / 254u) /* COBS adds 1 per 254 */

/* Commands. Replies carry cmd | SC_REPLY_FLAG and the same seq. */
#define SC_CMD_PING 0x01u /* echo the payload */
#define SC_CMD_INFO 0x02u /* versions, board, model, settings, counters */
#define SC_CMD_TARE 0x03u /* tare by averaging, or set explicitly */
#define SC_CMD_PREDICT 0x04u /* both predictors on injected gauge vectors */
#define SC_CMD_SAMPLE 0x05u /* one sensor cycle's record */
#define SC_CMD_SET_SIM_PRESSURE 0x06u /* emulated chips: set the N pressures */
#define SC_CMD_SET_FAULT 0x07u /* emulated chips: inject a fault */
#define SC_CMD_SELFTEST 0x08u /* the model header's test vectors */
#define SC_CMD_STREAM_START 0x09u /* start the binary stream */
#define SC_CMD_STREAM_STOP 0x0Au /* stop the binary stream */
#define SC_CMD_TRACE 0x0Bu /* a window of the MLP's intermediate values */
#define SC_CMD_SET_DEADBAND 0x0Cu /* set the eq. 1 dead-band */
#define SC_CMD_SET_THRESHOLDS 0x0Du /* read or set the contact and seal thresholds */
#define SC_CMD_SET_RATE 0x0Eu /* read or set the sample rate */
#define SC_CMD_SET_MUX 0x0Fu /* read or set the mux type and the mux port of each chamber */
#define SC_CMD_POLICY_STEP 0x10u /* one sensor cycle and the search policy's command for it */
#define SC_CMD_STREAM_DATA 0xA0u /* unsolicited stream record, device -> host */
#define SC_CMD_ERROR 0xFFu /* error reply */

/* Error codes (first payload byte of an SC_CMD_ERROR frame). */
#define SC_ERR_BAD_CRC 0x01u /* CRC-16 does not match */
#define SC_ERR_BAD_COBS 0x02u /* COBS decoding failed */
#define SC_ERR_TOO_SHORT 0x03u /* fewer bytes than sync + cmd + seq + CRC */
#define SC_ERR_OVERSIZE 0x04u /* longer than the largest frame */
#define SC_ERR_UNKNOWN_CMD 0x05u /* no such command */
#define SC_ERR_BAD_LENGTH 0x06u /* payload length wrong for the command */
#define SC_ERR_UNSUPPORTED 0x07u /* not on this board */
#define SC_ERR_BUSY 0x08u /* a deferred request of this kind is pending */
#define SC_ERR_BAD_VALUE 0x09u /* a field is out of its range */
#define SC_ERR_SENSOR 0x0Au /* the sensors gave no valid cycle in time */
#define SC_ERR_BAD_SYNC 0x0Bu /* the frame does not start with the sync byte */
#define SC_ERR_NO_POLICY 0x0Cu /* the image carries no search policy (or one for another chamber count) */

/* SET_FAULT / hal_sim_set_fault(target, fault). */
#define SC_FAULT_TARGET_MUX SC_N_CH /* the mux: target N, the chamber count; targets 0..N-1 are the MPRLS of chamber i */
#define SC_FAULT_TARGET_ALL 0xFFu /* with fault NONE: clear every fault */
#define SC_FAULT_NONE 0u /* clear this target's fault */
#define SC_FAULT_NACK 1u /* device absent: its address is NACKed */
#define SC_FAULT_BUSY_FOREVER 2u /* MPRLS: the busy bit never clears */
#define SC_FAULT_INTEGRITY 3u /* MPRLS: status 0x04 set */
#define SC_FAULT_SATURATION 4u /* MPRLS: status 0x01 set */
#define SC_FAULT_NOT_POWERED 5u /* MPRLS: status 0x40 clear */
#define SC_FAULT_BUS_ERROR 6u /* every transaction with it ends in a bus error */
#define SC_FAULT_MAX 6u

/* INFO flags byte. */
#define SC_INFO_FLAG_TARED 0x01u /* a tare is in force */
#define SC_INFO_FLAG_TEXT_STREAM 0x02u /* the text stream is on */
#define SC_INFO_FLAG_BINARY_STREAM 0x04u /* the binary stream is on */
#define SC_INFO_FLAG_SIMULATED 0x08u /* simulated sensors: SET_SIM_PRESSURE and SET_FAULT work */
#define SC_INFO_FLAG_TRACE 0x10u /* TRACE is supported */
#define SC_INFO_FLAG_AUTO_TARED 0x20u /* the tare in force is the automatic one */
#define SC_INFO_FLAG_EXTENDED_TEXT 0x40u /* the text stream prints the extended line */

/* Text protocol: command bytes. */
#define SC_TEXT_START 0x73u /* 's': start the text stream */
#define SC_TEXT_IDLE 0x69u /* 'i': stop the text stream */
#define SC_TEXT_TARE 0x74u /* 't': tare by averaging, answered by a # line */
#define SC_TEXT_STATUS 0x3Fu /* '?': print the status lines (each starts with #) */
#define SC_TEXT_EXTENDED 0x65u /* 'e': toggle between the lab line and the extended line */

/* Sampling (SET_RATE). */
#define SC_SAMPLE_HZ_DEFAULT 144u /* sample rate after reset, Hz (the cup board's) */
#define SC_SAMPLE_HZ_DEFAULT_AVR 100u /* sample rate after reset on the ATmega328P boards (uno, emu-avr), Hz */
#define SC_SAMPLE_HZ_MAX 200u /* highest settable sample rate, Hz (0: cycles back to back) */

/* The I2C switch (SET_MUX). */
#define SC_MUX_ADDR 112u /* 7-bit address of the switch */
#define SC_MUX_PORTS_PCA9546A 4u /* ports of a PCA9546A */
#define SC_MUX_PORTS_PCA9548A 8u /* ports of a PCA9548A */
#define SC_MUX_PORTS_DEFAULT 4u /* mux ports after reset (a PCA9546A) when N <= 4 and every port of the channel map is below 4, else MUX_PORTS_PCA9548A */

/* Board ids (INFO byte 7). */
#define SC_BOARD_HOST 0u /* host */
#define SC_BOARD_EMU_ARM 1u /* emu-arm */
#define SC_BOARD_EMU_AVR 2u /* emu-avr */
#define SC_BOARD_FEATHER_ESP32S3 3u /* feather-esp32s3 */
#define SC_BOARD_UNO 4u /* uno */

/* Payload layouts: byte offsets (little-endian fields, no padding). */
#define SC_RECORD_LEN (16u + 9u * SC_N_CH)
#define SC_RECORD_OFF_CYCLE 0u /* u32 */
#define SC_RECORD_OFF_T_MS 4u /* u32 */
#define SC_RECORD_OFF_P_CPA 8u /* u32[N] */
#define SC_RECORD_OFF_GAUGE_CPA (8u + 4u * SC_N_CH) /* i32[N] */
#define SC_RECORD_OFF_RAW_STATUS (8u + 8u * SC_N_CH) /* u8[N] */
#define SC_RECORD_OFF_VALID (8u + 9u * SC_N_CH) /* u8 */
#define SC_RECORD_OFF_CUP (9u + 9u * SC_N_CH) /* u8 */
#define SC_RECORD_OFF_STATUS (10u + 9u * SC_N_CH) /* u16 */
#define SC_RECORD_OFF_EQ1 (12u + 9u * SC_N_CH) /* u16 */
#define SC_RECORD_OFF_MLP (14u + 9u * SC_N_CH) /* u16 */
#define SC_INFO_LEN (128u + 5u * SC_N_CH)
#define SC_INFO_OFF_PROTOCOL_VERSION 0u /* u8 */
#define SC_INFO_OFF_FIRMWARE_VERSION 1u /* u8[3] */
#define SC_INFO_OFF_CORE_VERSION 4u /* u8[3] */
#define SC_INFO_OFF_BOARD_ID 7u /* u8 */
#define SC_INFO_OFF_BOARD_NAME 8u /* char[16] */
#define SC_INFO_OFF_MODEL_HASH 24u /* u8[8] */
#define SC_INFO_OFF_FORMAT_VERSION 32u /* u8 */
#define SC_INFO_OFF_HEAD 33u /* u8 */
#define SC_INFO_OFF_N_LAYERS 34u /* u8 */
#define SC_INFO_OFF_DIMS 35u /* u8[8] */
#define SC_INFO_OFF_FLAGS 43u /* u8 */
#define SC_INFO_OFF_MAX_PAYLOAD 44u /* u16 */
#define SC_INFO_OFF_TRACE_LEN 46u /* u16 */
#define SC_INFO_OFF_N_TESTS 48u /* u8 */
#define SC_INFO_OFF_RESERVED 49u /* u8[3] */
#define SC_INFO_OFF_DEADBAND_CPA 52u /* u32 */
#define SC_INFO_OFF_TARE_CPA 56u /* i32[N] */
#define SC_INFO_OFF_STACK_UNUSED (56u + 4u * SC_N_CH) /* u32 */
#define SC_INFO_OFF_UPTIME_MS (60u + 4u * SC_N_CH) /* u32 */
#define SC_INFO_OFF_CYCLES (64u + 4u * SC_N_CH) /* u32 */
#define SC_INFO_OFF_COUNTERS (68u + 4u * SC_N_CH) /* u32[11] */
#define SC_INFO_OFF_CONTACT_CPA (112u + 4u * SC_N_CH) /* u32 */
#define SC_INFO_OFF_SEAL_CPA (116u + 4u * SC_N_CH) /* u32 */
#define SC_INFO_OFF_SAMPLE_HZ (120u + 4u * SC_N_CH) /* u16 */
#define SC_INFO_OFF_MUX_PORTS (122u + 4u * SC_N_CH) /* u8 */
#define SC_INFO_OFF_MUX_PORT (123u + 4u * SC_N_CH) /* u8[N] */
#define SC_INFO_OFF_RESERVED2 (123u + 5u * SC_N_CH) /* u8 */
#define SC_INFO_OFF_MISSED_DEADLINES (124u + 5u * SC_N_CH) /* u32 */
#define SC_ERROR_LEN 2u
#define SC_ERROR_OFF_CODE 0u /* u8 */
#define SC_ERROR_OFF_CMD 1u /* u8 */
#define SC_TARE_AVERAGE_LEN 1u
#define SC_TARE_AVERAGE_OFF_N 0u /* u8 */
#define SC_TARE_VALUES_LEN (4u * SC_N_CH)
#define SC_TARE_VALUES_OFF_TARE_CPA 0u /* i32[N] */
#define SC_PREDICT_REQUEST_LEN 1u
#define SC_PREDICT_REQUEST_OFF_N 0u /* u8 */
#define SC_PREDICT_VECTOR_LEN (4u * SC_N_CH)
#define SC_PREDICT_VECTOR_OFF_G_CPA 0u /* i32[N] */
#define SC_PREDICT_REPLY_LEN 1u
#define SC_PREDICT_REPLY_OFF_N 0u /* u8 */
#define SC_PREDICT_RESULT_LEN 4u
#define SC_PREDICT_RESULT_OFF_EQ1 0u /* u16 */
#define SC_PREDICT_RESULT_OFF_MLP 2u /* u16 */
#define SC_SET_SIM_PRESSURE_LEN (4u * SC_N_CH)
#define SC_SET_SIM_PRESSURE_OFF_P_CPA 0u /* u32[N] */
#define SC_SET_FAULT_LEN 2u
#define SC_SET_FAULT_OFF_TARGET 0u /* u8 */
#define SC_SET_FAULT_OFF_FAULT 1u /* u8 */
#define SC_SELFTEST_LEN 5u
#define SC_SELFTEST_OFF_N_VECTORS 0u /* u16 */
#define SC_SELFTEST_OFF_N_PASSED 2u /* u16 */
#define SC_SELFTEST_OFF_FIRST_FAILED 4u /* u8 */
#define SC_STREAM_START_LEN 1u
#define SC_STREAM_START_OFF_DECIMATION 0u /* u8 */
#define SC_STREAM_STOP_LEN 4u
#define SC_STREAM_STOP_OFF_SENT 0u /* u32 */
#define SC_TRACE_REQUEST_LEN (2u + 4u * SC_N_CH)
#define SC_TRACE_REQUEST_OFF_OFFSET 0u /* u16 */
#define SC_TRACE_REQUEST_OFF_G_CPA 2u /* i32[N] */
#define SC_TRACE_REPLY_LEN 5u
#define SC_TRACE_REPLY_OFF_TOTAL 0u /* u16 */
#define SC_TRACE_REPLY_OFF_OFFSET 2u /* u16 */
#define SC_TRACE_REPLY_OFF_COUNT 4u /* u8 */
#define SC_TRACE_VALUE_LEN 4u
#define SC_TRACE_VALUE_OFF_VALUE 0u /* i32 */
#define SC_SET_DEADBAND_LEN 4u
#define SC_SET_DEADBAND_OFF_DEADBAND_CPA 0u /* u32 */
#define SC_SET_THRESHOLDS_LEN 8u
#define SC_SET_THRESHOLDS_OFF_CONTACT_CPA 0u /* u32 */
#define SC_SET_THRESHOLDS_OFF_SEAL_CPA 4u /* u32 */
#define SC_SET_RATE_LEN 2u
#define SC_SET_RATE_OFF_HZ 0u /* u16 */
#define SC_SET_MUX_LEN (1u + 1u * SC_N_CH)
#define SC_SET_MUX_OFF_PORTS 0u /* u8 */
#define SC_SET_MUX_OFF_PORT 1u /* u8[N] */
#define SC_POLICY_STEP_REQUEST_LEN 1u
#define SC_POLICY_STEP_REQUEST_OFF_RESET 0u /* u8 */
#define SC_POLICY_STEP_LEN (11u + 4u * SC_N_CH)
#define SC_POLICY_STEP_OFF_CYCLE 0u /* u32 */
#define SC_POLICY_STEP_OFF_GAUGE_CPA 4u /* i32[N] */
#define SC_POLICY_STEP_OFF_VALID (4u + 4u * SC_N_CH) /* u8 */
#define SC_POLICY_STEP_OFF_CUP (5u + 4u * SC_N_CH) /* u8 */
#define SC_POLICY_STEP_OFF_STATUS (6u + 4u * SC_N_CH) /* u16 */
#define SC_POLICY_STEP_OFF_COMMAND (8u + 4u * SC_N_CH) /* u16 */
#define SC_POLICY_STEP_OFF_FRAMES (10u + 4u * SC_N_CH) /* u8 */

/* PREDICT batch bound: the most vectors whose request fits SC_MAX_PAYLOAD (14 for 4
 * chambers); the reply of as many results fits as well. */
#define SC_PREDICT_MAX ((SC_MAX_PAYLOAD - SC_PREDICT_REQUEST_LEN) / SC_PREDICT_VECTOR_LEN)

/* Error counters, in INFO's order. */
typedef struct {
    uint32_t frames_ok; /* frames received whole (sync and CRC good) and dispatched */
    uint32_t crc_errors; /* frames with a bad CRC-16 */
    uint32_t framing_errors; /* BAD_COBS, TOO_SHORT and BAD_SYNC */
    uint32_t oversize; /* frames longer than the largest frame */
    uint32_t unknown_cmd; /* unknown commands */
    uint32_t bad_length; /* payloads of the wrong length */
    uint32_t garbage; /* bytes ignored in TEXT state */
    uint32_t rx_timeouts; /* frames abandoned after RX_TIMEOUT_MS of silence */
    uint32_t i2c_errors; /* failed I2C transactions */
    uint32_t busy_timeouts; /* MPRLS busy timeouts */
    uint32_t status_errors; /* MPRLS status errors (integrity, saturation, power, reserved bits, range) */
} sc_counters_t;

#define SC_N_COUNTERS 11u

/* Writes the counters little-endian, field by field, in INFO's order (each field
 * found by its offsetof, so a new counter in the spec is never skipped). */
static inline void sc_put_counters(uint8_t *out, const sc_counters_t *c)
{
    static const uint8_t offsets[SC_N_COUNTERS] = {
        (uint8_t)offsetof(sc_counters_t, frames_ok),
        (uint8_t)offsetof(sc_counters_t, crc_errors),
        (uint8_t)offsetof(sc_counters_t, framing_errors),
        (uint8_t)offsetof(sc_counters_t, oversize),
        (uint8_t)offsetof(sc_counters_t, unknown_cmd),
        (uint8_t)offsetof(sc_counters_t, bad_length),
        (uint8_t)offsetof(sc_counters_t, garbage),
        (uint8_t)offsetof(sc_counters_t, rx_timeouts),
        (uint8_t)offsetof(sc_counters_t, i2c_errors),
        (uint8_t)offsetof(sc_counters_t, busy_timeouts),
        (uint8_t)offsetof(sc_counters_t, status_errors),
    };
    uint8_t i;
    for (i = 0; i < SC_N_COUNTERS; i++) {
        uint32_t v;
        memcpy(&v, (const uint8_t *)c + offsets[i], sizeof v);
        out[4u * i] = (uint8_t)v;
        out[4u * i + 1u] = (uint8_t)(v >> 8);
        out[4u * i + 2u] = (uint8_t)(v >> 16);
        out[4u * i + 3u] = (uint8_t)(v >> 24);
    }
}

#endif /* SMARTCUP_SC_PROTO_H */

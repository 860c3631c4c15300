/*
 * Binary protocol constants (protocol version 2). The normative description
 * is docs/protocol.md; Python mirrors these numbers in smartcup.hil.protocol
 * (a test parses this file and compares).
 */
#ifndef SMARTCUP_SC_PROTO_H
#define SMARTCUP_SC_PROTO_H

#define SC_PROTO_VERSION 2u

/* Raw frame: [0x00 sync][cmd][seq][payload 0..SC_MAX_PAYLOAD][crc16 LE] */
#define SC_MAX_PAYLOAD 240u
#define SC_RAW_OVERHEAD 5u /* sync + cmd + seq + 2 CRC bytes */
#define SC_MAX_RAW (SC_MAX_PAYLOAD + SC_RAW_OVERHEAD)          /* 245 */
#define SC_MAX_ENCODED (SC_MAX_RAW + (SC_MAX_RAW + 253u) / 254u) /* 246 */
#define SC_RX_TIMEOUT_MS 100u

/* Requests (host -> device). Replies carry cmd | 0x80 and the same seq. */
#define SC_CMD_PING 0x01u
#define SC_CMD_INFO 0x02u
#define SC_CMD_TARE 0x03u
#define SC_CMD_PREDICT 0x04u
#define SC_CMD_SAMPLE 0x05u
#define SC_CMD_SET_SIM_PRESSURE 0x06u
#define SC_CMD_SET_FAULT 0x07u
#define SC_CMD_SELFTEST 0x08u
#define SC_CMD_STREAM_START 0x09u
#define SC_CMD_STREAM_STOP 0x0Au
#define SC_CMD_TRACE 0x0Bu
#define SC_CMD_SET_DEADBAND 0x0Cu
#define SC_CMD_SET_THRESHOLDS 0x0Du
#define SC_REPLY_FLAG 0x80u
#define SC_CMD_STREAM_DATA 0xA0u /* unsolicited, device -> host */
#define SC_CMD_ERROR 0xFFu       /* error reply */

/* Error codes (first payload byte of an SC_CMD_ERROR frame). */
#define SC_ERR_BAD_CRC 0x01u
#define SC_ERR_BAD_COBS 0x02u
#define SC_ERR_TOO_SHORT 0x03u
#define SC_ERR_OVERSIZE 0x04u
#define SC_ERR_UNKNOWN_CMD 0x05u
#define SC_ERR_BAD_LENGTH 0x06u
#define SC_ERR_UNSUPPORTED 0x07u
#define SC_ERR_BUSY 0x08u
#define SC_ERR_BAD_VALUE 0x09u
#define SC_ERR_SENSOR 0x0Au
#define SC_ERR_BAD_SYNC 0x0Bu

/* PREDICT batch bound: 1 + 16 * n <= SC_MAX_PAYLOAD. */
#define SC_PREDICT_MAX 14u
/* TARE averaging: default and maximum sample count. */
#define SC_TARE_DEFAULT_N 8u
#define SC_TARE_MAX_N 32u
#define SC_TARE_MAX_CPA 17236893L /* explicit tare range: the sensor's 0..25 psi */
#define SC_DEADBAND_DEFAULT_CPA 1000u /* 10 Pa */
#define SC_DEADBAND_MAX_CPA 17236893u

/* SET_FAULT / hal_sim_set_fault(target, fault). */
#define SC_FAULT_TARGET_MUX 4u   /* targets 0..3 = MPRLS of chamber i */
#define SC_FAULT_TARGET_ALL 0xFFu /* with SC_FAULT_NONE: clear everything */
#define SC_FAULT_NONE 0u
#define SC_FAULT_NACK 1u         /* device absent: address NACK */
#define SC_FAULT_BUSY_FOREVER 2u /* MPRLS: busy bit never clears */
#define SC_FAULT_INTEGRITY 3u    /* MPRLS: status 0x04 set */
#define SC_FAULT_SATURATION 4u   /* MPRLS: status 0x01 set */
#define SC_FAULT_NOT_POWERED 5u  /* MPRLS: status 0x40 clear */
#define SC_FAULT_BUS_ERROR 6u    /* any transaction with it: bus error */
#define SC_FAULT_MAX 6u

#endif /* SMARTCUP_SC_PROTO_H */

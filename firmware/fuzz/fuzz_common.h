/*
 * Shared parts of the libFuzzer targets (fuzz_frame.c, fuzz_dispatch.c):
 * the fuzz HAL's buffers, and an output checker written independently of
 * the firmware (its own COBS decoder and CRC) that enforces the invariants
 * of docs/protocol.md on everything the device sends.
 */
#ifndef SMARTCUP_FUZZ_COMMON_H
#define SMARTCUP_FUZZ_COMMON_H

#include <stddef.h>
#include <stdint.h>

#include "sc_chambers.h"

#define FZ_OUT_CAP (1u << 18)
#define FZ_MAX_FRAMES 512u

/* fuzz_hal.c: virtual clock, UART output buffer, UART input. */
extern uint32_t fz_now;
extern uint8_t fz_out[FZ_OUT_CAP];
extern size_t fz_out_len;
extern const uint8_t *fz_in;
extern size_t fz_in_len, fz_in_pos;

typedef struct {
    uint8_t cmd, seq;
    size_t len;
    uint8_t payload[256];
} fz_frame_t;

typedef struct {
    uint32_t cycle, t_ms, p[SC_N_CH];
    int32_t g[SC_N_CH];
    uint8_t raw_status[SC_N_CH], valid, cup;
    uint16_t status, eq1, mlp;
} fz_record_t;

/* Prints the message and aborts: libFuzzer reports a crash and saves the input. */
void fz_fail(const char *msg);
#define FZ_ASSERT(c, msg) \
    do { \
        if (!(c)) { \
            fz_fail(msg); \
        } \
    } while (0)

uint16_t fz_crc16(const uint8_t *d, size_t n);
/* Independent COBS decoder (docs/protocol.md): -1 on error. */
long fz_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap);
/* Encodes 0x00 | COBS(0x00 cmd seq payload crc) | 0x00 into out (cap >= 260 + len);
 * returns the number of bytes. crc_xor != 0 corrupts the CRC. */
size_t fz_encode_frame(uint8_t cmd, uint8_t seq, const uint8_t *p, size_t len, uint16_t crc_xor,
                       uint8_t *out);

/* Consumes fz_out: splits at 0x00; every chunk starting with 0x01 must be a
 * well-formed frame (COBS, length >= 5, sync 0, CRC) whose cmd is a reply of
 * this protocol with the payload length and ranges its cmd specifies; every
 * other chunk must be complete text lines (comment lines or stream lines
 * consistent with their status field). Frames go into frames[] (up to cap);
 * returns their number. */
size_t fz_take_output(fz_frame_t *frames, size_t cap);
/* Decodes and checks a sample record of SC_RECORD_LEN bytes (generic consistency:
 * invalid chambers report 0, status bits agree with the valid mask, angles only
 * when all N chambers are valid and tared). */
void fz_record(const uint8_t *p, fz_record_t *r);
/* The reply to PING / the last frame: 1 if frames[] holds f. */
int fz_same_frame(const fz_frame_t *f, uint8_t cmd, uint8_t seq, const uint8_t *p, size_t len);

#endif

#ifndef SMARTCUP_COBS_H
#define SMARTCUP_COBS_H
#include <stddef.h>
#include <stdint.h>
/*
 * COBS (Cheshire & Baker), written by hand; bit-exact with
 * smartcup.hil.protocol.cobs_encode/cobs_decode (tests compare them).
 * Encoding of n bytes is at most n + n/254 + 1 bytes and contains no 0x00.
 */
#define SC_COBS_MAX_ENCODED(n) ((n) + (n) / 254u + 1u)
/* Encodes src[0..len) into dst (capacity cap). Returns the encoded length,
 * or 0 if cap is too small. */
size_t sc_cobs_encode(const uint8_t *src, size_t len, uint8_t *dst, size_t cap);
/* Decodes buf[0..len) in place (output never overtakes input). Returns the
 * decoded length, or -1 on malformed input (a 0x00 byte, or a code byte
 * pointing past the end). */
long sc_cobs_decode_inplace(uint8_t *buf, size_t len);
#endif

/*
 * COBS encoder/decoder, written by hand. Must stay bit-exact with the Python
 * implementation in hil/protocol.py (tests round-trip through both).
 */
#include "cobs.h"

size_t sc_cobs_encode(const uint8_t *src, size_t len, uint8_t *dst, size_t cap)
{
    size_t out = 1, code_pos = 0, i;
    uint8_t code = 1;
    if (cap == 0) {
        return 0;
    }
    for (i = 0; i < len; i++) {
        if (src[i] == 0) {
            dst[code_pos] = code;
            if (out >= cap) {
                return 0;
            }
            code_pos = out++;
            code = 1;
        } else {
            if (out >= cap) {
                return 0;
            }
            dst[out++] = src[i];
            code++;
            if (code == 0xFFu) {
                dst[code_pos] = code;
                if (out >= cap) {
                    return 0;
                }
                code_pos = out++;
                code = 1;
            }
        }
    }
    dst[code_pos] = code;
    return out;
}

long sc_cobs_decode_inplace(uint8_t *buf, size_t len)
{
    size_t in = 0, out = 0;
    while (in < len) {
        uint8_t code = buf[in++];
        size_t k;
        if (code == 0) {
            return -1;
        }
        if ((size_t)(code - 1u) > len - in) {
            return -1;
        }
        for (k = 1; k < code; k++) {
            uint8_t b = buf[in++];
            if (b == 0) {
                return -1;
            }
            buf[out++] = b;
        }
        if (code != 0xFFu && in < len) {
            buf[out++] = 0;
        }
    }
    return (long)out;
}

/* Integer atan2 in centidegrees (docs/fixed-point.md, "Integer atan2"). */
#include "smartcup.h"
#include "sc_kernels.h" /* SC_DIV_Q16: a faster exact division where the target has one */

/* T[k] = round(degrees(atan(k / 64)) * 1024), k = 0..64: units of 1/1024 degree. */
static const uint16_t sc_atan_table[65] SC_PROGMEM = {
    0, 917, 1833, 2748, 3662, 4574, 5484, 6392, 7296, 8197, 9094,
    9986, 10875, 11758, 12635, 13507, 14373, 15233, 16086, 16932, 17771, 18602,
    19426, 20242, 21049, 21849, 22640, 23423, 24196, 24962, 25718, 26465, 27203,
    27931, 28651, 29361, 30062, 30754, 31437, 32110, 32774, 33428, 34073, 34710,
    35337, 35955, 36564, 37164, 37755, 38337, 38911, 39476, 40032, 40580, 41120,
    41651, 42174, 42690, 43197, 43696, 44188, 44672, 45149, 45618, 46080};

uint16_t sc_atan2_cdeg(int32_t y, int32_t x)
{
    /* magnitudes in uint32: defined for INT32_MIN too */
    uint32_t ax = x < 0 ? (uint32_t)0 - (uint32_t)x : (uint32_t)x;
    uint32_t ay = y < 0 ? (uint32_t)0 - (uint32_t)y : (uint32_t)y;
    uint32_t num, den, r, a, big;
    uint16_t c; /* 0..36000 before the wrap: big < 368640 */
    uint8_t swap, k;

    if (ax == 0 && ay == 0) {
        return 0;
    }
    if (ay > ax) {
        num = ax;
        den = ay;
        swap = 1;
    } else {
        num = ay;
        den = ax;
        swap = 0;
    }
    /* r = floor(num * 65536 / den), num <= den <= 2^31: 16 steps of restoring
     * division (rem < den <= 2^31, so rem << 1 fits in uint32). */
    if (num == den) {
        r = 65536u;
    } else {
#if defined(SC_DIV_Q16)
        r = SC_DIV_Q16(num, den);
        (void)k;
#else
        uint32_t rem = num;
        r = 0;
        for (k = 0; k < 16; k++) {
            rem <<= 1;
            r <<= 1;
            if (rem >= den) {
                rem -= den;
                r |= 1u;
            }
        }
#endif
    }
    /* a = T[i] + round((T[i+1] - T[i]) * f / 1024), i = r >> 10, f = r & 1023 */
#if defined(__AVR__)
    /* The same values in 16-bit steps where they fit (avr-gcc shifts 32-bit values
     * by 10 in loops and multiplies them by __mulsi3): r <= 65536, so r >> 10 =
     * (r >> 8) >> 2 <= 64 and f = r & 1023; (t1 - t0) f < 2^10 * 2^10 and
     * floor(x / 1024) = floor(floor(x / 256) / 4); and (big * 100 + 512) >> 10 =
     * (big * 25 + 128) >> 8 (numerator and denominator divided by 4), big * 25 <
     * 368640 * 25 < 2^24, c <= 36000. */
    {
        uint16_t i = (uint16_t)((uint16_t)(r >> 8) >> 2);
        uint16_t f = (uint16_t)r & 1023u;
        if (i == 64u) {
            a = SC_READ_U16(&sc_atan_table[64]);
        } else {
            uint16_t t0 = SC_READ_U16(&sc_atan_table[i]);
            uint16_t d = (uint16_t)(SC_READ_U16(&sc_atan_table[i + 1u]) - t0);
            a = t0 + (uint16_t)((uint16_t)(((uint32_t)d * f + 512u) >> 8) >> 2);
        }
    }
#else
    {
        uint32_t i = r >> 10;
        uint32_t f = r & 1023u;
        if (i == 64u) {
            a = SC_READ_U16(&sc_atan_table[64]);
        } else {
            uint32_t t0 = SC_READ_U16(&sc_atan_table[i]);
            uint32_t t1 = SC_READ_U16(&sc_atan_table[i + 1u]);
            a = t0 + (((t1 - t0) * f + 512u) >> 10);
        }
    }
#endif
    if (swap) {
        a = 92160u - a;
    }
    if (x >= 0) {
        big = y >= 0 ? a : 368640u - a;
    } else {
        big = y >= 0 ? 184320u - a : 184320u + a;
    }
#if defined(__AVR__)
    c = (uint16_t)((big * 25u + 128u) >> 8); /* = (big * 100 + 512) >> 10, see above */
#else
    c = (uint16_t)((big * 100u + 512u) >> 10);
#endif
    if (c >= 36000u) {
        c = (uint16_t)(c - 36000u);
    }
    return c;
}

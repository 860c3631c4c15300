/* Integer atan2 in centidegrees (docs/fixed-point.md, "Integer atan2"). On AVR the
 * function is sc_atan2_avr.S (the same steps in assembler), which reads this table. */
#include "smartcup.h"
#include "sc_kernels.h" /* SC_DIV_Q16: a faster exact division where the target has one */

#if defined(__AVR__)
/* read by sc_atan2_avr.S */
extern const uint16_t sc_atan_table[65];
#define SC_ATAN_TABLE_LINKAGE
#else
#define SC_ATAN_TABLE_LINKAGE static
#endif

/* T[k] = round(degrees(atan(k / 64)) * 1024), k = 0..64: units of 1/1024 degree. */
SC_ATAN_TABLE_LINKAGE const uint16_t sc_atan_table[65] SC_PROGMEM = {
    0, 917, 1833, 2748, 3662, 4574, 5484, 6392, 7296, 8197, 9094,
    9986, 10875, 11758, 12635, 13507, 14373, 15233, 16086, 16932, 17771, 18602,
    19426, 20242, 21049, 21849, 22640, 23423, 24196, 24962, 25718, 26465, 27203,
    27931, 28651, 29361, 30062, 30754, 31437, 32110, 32774, 33428, 34073, 34710,
    35337, 35955, 36564, 37164, 37755, 38337, 38911, 39476, 40032, 40580, 41120,
    41651, 42174, 42690, 43197, 43696, 44188, 44672, 45149, 45618, 46080};

#if !defined(__AVR__)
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
    if (swap) {
        a = 92160u - a;
    }
    if (x >= 0) {
        big = y >= 0 ? a : 368640u - a;
    } else {
        big = y >= 0 ? 184320u - a : 184320u + a;
    }
    c = (uint16_t)((big * 100u + 512u) >> 10);
    if (c >= 36000u) {
        c = (uint16_t)(c - 36000u);
    }
    return c;
}
#endif /* !__AVR__ */

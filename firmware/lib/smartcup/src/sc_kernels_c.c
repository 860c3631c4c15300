/*
 * Portable optimised kernels of the smartcup core (C99, integer only); bit-exact
 * with sc_dense_ref / sc_requant_ref (tests/test_bench_kernels.py).
 *
 * sc_dense_rows2: two output rows per pass, so each activation is loaded once for
 * both rows; the same sums as the reference in the same order (exact: the export
 * proves every partial sum below 2^31).
 *
 * sc_requant_split: the requantisation in 32-bit arithmetic, for cores without a
 * 32x32->64 multiplier (Cortex-M0+, AVR). For acc = t > 0, m < 2^15 and
 * 16 <= s <= 46, split t = th * 2^16 + tl (th < 2^15, tl < 2^16):
 * P = th * m < 2^30 and Q = tl * m < 2^31, and with V = t * m + 2^(s-1):
 *   s == 16: floor(V / 2^16) = P + floor((Q + 2^15) / 2^16)
 *   s >= 17: floor(V / 2^16) = P + floor(Q / 2^16) + 2^(s-17)
 * (2^(s-1) is then a multiple of 2^16), all below 2^31; then
 * floor(V / 2^s) = floor(floor(V / 2^16) / 2^(s-16)) (floors compose).
 * s >= 47: V < 2^46 + 2^(s-1) <= 2^s, so the result is 0. t <= 0 (m >= 0):
 * V < 2^s, the result is <= 0 and ReLU makes it 0. 0 <= s <= 15: t >= 2^16 gives
 * t * m >= 2^16 * 2^14 = 2^30 >= 32768 * 2^s (saturated) unless m == 0; else
 * t * m < 2^31 and V fits in uint32 (for s == 0 the result is t * m). A multiplier
 * outside 0 <= m < 2^15 (format 1 writes 2^14 <= m < 2^15) takes the reference
 * formula.
 */
#include "sc_internal.h"
#include "sc_kernels.h"
#include "smartcup.h"

void sc_dense_rows2(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                    uint16_t n_out, int32_t *acc)
{
    uint16_t j = 0;
    for (; (uint16_t)(j + 2u) <= n_out; j += 2u) {
        const int8_t *w0 = w + (size_t)j * n_in;
        const int8_t *w1 = w0 + n_in;
        int32_t s0 = SC_READ_I32(&b[j]);
        int32_t s1 = SC_READ_I32(&b[j + 1u]);
        uint16_t i;
        for (i = 0; i < n_in; i++) {
            int32_t x = in[i];
            s0 += (int32_t)SC_READ_I8(&w0[i]) * x;
            s1 += (int32_t)SC_READ_I8(&w1[i]) * x;
        }
        acc[j] = s0;
        acc[j + 1u] = s1;
    }
    for (; j < n_out; j++) {
        const int8_t *w0 = w + (size_t)j * n_in;
        int32_t s0 = SC_READ_I32(&b[j]);
        uint16_t i;
        for (i = 0; i < n_in; i++) {
            s0 += (int32_t)SC_READ_I8(&w0[i]) * (int32_t)in[i];
        }
        acc[j] = s0;
    }
}

#if defined(__GNUC__)
#define SC_NOINLINE __attribute__((noinline))
#else
#define SC_NOINLINE
#endif

/* The reference formula, out of line so the fast loop keeps its registers. */
static SC_NOINLINE uint32_t requant_slow(int32_t t, int32_t mj, uint8_t sh)
{
    int64_t v = sc_rshift_round64((int64_t)t * mj, sh);
    return v < 0 ? 0u : (v > SC_ACT_MAX ? (uint32_t)SC_ACT_MAX : (uint32_t)v);
}

void sc_requant_split(const int32_t *acc, const int32_t *m, const uint8_t *s, uint16_t n,
                      int16_t *out)
{
    uint16_t j;
    for (j = 0; j < n; j++) {
        int32_t t = acc[j];
        uint32_t sh = SC_READ_U8(&s[j]);
        int32_t mj = SC_READ_I32(&m[j]);
        uint32_t r;
        if ((uint32_t)mj >= 32768u) {
            r = requant_slow(t, mj, (uint8_t)sh); /* not a format-1 multiplier */
        } else if (t <= 0 || sh >= 47u) {
            r = 0;
        } else if (sh >= 17u) {
            uint32_t mm = (uint32_t)mj;
            uint32_t hi = ((uint32_t)t >> 16) * mm + ((((uint32_t)t & 0xFFFFu) * mm) >> 16) +
                          ((uint32_t)1 << (sh - 17u));
            r = hi >> (sh - 16u);
        } else if (sh == 16u) {
            uint32_t mm = (uint32_t)mj;
            r = ((uint32_t)t >> 16) * mm + (((((uint32_t)t & 0xFFFFu) * mm) + 0x8000u) >> 16);
        } else if ((uint32_t)t >> 16) {
            r = (uint32_t)SC_ACT_MAX; /* t * m >= 2^30 >= 32768 * 2^s */
            if (mj == 0) {
                r = 0;
            }
        } else {
            uint32_t v = (uint32_t)t * (uint32_t)mj; /* < 2^16 * 2^15 */
            if (sh != 0u) {
                v = (v + ((uint32_t)1 << (sh - 1u))) >> sh;
            }
            r = v;
        }
        out[j] = (int16_t)(r > (uint32_t)SC_ACT_MAX ? (uint32_t)SC_ACT_MAX : r);
    }
}

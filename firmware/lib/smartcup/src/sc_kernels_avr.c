/*
 * Optimised AVR dense kernel of the smartcup core (bit-exact with sc_dense_ref;
 * tests/test_bench_kernels.py runs it in simavr against the Python reference).
 *
 * sc_dense_avr: the hidden layers' activations are non-negative (0..32767), the
 * weights int8. With w' = w + 128 (0..255, one SUBI) every product is unsigned,
 * so the 8x8 MUL results need no sign extension:
 *   sum_i w_i a_i = sum_i w'_i a_i - 128 * sum_i a_i,
 *   sum_i w'_i a_i = L + 256 H,  L = sum w'_i lo(a_i),  H = sum w'_i hi(a_i),
 * with L, H kept in 24-bit register accumulators (for n <= 128 inputs:
 * L <= 128 * 255 * 255 < 2^24, H <= 128 * 255 * 127 < 2^22). 128 * sum a is
 * computed once per layer. Per MAC: LPM, SUBI, 2 x LD, 2 x (MUL + ADD/ADC/ADC),
 * loop share: 19.5 cycles. The final sum b + L + 256 H - 128 sum a is the
 * reference's sum exactly (the export proves it below 2^31 in magnitude).
 * A layer with a negative activation (the input layer) and n <= 32 runs on
 * a + 32768 (unsigned) and subtracts 32768 * sum_i w_i per row
 * (sc_dense_avr_even); sc_dense_avr sends an odd or larger n to sc_dense_ref.
 *
 * sc_requant_avr: sc_requant_split's formula (see sc_kernels_c.c) in 32-bit
 * arithmetic only, shaped for avr-gcc (see below).
 */
#include "sc_internal.h"
#include "sc_kernels.h"
#include "smartcup.h"

#if defined(__AVR__)

#include <avr/pgmspace.h>
#include <string.h>

/* acc[j] = b[j] + sum_i w[j][i] * a_i for unsigned 16-bit inputs a (n even,
 * 2 <= n <= 128, and sum w' a < 2^31, which holds for n <= 32 or a < 2^15);
 * with sub32768 set, a_i = in_i + 32768 and the result is for in_i: the row's
 * 32768 * sum_i w_i is subtracted. */
static void dense_unsigned(const int8_t *w, const int32_t *b, const uint16_t *in, uint16_t n_in,
                           uint16_t n_out, int32_t *acc, uint8_t sub32768)
{
    uint16_t i, j;
    uint32_t sum_a = 0;
    const int8_t *row = w;
    uint32_t corr;

    for (i = 0; i < n_in; i++) {
        sum_a += in[i];
    }
    corr = sum_a << 7; /* <= 128 * 65535 * 128 < 2^31 */
    for (j = 0; j < n_out; j++, row += n_in) {
        uint32_t lo = 0, hi = 0;
        uint32_t v = (uint32_t)SC_READ_I32(&b[j]) - corr; /* modulo 2^32 */
        const uint16_t *a = in;
        const int8_t *p = row;
        uint8_t cnt = (uint8_t)(n_in >> 1);
        uint8_t wq, al, ah, zero;
        int32_t r;
        __asm__ volatile(
            "clr %[z]\n"
            "1:\n\t"
            "lpm %[wq], Z+\n\t"
            "subi %[wq], 0x80\n\t"
            "ld %[al], X+\n\t"
            "ld %[ah], X+\n\t"
            "mul %[wq], %[al]\n\t"
            "add %A[lo], r0\n\t"
            "adc %B[lo], r1\n\t"
            "adc %C[lo], %[z]\n\t"
            "mul %[wq], %[ah]\n\t"
            "add %A[hi], r0\n\t"
            "adc %B[hi], r1\n\t"
            "adc %C[hi], %[z]\n\t"
            "lpm %[wq], Z+\n\t"
            "subi %[wq], 0x80\n\t"
            "ld %[al], X+\n\t"
            "ld %[ah], X+\n\t"
            "mul %[wq], %[al]\n\t"
            "add %A[lo], r0\n\t"
            "adc %B[lo], r1\n\t"
            "adc %C[lo], %[z]\n\t"
            "mul %[wq], %[ah]\n\t"
            "add %A[hi], r0\n\t"
            "adc %B[hi], r1\n\t"
            "adc %C[hi], %[z]\n\t"
            "dec %[cnt]\n\t"
            "brne 1b\n\t"
            "clr __zero_reg__\n\t"
            /* v += lo + (hi << 8), modulo 2^32 (lo < 2^24, hi < 2^24) */
            "add %A[v], %A[lo]\n\t"
            "adc %B[v], %B[lo]\n\t"
            "adc %C[v], %C[lo]\n\t"
            "adc %D[v], %[z]\n\t"
            "add %B[v], %A[hi]\n\t"
            "adc %C[v], %B[hi]\n\t"
            "adc %D[v], %C[hi]\n\t"
            : [lo] "+r"(lo), [hi] "+r"(hi), [v] "+r"(v), [cnt] "+r"(cnt), [wq] "=&d"(wq),
              [al] "=&r"(al), [ah] "=&r"(ah), [z] "=&r"(zero), "+z"(p), "+x"(a)
            :
            : "r0", "memory");
        /* v = b + sum_i w_i a_i modulo 2^32; the export proves the true value is below
         * 2^31 in magnitude, so its bits are the int32 result (copied, not converted) */
        if (sub32768) {
            int16_t sw = 0;
            for (i = 0; i < n_in; i++) {
                sw += SC_READ_I8(&row[i]);
            }
            v -= (uint32_t)((int32_t)sw * 32768L); /* |sw| <= 32 * 128: no overflow */
        }
        memcpy(&r, &v, sizeof r);
        acc[j] = r;
    }
}

/* 2 <= n_in <= 128, n_in even, and n_in <= 32 if an input is negative: no fallback,
 * so an image whose layers all qualify (sc_kernels.h checks the model's dims at
 * compile time) does not link sc_dense_ref. */
void sc_dense_avr_even(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                       uint16_t n_out, int32_t *acc)
{
    uint16_t i;
    uint16_t biased[32];
    uint8_t nonneg = 1;

    for (i = 0; i < n_in; i++) {
        if (in[i] < 0) {
            nonneg = 0;
        }
    }
    if (nonneg) {
        dense_unsigned(w, b, (const uint16_t *)in, n_in, n_out, acc, 0);
    } else {
        for (i = 0; i < n_in; i++) {
            biased[i] = (uint16_t)((uint16_t)in[i] ^ 0x8000u); /* in + 32768 */
        }
        dense_unsigned(w, b, biased, n_in, n_out, acc, 1);
    }
}

void sc_dense_avr(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                  uint16_t n_out, int32_t *acc)
{
    uint16_t i;
    uint8_t ok = n_in != 0u && n_in <= 128u && !(n_in & 1u);

    for (i = 0; ok && n_in > 32u && i < n_in; i++) {
        if (in[i] < 0) {
            ok = 0;
        }
    }
    if (ok) {
        sc_dense_avr_even(w, b, in, n_in, n_out, acc);
    } else {
        sc_dense_ref(w, b, in, n_in, n_out, acc);
    }
}

/* 16 x 16 -> 32 unsigned multiply: four MULs (avr-gcc 5 calls __mulsi3 here). */
static inline uint32_t mul_u16(uint16_t a, uint16_t b)
{
    uint32_t r;
    __asm__("mul %A1, %A2\n\t"
            "movw %A0, r0\n\t"
            "mul %B1, %B2\n\t"
            "movw %C0, r0\n\t"
            "mul %A1, %B2\n\t"
            "add %B0, r0\n\t"
            "adc %C0, r1\n\t"
            "clr r1\n\t"
            "adc %D0, r1\n\t"
            "mul %B1, %A2\n\t"
            "add %B0, r0\n\t"
            "adc %C0, r1\n\t"
            "clr r1\n\t"
            "adc %D0, r1\n\t"
            : "=&r"(r)
            : "r"(a), "r"(b)
            : "r0");
    return r;
}

static const uint16_t sc_pow2_16[16] PROGMEM = {
    1u, 2u, 4u, 8u, 16u, 32u, 64u, 128u, 256u, 512u, 1024u, 2048u, 4096u, 8192u, 16384u, 32768u};

/* Requantisation for AVR, in 32-bit arithmetic only (no int64 code is linked), for
 * the format's multipliers 2^14 <= m < 2^15 (docs/fixed-point.md; the export never
 * writes others) and every shift 0..255. With t = acc > 0, V = t * m + 2^(s-1):
 *   16 <= s <= 46: sc_requant_split's formula (see sc_kernels_c.c), the shift by
 *                  s - 16 split into a byte move and at most 7 bit shifts;
 *   s >= 47:       V < 2^46 + 2^(s-1) <= 2^s: 0;
 *   0 <= s <= 15:  t >= 2^16 gives t * m >= 2^30 >= 32768 * 2^s: saturated;
 *                  else V = tl * m + 2^(s-1) < 2^31 + 2^14 fits in uint32 (for
 *                  s == 0 the result is t * m itself).
 * t <= 0: V < 2^(s-1) + 1 <= 2^s, result <= 0: ReLU gives 0. */
void sc_requant_avr(const int32_t *acc, const int32_t *m, const uint8_t *s, uint16_t n,
                    int16_t *out)
{
    uint16_t j;
    for (j = 0; j < n; j++) {
        int32_t t = acc[j];
        uint8_t sh = SC_READ_U8(&s[j]);
        uint16_t mm = (uint16_t)SC_READ_I32(&m[j]);
        uint16_t r;
        if (t <= 0 || sh >= 47u) {
            r = 0;
        } else if (sh >= 16u) {
            uint32_t p = mul_u16((uint16_t)((uint32_t)t >> 16), mm);
            uint32_t q = mul_u16((uint16_t)t, mm);
            uint8_t e = (uint8_t)(sh - 16u); /* 0..30 */
            uint32_t hi;
            if (e == 0u) {
                hi = p + (uint16_t)((q + 0x8000u) >> 16);
            } else {
                hi = p + (uint16_t)(q >> 16);
                if (e <= 16u) {
                    hi += pgm_read_word(&sc_pow2_16[e - 1u]); /* 2^(s-17) */
                } else {
                    hi += (uint32_t)pgm_read_word(&sc_pow2_16[e - 17u]) << 16;
                }
                while (e >= 8u) {
                    hi >>= 8;
                    e = (uint8_t)(e - 8u);
                }
                hi >>= e;
            }
            r = hi > (uint32_t)SC_ACT_MAX ? (uint16_t)SC_ACT_MAX : (uint16_t)hi;
        } else if ((uint32_t)t >> 16) {
            r = SC_ACT_MAX;
        } else {
            uint32_t v = mul_u16((uint16_t)t, mm);
            if (sh != 0u) {
                v = (v + ((uint32_t)1 << (sh - 1u))) >> sh;
            }
            r = v > (uint32_t)SC_ACT_MAX ? (uint16_t)SC_ACT_MAX : (uint16_t)v;
        }
        out[j] = (int16_t)r;
    }
}

#else

/* ISO C: a translation unit must not be empty. */
typedef int sc_kernels_avr_unused;

#endif /* __AVR__ */

/*
 * Optimised AVR dense kernel of the smartcup core (bit-exact with sc_dense_ref;
 * tests/test_bench_kernels.py runs it in simavr against the Python reference).
 *
 * sc_dense_avr: the hidden layers' activations are non-negative (0..32767), the
 * weights int8. With w' = w + 128 (0..255, one SUBI) every product is unsigned,
 * so the 8x8 MUL results need no sign extension:
 *   sum_i w_i a_i = sum_i w'_i a_i - 128 * sum_i a_i,
 *   sum_i w'_i a_i = L + 256 H,  L = sum w'_i lo(a_i),  H = sum w'_i hi(a_i),
 * with L, H kept in 24-bit register accumulators (for n <= 32 inputs below 2^16:
 * L, H <= 32 * 255 * 255 < 2^24). 128 * sum a is computed once per layer.
 * About half the hidden activations are 0 (ReLU), and a zero input adds nothing
 * to L, H or sum a: the nonzero inputs are listed once per layer, each with the
 * number of weights to skip before it, and every row runs over the list only
 * (per MAC: 3 x LD, ADD/ADC, LPM, SUBI, 2 x (MUL + ADD/ADC/ADC), two per loop
 * pass: 23.5 cycles, against 19.5 per MAC for every input; the break-even is 83 %
 * nonzero).
 * The final sum b + L + 256 H - 128 sum a is the reference's sum exactly (the
 * export proves it below 2^31 in magnitude).
 * A layer with a negative activation (the input layer) runs on a + 32768
 * (unsigned) and subtracts 32768 * sum_i w_i per row (sc_dense_avr_small);
 * sc_dense_avr sends n > 32 (the list's capacity) to sc_dense_ref.
 *
 * sc_requant_avr: the 48-bit product t * m and its rounding shift in one asm block
 * per output (see below).
 */
#include "sc_internal.h"
#include "sc_kernels.h"
#include "smartcup.h"

#if defined(__AVR__)

#include <avr/pgmspace.h>

#define SC_AVR_LIST_MAX 32u

/* acc[j] = b[j] + sum_i w[j][i] * a_i for the unsigned inputs a_i = in_i ^ flip
 * (flip 0 or 0x8000: in_i + 32768 modulo 2^16), 1 <= n_in <= 32, n_out <= 255.
 * list: for each nonzero a_i in order, (gap, lo(a_i), hi(a_i)) with gap the zero
 * inputs since the previous one; then the gap to the row's end. Each row is
 * b - corr + L + 256 H modulo 2^32 (corr = 128 sum a), the reference's int32 sum
 * when that is below 2^31 in magnitude (the export proves it), stored as its bits.
 * The whole layer is one asm block, so nothing is spilled between rows (in C,
 * avr-gcc kept ~140 cycles of stack traffic per row): Z walks the weights of all
 * rows in order (contiguous, row-major), skipping the gaps; X the list (reset per
 * row); the bias is read and the sum stored with Z swapped in for a moment.
 * noinline: inlined, the caller's live values leave the asm too few registers. */
__attribute__((noinline)) static void dense_list(const int8_t *w, const int32_t *b, const int16_t *in, uint8_t n_in,
                       uint8_t n_out, int32_t *acc, uint16_t flip)
{
    uint8_t list[3u * SC_AVR_LIST_MAX + 1u];
    uint8_t nnz, n3, gap;
    uint32_t corr = 0;
    const int8_t *p = w;
    const uint8_t *x = list;
    const int16_t *ip = in;
    const int32_t *bp = b;
    int32_t *op = acc;
    uint8_t rows = n_out, fl = (uint8_t)(flip >> 8), ni = n_in;
    uint8_t l0, l1, l2, h0, h1, h2, cnt, wq, al, ah, zero;

    /* The list, nnz, and corr = 128 * sum a (sum a <= 32 * 65535 < 2^21, summed into
     * bytes 1..3, i.e. 256 * sum a, then halved: no bit is lost, byte 0 gets bit 0). */
    __asm__ volatile("clr %[nnz]\n\t"
                     "clr %[gap]\n"
                     "1:\n\t"
                     "ld %[al], Z+\n\t"
                     "ld %[ah], Z+\n\t"
                     "eor %[ah], %[fl]\n\t"
                     "cp %[al], __zero_reg__\n\t"
                     "cpc %[ah], __zero_reg__\n\t"
                     "brne 2f\n\t"
                     "inc %[gap]\n\t"
                     "rjmp 3f\n"
                     "2:\n\t"
                     "st X+, %[gap]\n\t"
                     "st X+, %[al]\n\t"
                     "st X+, %[ah]\n\t"
                     "clr %[gap]\n\t"
                     "inc %[nnz]\n\t"
                     "add %B[c], %[al]\n\t"
                     "adc %C[c], %[ah]\n\t"
                     "adc %D[c], __zero_reg__\n"
                     "3:\n\t"
                     "dec %[ni]\n\t"
                     "brne 1b\n\t"
                     "st X, %[gap]\n\t"
                     "lsr %D[c]\n\t"
                     "ror %C[c]\n\t"
                     "ror %B[c]\n\t"
                     "ror %A[c]\n\t"
                     : [nnz] "=&r"(nnz), [gap] "=&r"(gap), [al] "=&r"(al), [ah] "=&r"(ah),
                       [c] "+r"(corr), [ni] "+r"(ni), "+z"(ip), "+x"(x)
                     : [fl] "r"(fl)
                     : "memory");
    x = list;
    n3 = (uint8_t)(3u * nnz + 1u); /* <= 97 */
    if (rows == 0u) {
        return; /* the row loop runs at least once */
    }
    __asm__ volatile(
        "clr %[z]\n"
        "2:\n\t"
        "clr %[l0]\n\t"
        "clr %[l1]\n\t"
        "clr %[l2]\n\t"
        "clr %[h0]\n\t"
        "clr %[h1]\n\t"
        "clr %[h2]\n\t"
        "mov %[cnt], %[hn]\n\t" /* pairs of entries; an odd one first */
        "sbrs %[n3], 0\n\t"      /* n3 = 3 nnz + 1 is odd iff nnz is even */
        "rjmp 5f\n\t"
        "rjmp 4f\n"
        "1:\n\t"
        "ld %[ah], X+\n\t" /* gap */
        "add r30, %[ah]\n\t"
        "adc r31, %[z]\n\t"
        "lpm %[wq], Z+\n\t"
        "subi %[wq], 0x80\n\t"
        "ld %[al], X+\n\t"
        "ld %[ah], X+\n\t"
        "mul %[wq], %[al]\n\t"
        "add %[l0], r0\n\t"
        "adc %[l1], r1\n\t"
        "adc %[l2], %[z]\n\t"
        "mul %[wq], %[ah]\n\t"
        "add %[h0], r0\n\t"
        "adc %[h1], r1\n\t"
        "adc %[h2], %[z]\n\t"
        "5:\n\t"
        "ld %[ah], X+\n\t" /* gap */
        "add r30, %[ah]\n\t"
        "adc r31, %[z]\n\t"
        "lpm %[wq], Z+\n\t"
        "subi %[wq], 0x80\n\t"
        "ld %[al], X+\n\t"
        "ld %[ah], X+\n\t"
        "mul %[wq], %[al]\n\t"
        "add %[l0], r0\n\t"
        "adc %[l1], r1\n\t"
        "adc %[l2], %[z]\n\t"
        "mul %[wq], %[ah]\n\t"
        "add %[h0], r0\n\t"
        "adc %[h1], r1\n\t"
        "adc %[h2], %[z]\n"
        "4:\n\t"
        "dec %[cnt]\n\t" /* hn <= 16: negative after the last */
        "brpl 1b\n\t"
        "ld %[ah], X+\n\t" /* the gap to the row's end */
        "add r30, %[ah]\n\t"
        "adc r31, %[z]\n\t"
        /* v = b + lo + (hi << 8) - corr modulo 2^32 (lo, hi < 2^24) in l0:l1:l2:cnt;
         * LPM leaves the flags alone, so the carry chain runs through the loads */
        "mov %[al], r30\n\t"
        "mov %[ah], r31\n\t"
        "movw r30, %[bp]\n\t"
        "lpm %[wq], Z+\n\t"
        "add %[l0], %[wq]\n\t"
        "lpm %[wq], Z+\n\t"
        "adc %[l1], %[wq]\n\t"
        "lpm %[wq], Z+\n\t"
        "adc %[l2], %[wq]\n\t"
        "lpm %[cnt], Z+\n\t"
        "adc %[cnt], %[z]\n\t"
        "movw %[bp], r30\n\t"
        "add %[l1], %[h0]\n\t"
        "adc %[l2], %[h1]\n\t"
        "adc %[cnt], %[h2]\n\t"
        "sub %[l0], %A[corr]\n\t"
        "sbc %[l1], %B[corr]\n\t"
        "sbc %[l2], %C[corr]\n\t"
        "sbc %[cnt], %D[corr]\n\t"
        "movw r30, %[op]\n\t"
        "st Z+, %[l0]\n\t"
        "st Z+, %[l1]\n\t"
        "st Z+, %[l2]\n\t"
        "st Z+, %[cnt]\n\t"
        "movw %[op], r30\n\t"
        "mov r30, %[al]\n\t"
        "mov r31, %[ah]\n\t"
        "sub r26, %[n3]\n\t" /* X back to the list */
        "sbc r27, %[z]\n\t"
        "dec %[rows]\n\t"
        "breq 3f\n\t"
        "rjmp 2b\n" /* beyond BRNE's reach */
        "3:\n\t"
        "clr __zero_reg__\n\t"
        : [l0] "=&r"(l0), [l1] "=&r"(l1), [l2] "=&r"(l2), [h0] "=&r"(h0), [h1] "=&r"(h1),
          [h2] "=&r"(h2), [cnt] "=&r"(cnt), [wq] "=&d"(wq), [al] "=&r"(al), [ah] "=&r"(ah),
          [z] "=&r"(zero), [rows] "+r"(rows), [bp] "+r"(bp), [op] "+r"(op), "+z"(p), "+x"(x)
        : [hn] "r"((uint8_t)(nnz >> 1)), [n3] "r"(n3), [corr] "r"(corr)
        : "r0", "memory");
}

/* 1 <= n_in <= 32, n_out <= 255: no fallback, so an image whose layers all qualify
 * (sc_kernels.h checks the model's dims at compile time) does not link sc_dense_ref. */
void sc_dense_avr_small(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                        uint16_t n_out, int32_t *acc)
{
    uint16_t i;
    uint16_t flip = 0;

    for (i = 0; i < n_in; i++) {
        if (in[i] < 0) {
            flip = 0x8000u;
        }
    }
    dense_list(w, b, in, (uint8_t)n_in, (uint8_t)n_out, acc, flip);
    if (flip && n_out != 0u) {
        /* The sums are for in + 32768: subtract each row's 32768 sw, sw = sum_i w_i
         * (|sw| <= 32 * 128, int16), modulo 2^32: 32768 sw = 65536 floor(sw / 2) +
         * 32768 (sw & 1), so byte 0 stays, byte 1 loses (sw & 1) << 7 and bytes 2..3
         * floor(sw / 2) (ASR/ROR), with the borrow carried up (LD/ST keep the flags).
         * In asm: avr-gcc's C for it was ~170 B (a 32-bit << 15). */
        const int8_t *p = w;
        int32_t *o = acc;
        uint8_t rows = (uint8_t)n_out, cnt, t, s0, s1;
        __asm__ volatile("1:\n\t"
                         "clr %[s0]\n\t"
                         "clr %[s1]\n\t"
                         "mov %[cnt], %[ni]\n"
                         "2:\n\t"
                         "lpm %[t], Z+\n\t"
                         "add %[s0], %[t]\n\t"
                         "adc %[s1], __zero_reg__\n\t"
                         "sbrc %[t], 7\n\t"
                         "dec %[s1]\n\t"
                         "dec %[cnt]\n\t"
                         "brne 2b\n\t"
                         "asr %[s1]\n\t"
                         "ror %[s0]\n\t"
                         "clr %[t]\n\t"
                         "ror %[t]\n\t"
                         "adiw r26, 1\n\t"
                         "ld %[cnt], X\n\t"
                         "sub %[cnt], %[t]\n\t"
                         "st X+, %[cnt]\n\t"
                         "ld %[cnt], X\n\t"
                         "sbc %[cnt], %[s0]\n\t"
                         "st X+, %[cnt]\n\t"
                         "ld %[cnt], X\n\t"
                         "sbc %[cnt], %[s1]\n\t"
                         "st X+, %[cnt]\n\t"
                         "dec %[rows]\n\t"
                         "brne 1b\n\t"
                         : [cnt] "=&r"(cnt), [t] "=&r"(t), [s0] "=&r"(s0), [s1] "=&r"(s1),
                           [rows] "+r"(rows), "+z"(p), "+x"(o)
                         : [ni] "r"((uint8_t)n_in)
                         : "memory");
    }
}

void sc_dense_avr(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                  uint16_t n_out, int32_t *acc)
{
    if (n_in != 0u && n_in <= SC_AVR_LIST_MAX && n_out <= 255u) {
        sc_dense_avr_small(w, b, in, n_in, n_out, acc);
    } else {
        sc_dense_ref(w, b, in, n_in, n_out, acc);
    }
}

/* Requantisation for AVR, one asm block per output (avr-gcc 5's 32-bit and shift
 * code for the same formula took ~530 B and ~155 cycles per output). For t = acc,
 * the format's multiplier 2^14 <= m < 2^15 (docs/fixed-point.md; the export never
 * writes others: m is read as its low 16 bits, exact for any 0 <= m < 2^16) and
 * any shift s = 0..255, with P = t * m:
 *   t < 0:  t * m + 2^(s-1) <= 2^(s-1) - m < 2^s, so the reference's floor is <= 0
 *           (s == 0: t * m < 0): ReLU gives 0. (t == 0 gives P = 0 below: 0.)
 *   t >= 0: 0 <= P < 2^31 * 2^16 = 2^47, six bytes (eight 8x8 MULs, every partial
 *           sum <= P, so nothing carries out of byte 5). With X = floor(P / 2^(s-1))
 *           for s >= 1 and X = 2P for s == 0 (2P < 2^48),
 *             floor((P + 2^(s-1)) / 2^s) = floor((X + 1) / 2)
 *           (floor((y + 1) / 2) = floor((floor(y) + 1) / 2) for real y = P / 2^(s-1)),
 *           and for s == 0 floor((2P + 1) / 2) = P, the reference's v. X is P shifted
 *           right by e = s - 1: whole bytes while e >= 8 (two at a time while e >= 16;
 *           zeros shifted in; any e up to 254 ends with the right X, 0 once e >= 47),
 *           then e < 8 bits (for e = 6, 7: left by 8 - e into byte 3, and bytes 1..3
 *           taken: the same floor, (B << (8 - e)) >> 8 = B >> e). The result is
 *           above 32767 iff X + 1 >= 2^16: iff bytes 3..5 are nonzero before the bit
 *           shift (X >= 2^24 >> 7), byte 2 after it, or X + 1 == 2^16 (bit 15 of
 *           (X + 1) >> 1, the carry rotated in): then 32767. */
void sc_requant_avr(const int32_t *acc, const int32_t *m, const uint8_t *s, uint16_t n,
                    int16_t *out)
{
    uint16_t j;
    for (j = 0; j < n; j++) {
        int32_t t = acc[j];
        uint8_t e = SC_READ_U8(&s[j]);
        uint16_t mm = SC_READ_U16((const uint16_t *)(const void *)&m[j]); /* low half */
        uint32_t pl;
        uint16_t ph;
        uint8_t zero;
        __asm__("clr %[z]\n\t"
                "clr %A[pl]\n\t"
                "clr %B[pl]\n\t"
                "sbrc %D[t], 7\n\t"
                "rjmp 9f\n\t"
                "mul %A[t], %A[m]\n\t"
                "movw %A[pl], r0\n\t"
                "mul %C[t], %A[m]\n\t"
                "movw %C[pl], r0\n\t"
                "mul %D[t], %B[m]\n\t"
                "movw %A[ph], r0\n\t"
                "mul %B[t], %A[m]\n\t"
                "add %B[pl], r0\n\t"
                "adc %C[pl], r1\n\t"
                "adc %D[pl], %[z]\n\t"
                "adc %A[ph], %[z]\n\t"
                "adc %B[ph], %[z]\n\t"
                "mul %A[t], %B[m]\n\t"
                "add %B[pl], r0\n\t"
                "adc %C[pl], r1\n\t"
                "adc %D[pl], %[z]\n\t"
                "adc %A[ph], %[z]\n\t"
                "adc %B[ph], %[z]\n\t"
                "mul %B[t], %B[m]\n\t"
                "add %C[pl], r0\n\t"
                "adc %D[pl], r1\n\t"
                "adc %A[ph], %[z]\n\t"
                "adc %B[ph], %[z]\n\t"
                "mul %D[t], %A[m]\n\t"
                "add %D[pl], r0\n\t"
                "adc %A[ph], r1\n\t"
                "adc %B[ph], %[z]\n\t"
                "mul %C[t], %B[m]\n\t"
                "add %D[pl], r0\n\t"
                "adc %A[ph], r1\n\t"
                "adc %B[ph], %[z]\n\t"
                /* e = s - 1; s == 0: P doubled, e = 0 */
                "subi %[e], 1\n\t"
                "brcc 1f\n\t"
                "lsl %A[pl]\n\t"
                "rol %B[pl]\n\t"
                "rol %C[pl]\n\t"
                "rol %D[pl]\n\t"
                "rol %A[ph]\n\t"
                "rol %B[ph]\n\t"
                "clr %[e]\n\t"
                "rjmp 1f\n"
                "2:\n\t" /* one byte */
                "mov %A[pl], %B[pl]\n\t"
                "mov %B[pl], %C[pl]\n\t"
                "mov %C[pl], %D[pl]\n\t"
                "mov %D[pl], %A[ph]\n\t"
                "mov %A[ph], %B[ph]\n\t"
                "clr %B[ph]\n\t"
                "subi %[e], 8\n"
                "1:\n\t"
                "cpi %[e], 16\n\t" /* two bytes at once (the usual s is 17..32) */
                "brlo 5f\n\t"
                "movw %A[pl], %C[pl]\n\t"
                "movw %C[pl], %A[ph]\n\t"
                "clr %A[ph]\n\t"
                "clr %B[ph]\n\t"
                "subi %[e], 16\n\t"
                "rjmp 1b\n"
                "5:\n\t"
                "cpi %[e], 8\n\t"
                "brsh 2b\n\t"
                "or %D[pl], %A[ph]\n\t"
                "or %D[pl], %B[ph]\n\t"
                "brne 8f\n\t"
                /* now bytes 3..5 are 0; e = 6, 7: (bytes 0..3 << (8 - e)) >> 8 instead */
                "cpi %[e], 6\n\t"
                "brlo 4f\n\t"
                "subi %[e], 8\n\t"
                "neg %[e]\n"
                "6:\n\t"
                "lsl %A[pl]\n\t"
                "rol %B[pl]\n\t"
                "rol %C[pl]\n\t"
                "rol %D[pl]\n\t"
                "dec %[e]\n\t"
                "brne 6b\n\t"
                "mov %A[pl], %B[pl]\n\t"
                "mov %B[pl], %C[pl]\n\t"
                "mov %C[pl], %D[pl]\n\t"
                "rjmp 10f\n"
                "3:\n\t" /* one bit, of bytes 0..2 */
                "lsr %C[pl]\n\t"
                "ror %B[pl]\n\t"
                "ror %A[pl]\n"
                "4:\n\t"
                "subi %[e], 1\n\t"
                "brcc 3b\n"
                "10:\n\t"
                "tst %C[pl]\n\t"
                "brne 8f\n\t"
                /* (X + 1) >> 1 with the carry of X + 1 as bit 15 */
                "sec\n\t"
                "adc %A[pl], %[z]\n\t"
                "adc %B[pl], %[z]\n\t"
                "ror %B[pl]\n\t"
                "brpl 7f\n"
                "8:\n\t" /* 32767 */
                "clr %A[pl]\n\t"
                "dec %A[pl]\n\t"
                "mov %B[pl], %A[pl]\n\t"
                "lsr %B[pl]\n\t"
                "rjmp 9f\n"
                "7:\n\t"
                "ror %A[pl]\n"
                "9:\n\t"
                "clr __zero_reg__\n\t"
                : [pl] "=&r"(pl), [ph] "=&r"(ph), [e] "+d"(e), [z] "=&r"(zero)
                : [t] "r"(t), [m] "r"(mm)
                : "r0");
        out[j] = (int16_t)(uint16_t)pl;
    }
}

#else

/* ISO C: a translation unit must not be empty. */
typedef int sc_kernels_avr_unused;

#endif /* __AVR__ */

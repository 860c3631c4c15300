/*
 * Optimised Cortex-M kernels of the smartcup core (same results as sc_dense_ref /
 * sc_requant_ref bit for bit; tests: tests/test_bench_kernels.py).
 *
 * sc_dense_dsp (ARMv7E-M, __ARM_FEATURE_DSP): dual 16-bit MACs. Four int8 weights
 * w0..w3 are one 32-bit load; SXTB16 gives the halfword pairs (w0, w2) and, rotated
 * by 8, (w1, w3). The int16 activations a0..a3 are two loads, (a0, a1) and (a2, a3),
 * repacked once per group of four inputs with PKHBT/PKHTB into (a0, a2) and
 * (a1, a3), shared by the four output rows computed together; SMLAD adds both
 * products of a pair to the accumulator. Per 16 MACs: 2 + 2 + 4 * (1 + 2 + 2)
 * instructions. Exact: each product is at most 127 * 32768 < 2^22 and the
 * export proves every partial sum below 2^31, so SMLAD's int32 sums never wrap
 * (SMLAD adds exactly; it only sets Q on signed overflow, which cannot happen).
 *
 * sc_requant_umlal (ARMv7-M): for 16 <= s <= 32 and 0 <= m < 2^15,
 * floor((acc * m + 2^(s-1)) / 2^s) == floor((acc * (m << (32 - s)) + 2^31) / 2^32)
 * (numerator and denominator multiplied by 2^(32-s)); m << (32-s) < 2^31, so the
 * signed 64-bit product is exact for either sign of acc, and the result is the high
 * word of one SMLAL (then ReLU and the clamp to 32767). Other shifts or
 * multipliers take the reference formula.
 *
 * sc_dense_v6m (ARMv6-M, Cortex-M0/M0+): four output rows per pass sharing each
 * activation load; LDRSB with register offsets n, 2n, 3n; MULS; sums in r8-r11.
 */
#include "sc_internal.h"
#include "sc_kernels.h"
#include "smartcup.h"

#if defined(__arm__) && defined(__ARM_FEATURE_DSP)

#include <arm_acle.h>
#include <string.h>

static inline uint32_t ld32(const void *p)
{
    uint32_t v;
    memcpy(&v, p, sizeof v); /* LDR: unaligned loads are allowed on ARMv7E-M */
    return v;
}

static inline uint32_t sxtb16_ror8(uint32_t x)
{
    uint32_t r;
    __asm__("sxtb16 %0, %1, ror #8" : "=r"(r) : "r"(x));
    return r;
}

/* (lo of a, lo of b) and (hi of a, hi of b) */
static inline uint32_t pack_lo(uint32_t a, uint32_t b)
{
    uint32_t r;
    __asm__("pkhbt %0, %1, %2, lsl #16" : "=r"(r) : "r"(a), "r"(b));
    return r;
}

static inline uint32_t pack_hi(uint32_t a, uint32_t b)
{
    uint32_t r;
    __asm__("pkhtb %0, %1, %2, asr #16" : "=r"(r) : "r"(b), "r"(a));
    return r;
}

#define SC_MAC4(s, u, x02, x13)                                                    \
    do {                                                                           \
        (s) = __smlad((int16x2_t)__sxtb16((int8x4_t)(u)), (int16x2_t)(x02), (s));  \
        (s) = __smlad((int16x2_t)sxtb16_ror8(u), (int16x2_t)(x13), (s));           \
    } while (0)

/* Four output rows (weights at w0, w0 + n, w0 + 2n, w0 + 3n) over `groups` groups of
 * four inputs; s[0..3] hold the running sums. Hand-scheduled: per group 26
 * instructions for 16 MACs. */
__attribute__((noinline)) static void dense4_groups(const int8_t *w0, uint32_t n,
                                                  const int16_t *a, uint32_t groups,
                                                  int32_t *s)
{
    int32_t s0 = s[0], s1 = s[1], s2 = s[2], s3 = s[3];
    const int8_t *w2 = w0 + 2u * n;
    uint32_t u, v, x02, x13;
    __asm__ volatile(
        "1:\n\t"
        "ldr %[u], [%[a]], #4\n\t"
        "ldr %[x13], [%[a]], #4\n\t"
        "pkhbt %[x02], %[u], %[x13], lsl #16\n\t"
        "pkhtb %[x13], %[x13], %[u], asr #16\n\t"
        "ldr %[u], [%[w0], %[n]]\n\t"
        "sxtb16 %[v], %[u]\n\t"
        "smlad %[s1], %[v], %[x02], %[s1]\n\t"
        "sxtb16 %[v], %[u], ror #8\n\t"
        "smlad %[s1], %[v], %[x13], %[s1]\n\t"
        "ldr %[u], [%[w0]], #4\n\t"
        "sxtb16 %[v], %[u]\n\t"
        "smlad %[s0], %[v], %[x02], %[s0]\n\t"
        "sxtb16 %[v], %[u], ror #8\n\t"
        "smlad %[s0], %[v], %[x13], %[s0]\n\t"
        "ldr %[u], [%[w2], %[n]]\n\t"
        "sxtb16 %[v], %[u]\n\t"
        "smlad %[s3], %[v], %[x02], %[s3]\n\t"
        "sxtb16 %[v], %[u], ror #8\n\t"
        "smlad %[s3], %[v], %[x13], %[s3]\n\t"
        "ldr %[u], [%[w2]], #4\n\t"
        "sxtb16 %[v], %[u]\n\t"
        "smlad %[s2], %[v], %[x02], %[s2]\n\t"
        "sxtb16 %[v], %[u], ror #8\n\t"
        "smlad %[s2], %[v], %[x13], %[s2]\n\t"
        "subs %[g], %[g], #1\n\t"
        "bne 1b\n\t"
        : [s0] "+r"(s0), [s1] "+r"(s1), [s2] "+r"(s2), [s3] "+r"(s3), [a] "+r"(a),
          [w0] "+r"(w0), [w2] "+r"(w2), [g] "+r"(groups), [u] "=&r"(u), [v] "=&r"(v),
          [x02] "=&r"(x02), [x13] "=&r"(x13)
        : [n] "r"(n)
        : "cc", "memory");
    s[0] = s0;
    s[1] = s1;
    s[2] = s2;
    s[3] = s3;
}

void sc_dense_dsp(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                  uint16_t n_out, int32_t *acc)
{
    uint32_t j = 0;
    const uint32_t n = n_in;
    const uint32_t n4 = n & ~3u;

    if (n4 == n && n != 0u) { /* blocks of four rows need n a multiple of 4 */
        for (; j + 4u <= n_out; j += 4u) {
            int32_t *s = acc + j;
            s[0] = b[j];
            s[1] = b[j + 1u];
            s[2] = b[j + 2u];
            s[3] = b[j + 3u];
            dense4_groups(w + j * n, n, in, n >> 2, s);
        }
    }
    for (; j < n_out; j++) { /* rows left over (the 2-output head) */
        const int8_t *w0 = w + j * n;
        int32_t s0 = b[j];
        uint32_t i = 0;
#if !defined(__OPTIMIZE_SIZE__) /* -Os: plain MACs only, 64 bytes smaller */
        for (; i < n4; i += 4u) {
            uint32_t a01 = ld32(in + i), a23 = ld32(in + i + 2u);
            SC_MAC4(s0, ld32(w0 + i), pack_lo(a01, a23), pack_hi(a01, a23));
        }
#endif
        for (; i < n; i++) {
            s0 += (int32_t)w0[i] * (int32_t)in[i];
        }
        acc[j] = s0;
    }
}

#endif /* __ARM_FEATURE_DSP */

#if defined(__arm__) && (defined(__ARM_ARCH_7EM__) || defined(__ARM_ARCH_7M__))

#include <arm_acle.h>

void sc_requant_umlal(const int32_t *acc, const int32_t *m, const uint8_t *s, uint16_t n,
                      int16_t *out)
{
    const int32_t *end = acc + n;
    while (acc != end) {
        int32_t t = *acc++;
        int32_t mj = *m++;
        uint32_t k = 32u - (uint32_t)*s++; /* 0..16 for 16 <= s <= 32 */
        int32_t hi;
        if (k <= 16u && (uint32_t)mj < 32768u) {
            /* m << k < 2^31: one SMLAL, exact for any sign of acc */
            uint32_t lo = 0x80000000u;
            hi = 0;
            __asm__("smlal %0, %1, %2, %3"
                    : "+r"(lo), "+r"(hi)
                    : "r"(t), "r"((int32_t)((uint32_t)mj << k)));
        } else {
            int64_t v = sc_rshift_round64((int64_t)t * mj, (uint8_t)(32u - k));
            hi = v > SC_ACT_MAX ? SC_ACT_MAX : (v < 0 ? 0 : (int32_t)v);
        }
        *out++ = (int16_t)__usat(hi, 15); /* ReLU and the clamp to 32767 */
    }
}

#endif /* ARMv7-M */


#if defined(__arm__) && defined(__ARM_ARCH_6M__)

/* Four output rows over n inputs (n >= 1): w0 = row 0's weights (rows n bytes
 * apart), a = the activations, s[0..3] = the running sums. Per input one LDRSH
 * shared by the four rows, each row LDRSB (register offsets 0, n, 2n, 3n) + MULS +
 * ADD into r8-r11: 17 instructions per 4 MACs. Naked: plain AAPCS, r4-r11 saved. */
__attribute__((naked, noinline)) static void dense4_v6m(const int8_t *w0 __attribute__((unused)),
                                                      uint32_t n __attribute__((unused)),
                                                      const int16_t *a __attribute__((unused)),
                                                      int32_t *s __attribute__((unused)))
{
    __asm__ volatile(
        ".syntax unified\n\t"
        "push {r4, r5, r6, r7, lr}\n\t"
        "mov r4, r8\n\t"
        "mov r5, r9\n\t"
        "mov r6, r10\n\t"
        "mov r7, r11\n\t"
        "push {r4, r5, r6, r7}\n\t"
        "push {r3}\n\t"
        "ldr r4, [r3, #0]\n\t"
        "mov r8, r4\n\t"
        "ldr r4, [r3, #4]\n\t"
        "mov r9, r4\n\t"
        "ldr r4, [r3, #8]\n\t"
        "mov r10, r4\n\t"
        "ldr r4, [r3, #12]\n\t"
        "mov r11, r4\n\t"
        "lsls r3, r1, #1\n\t"
        "adds r3, r3, r2\n\t"
        "mov r12, r3\n\t"  /* end of the activations */
        "adds r3, r1, r1\n\t" /* 2n */
        "adds r4, r3, r1\n\t" /* 3n */
        "movs r5, #0\n"
        "1:\n\t"
        "ldrsh r6, [r2, r5]\n\t"
        "adds r2, #2\n\t"
        "ldrsb r7, [r0, r5]\n\t"
        "muls r7, r6, r7\n\t"
        "add r8, r7\n\t"
        "ldrsb r7, [r0, r1]\n\t"
        "muls r7, r6, r7\n\t"
        "add r9, r7\n\t"
        "ldrsb r7, [r0, r3]\n\t"
        "muls r7, r6, r7\n\t"
        "add r10, r7\n\t"
        "ldrsb r7, [r0, r4]\n\t"
        "muls r7, r6, r7\n\t"
        "add r11, r7\n\t"
        "adds r0, #1\n\t"
        "cmp r2, r12\n\t"
        "bne 1b\n\t"
        "pop {r3}\n\t"
        "mov r4, r8\n\t"
        "str r4, [r3, #0]\n\t"
        "mov r4, r9\n\t"
        "str r4, [r3, #4]\n\t"
        "mov r4, r10\n\t"
        "str r4, [r3, #8]\n\t"
        "mov r4, r11\n\t"
        "str r4, [r3, #12]\n\t"
        "pop {r4, r5, r6, r7}\n\t"
        "mov r8, r4\n\t"
        "mov r9, r5\n\t"
        "mov r10, r6\n\t"
        "mov r11, r7\n\t"
        "pop {r4, r5, r6, r7, pc}\n\t"
        ".syntax divided\n");
}

/* Two output rows (weights at w0 and w0 + n) over n inputs (n >= 1), as dense4_v6m:
 * 11 instructions per 2 MACs. */
__attribute__((naked, noinline)) static void dense2_v6m(const int8_t *w0 __attribute__((unused)),
                                                      uint32_t n __attribute__((unused)),
                                                      const int16_t *a __attribute__((unused)),
                                                      int32_t *s __attribute__((unused)))
{
    __asm__ volatile(
        ".syntax unified\n\t"
        "push {r4, r5, r6, r7, lr}\n\t"
        "mov r4, r8\n\t"
        "mov r5, r9\n\t"
        "push {r4, r5}\n\t"
        "push {r3}\n\t"
        "ldr r4, [r3, #0]\n\t"
        "mov r8, r4\n\t"
        "ldr r4, [r3, #4]\n\t"
        "mov r9, r4\n\t"
        "lsls r3, r1, #1\n\t"
        "adds r3, r3, r2\n\t"
        "mov r12, r3\n\t" /* end of the activations */
        "movs r5, #0\n"
        "1:\n\t"
        "ldrsh r6, [r2, r5]\n\t"
        "adds r2, #2\n\t"
        "ldrsb r7, [r0, r5]\n\t"
        "muls r7, r6, r7\n\t"
        "add r8, r7\n\t"
        "ldrsb r7, [r0, r1]\n\t"
        "muls r7, r6, r7\n\t"
        "add r9, r7\n\t"
        "adds r0, #1\n\t"
        "cmp r2, r12\n\t"
        "bne 1b\n\t"
        "pop {r3}\n\t"
        "mov r4, r8\n\t"
        "str r4, [r3, #0]\n\t"
        "mov r4, r9\n\t"
        "str r4, [r3, #4]\n\t"
        "pop {r4, r5}\n\t"
        "mov r8, r4\n\t"
        "mov r9, r5\n\t"
        "pop {r4, r5, r6, r7, pc}\n\t"
        ".syntax divided\n");
}

void sc_dense_v6m(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                  uint16_t n_out, int32_t *acc)
{
    uint32_t j = 0;
    const uint32_t n = n_in;
    if (n == 0u) {
        for (; j < n_out; j++) {
            acc[j] = b[j];
        }
        return;
    }
    for (; j + 4u <= n_out; j += 4u) {
        int32_t *s = acc + j;
        s[0] = b[j];
        s[1] = b[j + 1u];
        s[2] = b[j + 2u];
        s[3] = b[j + 3u];
        dense4_v6m(w + j * n, n, in, s);
    }
    if (j + 2u <= n_out) {
        int32_t *s = acc + j;
        s[0] = b[j];
        s[1] = b[j + 1u];
        dense2_v6m(w + j * n, n, in, s);
        j += 2u;
    }
    for (; j < n_out; j++) {
        const int8_t *w0 = w + j * n;
        int32_t s0 = b[j];
        uint32_t i;
        for (i = 0; i < n; i++) {
            s0 += (int32_t)w0[i] * (int32_t)in[i];
        }
        acc[j] = s0;
    }
}

#endif /* ARMv6-M */

/* ISO C: a translation unit must not be empty on targets that use none of the above. */
typedef int sc_kernels_arm_unused;

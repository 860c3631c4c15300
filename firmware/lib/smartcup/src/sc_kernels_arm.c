/*
 * Optimised Cortex-M kernels of the smartcup core (same results as sc_dense_ref /
 * sc_requant_ref bit for bit; tests: tests/test_bench_kernels.py).
 *
 * sc_layer_dsp (ARMv7E-M, __ARM_FEATURE_DSP): a whole layer, the dense sums with
 * SMLAD/SXTB16 four rows at a time and, for hidden layers, the requantisation of
 * each block's four sums while they are in registers (SMMULR + USAT); the proofs
 * are at the function. sc_dense_dsp is its dense-only form.
 *
 * sc_requant_umlal (ARMv7-M): for 16 <= s <= 32 and 0 <= m < 2^15,
 * floor((acc * m + 2^(s-1)) / 2^s) == floor((acc * (m << (32 - s)) + 2^31) / 2^32)
 * (numerator and denominator multiplied by 2^(32-s)); m << (32-s) < 2^31, so the
 * signed 64-bit product is exact for either sign of acc, and the result is the high
 * word of one SMLAL (then ReLU and the clamp to 32767). Other shifts or
 * multipliers take the reference formula.
 *
 * sc_layer_v6m (ARMv6-M, Cortex-M0/M0+): a whole layer over the list of its
 * nonzero inputs, four rows per pass, with the requantisation in registers; the
 * proofs are at the function.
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

void sc_requant_dsp_exact(const int32_t *acc, const int32_t *m, const uint8_t *s,
                          uint16_t n, int16_t *out);

/* The exact requantisation for any multiplier and shift (the fallback of
 * sc_layer_dsp; small, not fast). v = acc * m is exact in int64. v < 0: then
 * v + 2^(s-1) < 2^s, so the result is <= 0 and ReLU gives 0. v >= 0, s >= 1:
 * floor((v + 2^(s-1)) / 2^s) = floor((floor(v / 2^(s-1)) + 1) / 2) (nested floors
 * with integer divisors compose), i.e. s - 1 single-bit shifts, + 1, one more
 * shift; s == 0: v. */
void sc_requant_dsp_exact(const int32_t *acc, const int32_t *m, const uint8_t *s,
                          uint16_t n, int16_t *out)
{
    uint16_t j;
    for (j = 0; j < n; j++) {
        uint32_t sh = s[j];
        int64_t v = (int64_t)acc[j] * m[j];
        uint64_t r = v < 0 ? 0u : (uint64_t)v;
        if (sh != 0u) {
            for (; sh > 1u; sh--) {
                r >>= 1;
            }
            r = (r + 1u) >> 1;
        }
        out[j] = (int16_t)(r > (uint64_t)SC_ACT_MAX ? (uint64_t)SC_ACT_MAX : r);
    }
}

void sc_layer_dsp_rest(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                       uint16_t n_out, int32_t *acc, const int32_t *m, const uint8_t *s,
                       int16_t *out);

/* Rows sc_layer_dsp leaves (the 2-output head, n_out % 4 rows, or every row when
 * n_in % 4 != 0); m == NULL: no requantisation. */
void sc_layer_dsp_rest(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                       uint16_t n_out, int32_t *acc, const int32_t *m, const uint8_t *s,
                       int16_t *out)
{
    const uint32_t n = n_in;
#if !defined(__OPTIMIZE_SIZE__)
    const uint32_t n4 = n & ~3u;
#endif
    uint32_t j;
    for (j = 0; j < n_out; j++) {
        const int8_t *w0 = w + j * n;
        int32_t s0 = b[j];
        uint32_t i = 0;
#if !defined(__OPTIMIZE_SIZE__) /* -Os: plain MACs only, the smallest code */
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
    if (m != NULL) {
        sc_requant_dsp_exact(acc, m, s, n_out, out);
    }
}

/* A whole layer (sc_layer_fn): the blocks of four output rows here, the rest
 * (n_out % 4 rows; every row unless n_in is a nonzero multiple of 4) by a tail call
 * of sc_layer_dsp_rest with the advanced pointers.
 *
 * Frame: r3-r11, lr at sp+0..36 (the r3 slot holds the end of the biases of the
 * blocks), then r0-r3 pushed below the stack arguments, so sp+40.. holds the nine
 * arguments w, b, in, n_in, n_out, acc, m, s, out in order (the stack arguments
 * belong to the callee under the AAPCS; n_out's slot becomes n_out % 4 and the
 * pointers advance, which makes it the argument list of the tail call).
 * Registers in the loop: s0-s3 = r0-r3, a = r4, w0 = r5, w2 = r6 (row 2), end of
 * the activations = r7, u = r8, v = r9, x02 = r10, x13 = r11, n = r12, b = lr.
 *
 * Dense: per group of four inputs 26 instructions for 16 MACs. Four int8 weights
 * w0..w3 are one 32-bit load; SXTB16 gives the halfword pairs (w0, w2) and,
 * rotated by 8, (w1, w3); the activations (a0, a1), (a2, a3) are repacked with
 * PKHBT/PKHTB into (a0, a2) and (a1, a3), shared by the four rows; SMLAD adds both
 * products of a pair. Exact: each product is at most 128 * 32768 = 2^22 and the
 * export proves every partial sum below 2^31, so the int32 sums never wrap (SMLAD
 * only sets Q on signed overflow, which cannot happen). The sums go to acc (STM).
 *
 * Requantisation (m != NULL) of the four sums still in registers. Fast path: all
 * four shifts in 16..31 and all four multipliers in 0..2^15-1, checked at once: the
 * shift bytes S4 = s0 | s1 << 8 | s2 << 16 | s3 << 24 are all in 16..31 iff
 * (S4 & 0xF0F0F0F0) == 0x10101010, and m_i >> 15 == 0 for each (a negative int32
 * is >= 2^31 unsigned): one OR of the five terms is 0. Then k_i = 32 - s_i is in
 * 1..16 and 0x20202020 - S4 has no borrows between bytes, so its bytes are the k_i;
 * LSL by a register uses the register's bottom byte (shifted right by 8 for the
 * next one). M_i = m_i << k_i = m_i * 2^k_i < 2^31 and
 *   floor((acc * m + 2^(s-1)) / 2^s) == floor((acc * M + 2^31) / 2^32)
 * (numerator and denominator multiplied by 2^k): the high word of the exact signed
 * 64-bit acc * M + 2^31, which is SMMULR. USAT #15 gives ReLU and the clamp to
 * 32767. Any other block is requantised by sc_requant_dsp_exact (its sums are stored). */
__attribute__((naked, noinline)) void sc_layer_dsp(
    const int8_t *w __attribute__((unused)), const int32_t *b __attribute__((unused)),
    const int16_t *in __attribute__((unused)), uint16_t n_in __attribute__((unused)),
    uint16_t n_out __attribute__((unused)), int32_t *acc __attribute__((unused)),
    const int32_t *m __attribute__((unused)), const uint8_t *s __attribute__((unused)),
    int16_t *out __attribute__((unused)))
{
    __asm__ volatile(
        ".syntax unified\n\t"
        "uxth r3, r3\n\t"
        "tst r3, #3\n\t"
        "bne 6f\n\t"
        "cmp r3, #0\n\t"
        "beq 6f\n\t"
        "ldrh r12, [sp]\n\t" /* n_out */
        "cmp r12, #4\n\t"
        "blo 6f\n\t"
        "push {r0, r1, r2, r3}\n\t"
        "push {r3, r4, r5, r6, r7, r8, r9, r10, r11, lr}\n\t" /* 56 bytes: 8-aligned */
        "and r4, r12, #3\n\t"
        "str r4, [sp, #56]\n\t" /* n_out % 4: the rows of the tail call */
        "bic r12, r12, #3\n\t"
        "add r4, r1, r12, lsl #2\n\t"
        "str r4, [sp, #0]\n\t" /* end of the biases of the blocks */
        "mov lr, r1\n\t"
        "mov r5, r0\n\t"
        "mov r12, r3\n\t"
        "add r7, r2, r3, lsl #1\n"
        "1:\n\t"
        "ldm lr!, {r0, r1, r2, r3}\n\t"
        "ldr r4, [sp, #48]\n\t"
        "add r6, r5, r12, lsl #1\n"
        "2:\n\t"
        "ldr r8, [r4], #4\n\t"
        "ldr r11, [r4], #4\n\t"
        "pkhbt r10, r8, r11, lsl #16\n\t"
        "pkhtb r11, r11, r8, asr #16\n\t"
        "ldr r8, [r5, r12]\n\t"
        "sxtb16 r9, r8\n\t"
        "smlad r1, r9, r10, r1\n\t"
        "sxtb16 r9, r8, ror #8\n\t"
        "smlad r1, r9, r11, r1\n\t"
        "ldr r8, [r5], #4\n\t"
        "sxtb16 r9, r8\n\t"
        "smlad r0, r9, r10, r0\n\t"
        "sxtb16 r9, r8, ror #8\n\t"
        "smlad r0, r9, r11, r0\n\t"
        "ldr r8, [r6, r12]\n\t"
        "sxtb16 r9, r8\n\t"
        "smlad r3, r9, r10, r3\n\t"
        "sxtb16 r9, r8, ror #8\n\t"
        "smlad r3, r9, r11, r3\n\t"
        "ldr r8, [r6], #4\n\t"
        "sxtb16 r9, r8\n\t"
        "smlad r2, r9, r10, r2\n\t"
        "sxtb16 r9, r8, ror #8\n\t"
        "smlad r2, r9, r11, r2\n\t"
        "cmp r4, r7\n\t"
        "bne 2b\n\t"
        "add r5, r6, r12\n\t" /* r6 walked row 2 to row 3: w0 + 4n, the next block */
        "ldrd r4, r6, [sp, #60]\n\t" /* acc, m */
        "stm r4!, {r0, r1, r2, r3}\n\t"
        "cmp r6, #0\n\t"
        "beq 7f\n\t"
        "ldm r6!, {r8, r9, r10, r11}\n\t" /* m0..m3 */
        "strd r4, r6, [sp, #60]\n\t"
        "ldr r4, [sp, #68]\n\t"
        "ldr r6, [r4], #4\n\t" /* S4 */
        "str r4, [sp, #68]\n\t"
        "and r4, r6, #0xF0F0F0F0\n\t"
        "eor r4, r4, #0x10101010\n\t"
        "orr r4, r4, r8, lsr #15\n\t"
        "orr r4, r4, r9, lsr #15\n\t"
        "orr r4, r4, r10, lsr #15\n\t"
        "orrs r4, r4, r11, lsr #15\n\t"
        "bne 5f\n\t"
        "rsb r6, r6, #0x20202020\n\t" /* the k_i */
        "lsl r8, r8, r6\n\t"
        "smmulr r0, r0, r8\n\t"
        "usat r0, #15, r0\n\t"
        "lsr r6, r6, #8\n\t"
        "lsl r9, r9, r6\n\t"
        "smmulr r1, r1, r9\n\t"
        "usat r1, #15, r1\n\t"
        "lsr r6, r6, #8\n\t"
        "lsl r10, r10, r6\n\t"
        "smmulr r2, r2, r10\n\t"
        "usat r2, #15, r2\n\t"
        "lsr r6, r6, #8\n\t"
        "lsl r11, r11, r6\n\t"
        "smmulr r3, r3, r11\n\t"
        "usat r3, #15, r3\n\t"
        "pkhbt r0, r0, r1, lsl #16\n\t"
        "pkhbt r2, r2, r3, lsl #16\n\t"
        "ldr r4, [sp, #72]\n\t"
        "str r0, [r4], #4\n\t" /* STR may be unaligned on ARMv7-M (not STRD/STM) */
        "str r2, [r4], #4\n\t"
        "str r4, [sp, #72]\n"
        "4:\n\t"
        "ldr r4, [sp, #0]\n\t"
        "cmp lr, r4\n\t"
        "bne 1b\n\t"
        "str r5, [sp, #40]\n\t" /* w and b of the rows left */
        "str lr, [sp, #44]\n\t"
        "ldr r4, [sp, #56]\n\t"
        "cbz r4, 3f\n\t"
        "pop {r3, r4, r5, r6, r7, r8, r9, r10, r11, lr}\n\t"
        "pop {r0, r1, r2, r3}\n"
        "6:\n\t"
        "b sc_layer_dsp_rest\n"
        "7:\n\t" /* m == NULL: only acc advances */
        "str r4, [sp, #60]\n\t"
        "b 4b\n"
        "3:\n\t"
        "pop {r3, r4, r5, r6, r7, r8, r9, r10, r11, lr}\n\t"
        "add sp, sp, #16\n\t"
        "bx lr\n"
        "5:\n\t" /* the exact fallback; acc, m and s have advanced, out not */
        "ldr r0, [sp, #60]\n\t"
        "subs r0, r0, #16\n\t"
        "ldr r1, [sp, #64]\n\t"
        "subs r1, r1, #16\n\t"
        "ldr r2, [sp, #68]\n\t"
        "subs r2, r2, #4\n\t"
        "ldr r4, [sp, #72]\n\t"
        "adds r3, r4, #8\n\t"
        "str r3, [sp, #72]\n\t"
        "movs r3, #4\n\t"
        "push {r4, r5, r12, lr}\n\t" /* out as the 5th argument at [sp]; 8-aligned */
        "bl sc_requant_dsp_exact\n\t"
        "pop {r4, r5, r12, lr}\n\t"
        "b 4b\n\t"
        ".syntax divided\n");
}

void sc_dense_dsp(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                  uint16_t n_out, int32_t *acc)
{
    sc_layer_dsp(w, b, in, n_in, n_out, acc, NULL, NULL, NULL);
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

/* Two output rows (weights at w0 and w0 + n) over n inputs (n >= 1), w0 = row 0's
 * weights, a = the activations, s[0..1] = the running sums: per input one LDRSH
 * shared by the two rows, each row LDRSB + MULS + ADD; 11 instructions per 2 MACs.
 * Naked: plain AAPCS, r4-r11 saved. */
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

static void dense2_v6m(const int8_t *w0, uint32_t n, const int16_t *a, int32_t *s);

/* Arguments of layer4_v6m (word offsets fixed in its asm); the asm copies the first
 * seven to its own frame (there the block pointers advance in place) and keeps s in lr. */
typedef struct {
    const int8_t *w;      /* 0: row 0 of the first block */
    const int32_t *b;     /* 4: its biases */
    uint32_t n;           /* 8: n_in >= 1 */
    int32_t *acc;         /* 12 */
    const int32_t *m;     /* 16: NULL: no requantisation */
    int16_t *out;         /* 20 */
    const int32_t *b_end; /* 24: the end of the biases of the blocks (>= 1 block) */
    const int16_t *in;    /* 28 */
    const uint8_t *s;     /* 32 */
} sc_v6m_layer_t;

/* One neuron of a block's requantisation: t (r1..r4) = sum, M = r5, S = r6 (the s
 * pointer is in lr, the m pointer in r0), r7 scratch. */
#define SC_V6M_RQ(t, k, mo, slow)                                                          \
    "ldr r5, [r0, #" mo "]\n\t"                                                      \
    "lsrs r7, r5, #15\n\t"                                                           \
    "bne " slow "\n\t" /* m < 0 or m >= 2^15 */                                    \
    "cmp " t ", #0\n\t"                                                              \
    "ble .Lv6m_z" k "\n\t" /* ReLU */                                                \
    "mov r6, lr\n\t"                                                                 \
    "ldrb r6, [r6, #" k "]\n\t"                                                      \
    "subs r6, #16\n\t"                                                               \
    "bcc " slow "\n\t" /* s < 16 */                                                \
    "uxth r7, " t "\n\t"                                                             \
    "muls r7, r5, r7\n\t" /* Q = tl * m */                                           \
    "lsrs r7, r7, #15\n\t"                                                           \
    "lsrs " t ", " t ", #16\n\t"                                                     \
    "muls " t ", r5, " t "\n\t" /* P = th * m */                                     \
    "lsls " t ", " t ", #1\n\t"                                                      \
    "adds " t ", " t ", r7\n\t" /* floor(t * m / 2^15) */                            \
    "lsrs " t ", " t ", r6\n\t" /* floor(t * m / 2^(s-1)) */                         \
    "adds " t ", #1\n\t"                                                             \
    "lsrs " t ", " t ", #1\n\t"                                                      \
    "lsrs r7, " t ", #15\n\t"                                                        \
    "bne .Lv6m_sat" k "\n"                                                           \
    ".Lv6m_b" k ":\n\t"

#define SC_V6M_STUBS(t, k)                                                           \
    ".Lv6m_z" k ":\n\t"                                                              \
    "movs " t ", #0\n\t"                                                             \
    "b .Lv6m_b" k "\n"                                                               \
    ".Lv6m_sat" k ":\n\t"                                                            \
    "movs " t ", #128\n\t"                                                           \
    "lsls " t ", " t ", #8\n\t"                                                      \
    "subs " t ", #1\n\t"                                                             \
    "b .Lv6m_b" k "\n"

/* The blocks of four output rows of a layer (sc_layer_v6m has the proofs).
 * Frame, from the top: r3-r7, lr, r8-r11 (40 bytes); the list of the nonzero inputs
 * (x, i), 8 bytes each, n_in + 1 entries reserved; 4 bytes of padding (8-byte
 * alignment at the call of sc_requant_ref); at sp the state: [sp, #0] = row 3 of
 * the last block (w - n before the first), #4 = b of the next block, #8 = n,
 * #12 = acc, #16 = m, #20 = out, #24 = b_end; so the list starts at sp + 32.
 * Block loop: row pointers r0-r3, x = r4, i = r5, product r6, list pointer r7,
 * list end r12, sums r8-r11, lr = s of the next block. */
__attribute__((naked, noinline)) static void layer4_v6m(sc_v6m_layer_t *a __attribute__((unused)))
{
    __asm__ volatile(
        ".syntax unified\n\t"
        "push {r3, r4, r5, r6, r7, lr}\n\t"
        "mov r4, r8\n\t"
        "mov r5, r9\n\t"
        "mov r6, r10\n\t"
        "mov r7, r11\n\t"
        "push {r4, r5, r6, r7}\n\t"
        "ldr r3, [r0, #8]\n\t"
        "adds r4, r3, #1\n\t" /* n + 1 entries: room for the padding */
        "lsls r4, r4, #3\n\t"
        "mov r5, sp\n\t"
        "subs r5, r5, r4\n\t"
        "mov sp, r5\n\t"
        "ldm r0!, {r1, r2, r3, r4, r5, r6, r7}\n\t" /* w, b, n, acc, m, out, b_end */
        "subs r1, r1, r3\n\t" /* w - n: "row 3 of the block before" */
        "sub sp, #4\n\t"
        "push {r1, r2, r3, r4, r5, r6, r7}\n\t"
        "ldr r2, [r0, #0]\n\t" /* in */
        "ldr r1, [r0, #4]\n\t" /* s */
        "mov lr, r1\n\t"
        "add r7, sp, #32\n\t"
        "subs r6, r3, #1\n\t" /* i = n - 1 down to 0 */
        "adds r2, r2, r6\n"
        ".Lv6m_list:\n\t" /* r2 = in + i, so [r2, r6] = in + 2i */
        "ldrsh r4, [r2, r6]\n\t"
        "cmp r4, #0\n\t"
        "beq .Lv6m_skip\n\t"
        "stm r7!, {r4, r6}\n"
        ".Lv6m_skip:\n\t"
        "subs r2, #1\n\t"
        "subs r6, #1\n\t"
        "bpl .Lv6m_list\n\t"
        /* pad with (0, 0) (adds 0 to every sum) to an even count >= 2, for the loop
         * below taking two entries per pass with no test for an empty list */
        "add r4, sp, #32\n\t"
        "subs r4, r7, r4\n\t" /* 8 * count */
        "movs r5, #0\n\t"
        "movs r6, #0\n\t"
        "lsls r4, r4, #28\n\t" /* N: odd count; Z: even count */
        "bpl .Lv6m_even\n\t"
        "stm r7!, {r5, r6}\n"
        ".Lv6m_even:\n\t"
        "bne .Lv6m_padded\n\t"
        "add r4, sp, #32\n\t"
        "cmp r7, r4\n\t"
        "bne .Lv6m_padded\n\t"
        "stm r7!, {r5, r6}\n\t"
        "stm r7!, {r5, r6}\n"
        ".Lv6m_padded:\n\t"
        "mov r12, r7\n\t"
        "b .Lv6m_block\n"
        ".Lv6m_done:\n\t"
        "ldr r4, [sp, #8]\n\t"
        "adds r4, r4, #5\n\t" /* n + 1 entries and the 32 bytes of state and padding */
        "lsls r4, r4, #3\n\t"
        "add sp, r4\n\t"
        "pop {r4, r5, r6, r7}\n\t"
        "mov r8, r4\n\t"
        "mov r9, r5\n\t"
        "mov r10, r6\n\t"
        "mov r11, r7\n\t"
        "pop {r3, r4, r5, r6, r7, pc}\n"
        /* out of line, within the reach of the conditional branches of neurons 0, 1 */
        SC_V6M_STUBS("r1", "0")
        SC_V6M_STUBS("r2", "1")
        ".Lv6m_slow:\n\t" /* the whole block by the reference; its sums are in acc */
        "mov r4, r12\n\t"
        "mov r5, lr\n\t"
        "push {r4, r5}\n\t"
        "ldr r4, [sp, #28]\n\t" /* out */
        "push {r4, r5}\n\t" /* out as the 5th argument at [sp]; 8-aligned */
        "mov r1, r0\n\t"
        "mov r2, lr\n\t"
        "ldr r0, [sp, #28]\n\t" /* acc, past the block */
        "subs r0, #16\n\t"
        "movs r3, #4\n\t"
        "bl sc_requant_ref\n\t"
        "add sp, #8\n\t"
        "pop {r4, r5}\n\t"
        "mov r12, r4\n\t"
        "mov lr, r5\n\t"
        "ldr r0, [sp, #16]\n\t"
        "ldr r6, [sp, #20]\n\t"
        "b .Lv6m_adv\n"
        ".Lv6m_block:\n\t"
        "ldr r7, [sp, #4]\n\t"
        "ldr r0, [sp, #24]\n\t"
        "cmp r7, r0\n\t"
        "beq .Lv6m_done\n\t"
        "ldm r7!, {r3, r4, r5, r6}\n\t"
        "str r7, [sp, #4]\n\t"
        "mov r8, r3\n\t"
        "mov r9, r4\n\t"
        "mov r10, r5\n\t"
        "mov r11, r6\n\t"
        "ldr r4, [sp, #8]\n\t"
        "ldr r3, [sp, #0]\n\t"
        "adds r0, r3, r4\n\t"
        "adds r1, r0, r4\n\t"
        "adds r2, r1, r4\n\t"
        "adds r3, r2, r4\n\t"
        "add r7, sp, #32\n"
        ".Lv6m_mac:\n\t"
        "ldm r7!, {r4, r5}\n\t"
        "ldrsb r6, [r0, r5]\n\t"
        "muls r6, r4, r6\n\t"
        "add r8, r6\n\t"
        "ldrsb r6, [r1, r5]\n\t"
        "muls r6, r4, r6\n\t"
        "add r9, r6\n\t"
        "ldrsb r6, [r2, r5]\n\t"
        "muls r6, r4, r6\n\t"
        "add r10, r6\n\t"
        "ldrsb r6, [r3, r5]\n\t"
        "muls r6, r4, r6\n\t"
        "add r11, r6\n\t"
        "ldm r7!, {r4, r5}\n\t"
        "ldrsb r6, [r0, r5]\n\t"
        "muls r6, r4, r6\n\t"
        "add r8, r6\n\t"
        "ldrsb r6, [r1, r5]\n\t"
        "muls r6, r4, r6\n\t"
        "add r9, r6\n\t"
        "ldrsb r6, [r2, r5]\n\t"
        "muls r6, r4, r6\n\t"
        "add r10, r6\n\t"
        "ldrsb r6, [r3, r5]\n\t"
        "muls r6, r4, r6\n\t"
        "add r11, r6\n\t"
        "cmp r7, r12\n\t"
        "bne .Lv6m_mac\n\t"
        "str r3, [sp, #0]\n\t" /* row 3 of this block */
        "ldr r0, [sp, #12]\n\t"
        "mov r1, r8\n\t"
        "mov r2, r9\n\t"
        "mov r3, r10\n\t"
        "mov r4, r11\n\t"
        "stm r0!, {r1, r2, r3, r4}\n\t"
        "str r0, [sp, #12]\n\t"
        "ldr r0, [sp, #16]\n\t"
        "cmp r0, #0\n\t"
        "beq .Lv6m_block\n\t"
        SC_V6M_RQ("r1", "0", "0", ".Lv6m_slow")
        SC_V6M_RQ("r2", "1", "4", ".Lv6m_slow")
        SC_V6M_RQ("r3", "2", "8", ".Lv6m_slow2")
        SC_V6M_RQ("r4", "3", "12", ".Lv6m_slow2")
        "ldr r6, [sp, #20]\n\t"
        "strh r1, [r6, #0]\n\t"
        "strh r2, [r6, #2]\n\t"
        "strh r3, [r6, #4]\n\t"
        "strh r4, [r6, #6]\n"
        ".Lv6m_adv:\n\t"
        "adds r6, #8\n\t"
        "str r6, [sp, #20]\n\t"
        "adds r0, #16\n\t"
        "str r0, [sp, #16]\n\t"
        "mov r6, lr\n\t"
        "adds r6, #4\n\t"
        "mov lr, r6\n\t"
        "b .Lv6m_block\n"
        SC_V6M_STUBS("r3", "2")
        SC_V6M_STUBS("r4", "3")
        ".Lv6m_slow2:\n\t"
        "b .Lv6m_slow\n\t"
        ".syntax divided\n");
}

/* A whole layer (sc_layer_fn) on ARMv6-M.
 *
 * Dense: the nonzero inputs are listed once per layer as (x, i) pairs (about half of
 * the hidden activations are 0 after ReLU); each block of four rows then takes, per
 * listed input, one LDM of the pair, and per row LDRSB (row base + i) + MULS + ADD:
 * 14 instructions per 4 MACs (two entries per pass; the list is padded with (0, 0)
 * to an even count >= 2), nothing for a zero input. Exact: a zero input adds 0
 * to every sum; the others are listed (and added) from the last input to the first,
 * which gives the same sums: the 32-bit adds are exact modulo 2^32 in any order, and
 * the export proves the true sum below 2^31 in magnitude, so it is that sum.
 *
 * Requantisation (m != NULL) of each block's four sums in registers. Fast path for
 * 0 <= m < 2^15 and s >= 16 (format 1 writes 2^14 <= m < 2^15):
 *   t <= 0: t * m <= 0, so t * m + 2^(s-1) < 2^s and ReLU gives 0.
 *   t > 0: t = th * 2^16 + tl with th < 2^15, tl < 2^16; P = th * m < 2^30 and
 *   Q = tl * m < 2^31, so v = 2P + floor(Q / 2^15) = floor(t * m / 2^15) < 2^32
 *   (2^16 P / 2^15 is an integer). LSRS by s - 16 (0..46; 32 or more gives 0, as
 *   floor(t * m / 2^(s-1)) is then 0 since t * m < 2^46 <= 2^(s-1)) gives
 *   f = floor(t * m / 2^(s-1)) (floors compose), and
 *   floor((f + 1) / 2) = floor((t * m + 2^(s-1)) / 2^s); f + 1 < 2^32. Results of
 *   2^15 or more are clamped to 32767.
 * Any other multiplier or shift: the block is requantised by sc_requant_ref.
 * The head's two rows (n_out % 4 == 2) by dense2_v6m and sc_requant_ref; any other
 * rows left (n_out % 4, or all when n_in == 0) by sc_dense_ref and sc_requant_ref
 * (not in the shipped models; small flash). */
void sc_layer_v6m(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                  uint16_t n_out, int32_t *acc, const int32_t *m, const uint8_t *s,
                  int16_t *out)
{
    uint32_t n = n_in, j = 0;
    if (n != 0u && n_out >= 4u) {
        sc_v6m_layer_t a;
        j = n_out & ~3u;
        a.w = w;
        a.b = b;
        a.in = in;
        a.n = n;
        a.acc = acc;
        a.m = m;
        a.s = s;
        a.out = out;
        a.b_end = b + j;
        layer4_v6m(&a);
    }
    if (n_out - j == 2u && n != 0u) { /* the sincos head */
        acc[j] = b[j];
        acc[j + 1u] = b[j + 1u];
        dense2_v6m(w + j * n, n, in, acc + j);
        if (m != NULL) {
            sc_requant_ref(acc + j, m + j, s + j, 2u, out + j);
        }
    } else if (j < n_out) {
        sc_dense_ref(w + j * n, b + j, in, n_in, (uint16_t)(n_out - j), acc + j);
        if (m != NULL) {
            sc_requant_ref(acc + j, m + j, s + j, (uint16_t)(n_out - j), out + j);
        }
    }
}

#endif /* ARMv6-M */

/* ISO C: a translation unit must not be empty on targets that use none of the above. */
typedef int sc_kernels_arm_unused;

/*
 * Kernel selection and activation layout of the smartcup core: the one table of
 * what each target runs by default. The switches that override it are listed in
 * smartcup.h ("compile switches"). Included by the core's C files and by
 * sc_layer_dsp.S: everything outside the __ASSEMBLER__ guard is preprocessor only.
 *
 *   target                          kernels of sc_mlp.c
 *   Cortex-M4/M7 (ARMv7E-M, DSP)    sc_layer_dsp_blk + sc_head2_dsp_blk over the model's
 *                                   block stream (sc_dsp_blocks.S, smartcup_model_dsp.h;
 *                                   SC_DSP_BLOCKS below), else sc_layer_dsp: dense and
 *                                   requantisation fused (sc_layer_dsp.S; its leftover
 *                                   rows in sc_kernels_arm.c)
 *   Cortex-M0/M0+ (ARMv6-M)         sc_layer_v6m: zero inputs skipped, requantisation
 *                                   fused (sc_kernels_arm.c over sc_layer4_v6m.S and
 *                                   sc_dense2_v6m.S)
 *   AVR                             sc_dense_avr_small (sc_dense_avr.S) when every layer
 *                                   has at most 32 inputs, else sc_dense_avr
 *                                   (sc_kernels_avr.c); sc_requant_avr (sc_requant_avr.S)
 *   anything else (hosts, ARM       sc_dense_ref + sc_requant_ref (sc_dense_ref.c; the
 *   without DSP or ARMv6-M, ...)    fastest on hosts)
 * atan2's division: UDIV on ARMv7E-M (SC_DIV_Q16 = sc_div_q16_udiv, below), the 16-step
 * restoring loop elsewhere (on AVR in sc_atan2_avr.S, the whole atan2 in assembler; and
 * eq. 1's dead-band compare there in sc_eq1_avr.S, sc_deadband_avr).
 *
 * Every kernel equals the plain reference kernels bit for bit
 * (tests/bench/test_bench_kernels.py).
 *
 * Activation layout (one per target, SC_ACT_INTERLEAVED): where sc_mlp.c's activation
 * buffers keep a[i] for the fused layer kernel of the target. 1 on ARMv7E-M with DSP
 * except at -Os (there sc_layer_dsp repacks pairs with PKH instead, the smaller code),
 * 0 everywhere else. Interleaved, each full group of four, a[4g..4g+3], is stored in
 * the order a[4g], a[4g+2], a[4g+1], a[4g+3] (the elements past the last full group in
 * order): SC_ACT_POS(i, n) is where a[i] of n is stored. The 32-bit words of a group
 * are then the pairs (a0, a2) and (a1, a3) that SMLAD takes against the halfword pairs
 * SXTB16 makes of four int8 weights. The permutation swaps two positions, so it is its
 * own inverse. Only the activation buffers of sc_mlp.c and the fused kernel see it
 * (the separate dense and requantisation kernels always see the plain order); the
 * model tables and every result are unchanged.
 */
#ifndef SC_KERNELS_H
#define SC_KERNELS_H

/* ---- activation layout ------------------------------------------------------ */
#if defined(__arm__) && defined(__ARM_FEATURE_DSP) && !defined(__OPTIMIZE_SIZE__)
#define SC_ACT_INTERLEAVED 1
#else
#define SC_ACT_INTERLEAVED 0
#endif
#if SC_ACT_INTERLEAVED
/* positions 1 and 2 of each full group of four swapped */
#define SC_ACT_POS(i, n)                                                                   \
    ((uint32_t)(i) < ((uint32_t)(n) & ~3u)                                                 \
         ? (((uint32_t)(i) & ~3u) | (((uint32_t)(i) & 1u) << 1) | (((uint32_t)(i) >> 1) & 1u)) \
         : (uint32_t)(i))
#else
#define SC_ACT_POS(i, n) ((uint32_t)(i))
#endif

/* ---- input stage -------------------------------------------------------------- */
/* SC_INPUT_SSAT: sc_mlp.c's input stage by two SSATs where the shift allows it (the
 * proof at input_q), on ARM cores with SSAT (ARMv6, ARMv7-M; not ARMv6-M) where speed
 * is asked for (at -Os the M4's loop with its run-time shift test is 28 bytes larger
 * for 17 instructions less: not taken) */
#if defined(__arm__) && defined(__ARM_FEATURE_SAT) && !defined(__OPTIMIZE_SIZE__) && \
    !defined(SC_USE_REF_KERNELS)
#define SC_INPUT_SSAT 1
#else
#define SC_INPUT_SSAT 0
#endif
/* SC_INPUT_NOCLAMP: sc_mlp.c's input stage without the gauge clamp where the shift
 * allows it (the proof at input_q), on ARMv6-M (Cortex-M0/M0+; no SSAT there) where
 * speed is asked for (at -Os 24 bytes larger for 11 instructions less: not taken) */
#if defined(__arm__) && defined(__ARM_ARCH_6M__) && !defined(__OPTIMIZE_SIZE__) && \
    !defined(SC_USE_REF_KERNELS)
#define SC_INPUT_NOCLAMP 1
#else
#define SC_INPUT_NOCLAMP 0
#endif
/* SC_INPUT_FLOORS: sc_mlp.c's input stage as nested floors (the proof at input_q), on
 * AVR (-263 cycles of about 700 for four inputs, 4 bytes smaller at -Os) */
#if defined(__AVR__) && !defined(SC_USE_REF_KERNELS)
#define SC_INPUT_FLOORS 1
#else
#define SC_INPUT_FLOORS 0
#endif

/* ---- the DSP block stream ------------------------------------------------------ */
/* SC_DSP_BLOCKS: where the target runs sc_layer_dsp by default with interleaved
 * activations (Cortex-M4/M7 except at -Os) and the model's smartcup_model_dsp.h is
 * found with its block stream, the layers of sc_mlp_predict, sc_mlp_predict_flags
 * and sc_mlp_trace run sc_layer_dsp_blk / sc_head2_dsp_blk (sc_dsp_blocks.S) over
 * it instead of sc_layer_dsp over the tables of smartcup_model.h */
#if defined(__arm__) && defined(__ARM_FEATURE_DSP) && SC_ACT_INTERLEAVED && \
    !defined(SC_USE_REF_KERNELS) && !defined(SC_LAYER_KERNEL) && !defined(SC_DENSE_KERNEL) && \
    !defined(SC_REQUANT_KERNEL)
#define SC_DSP_BLOCKS 1
#else
#define SC_DSP_BLOCKS 0
#endif

/* ---- default kernels ---------------------------------------------------------- */
/* AVR: when smartcup_model.h is included (sc_mlp.c) and every layer suits
 * sc_dense_avr_small (at most 32 inputs), sc_mlp uses it and sc_dense_ref is not
 * linked. */
#if defined(__AVR__) && defined(SC_MODEL_N_IN) && SC_MODEL_N_IN <= 32 && \
    SC_MODEL_MAX_WIDTH <= 32
#define SC_AVR_MODEL_DIMS_SMALL 1
#else
#define SC_AVR_MODEL_DIMS_SMALL 0
#endif

#if !defined(SC_USE_REF_KERNELS)
/* Cortex-M4/M7 and M0/M0+: one fused layer kernel unless kernels are chosen
 * explicitly. */
#if !defined(SC_LAYER_KERNEL) && !defined(SC_DENSE_KERNEL) && !defined(SC_REQUANT_KERNEL)
#if defined(__arm__) && defined(__ARM_FEATURE_DSP)
#define SC_LAYER_KERNEL sc_layer_dsp
#elif defined(__arm__) && defined(__ARM_ARCH_6M__)
#define SC_LAYER_KERNEL sc_layer_v6m
#endif
#endif /* SC_LAYER_KERNEL */
#if defined(__AVR__) && !defined(SC_DENSE_KERNEL)
#if SC_AVR_MODEL_DIMS_SMALL
#define SC_DENSE_KERNEL sc_dense_avr_small
#else
#define SC_DENSE_KERNEL sc_dense_avr
#endif
#endif
#if defined(__AVR__) && !defined(SC_REQUANT_KERNEL)
#define SC_REQUANT_KERNEL sc_requant_avr
#endif
#endif /* SC_USE_REF_KERNELS */

/* everywhere else, and for what is not chosen above */
#if !defined(SC_DENSE_KERNEL)
#define SC_DENSE_KERNEL sc_dense_ref
#endif
#if !defined(SC_REQUANT_KERNEL)
#define SC_REQUANT_KERNEL sc_requant_ref
#endif
#if !defined(SC_LAYER_KERNEL)
#define SC_LAYER_KERNEL NULL /* separate dense and requantisation kernels */
#endif

#ifndef __ASSEMBLER__

#include <stddef.h>
#include <stdint.h>

#include "smartcup.h"

/* A whole layer: the dense sums to acc and, when m != NULL, their requantisation to
 * out (m, s as for sc_requant_fn); the same results as sc_dense_ref followed by
 * sc_requant_ref. */
typedef void (*sc_layer_fn)(const int8_t *w, const int32_t *b, const int16_t *in,
                            uint16_t n_in, uint16_t n_out, int32_t *acc, const int32_t *m,
                            const uint8_t *s, int16_t *out);
#if defined(__arm__) && defined(__ARM_FEATURE_DSP)
/* in and out in the target's activation layout (SC_ACT_POS); in word-aligned (read by
 * LDM), out any halfword address */
void sc_layer_dsp(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                  uint16_t n_out, int32_t *acc, const int32_t *m, const uint8_t *s,
                  int16_t *out);
#endif
#if SC_DSP_BLOCKS
/* over the block stream of smartcup_model_dsp.h (sc_dsp_blocks.S): a hidden layer
 * whose blocks are p .. p_end, and the two rows of the sincos head; in and out
 * interleaved (SC_ACT_POS) and word-aligned; n_in a nonzero multiple of 4 */
void sc_layer_dsp_blk(const uint32_t *p, const int16_t *in, uint32_t n_in,
                      const uint32_t *p_end, int32_t *acc, int16_t *out);
void sc_head2_dsp_blk(const uint32_t *p, const int16_t *in, uint32_t n_in, int32_t *acc);
#endif
#if defined(__arm__) && defined(__ARM_ARCH_6M__)
/* Arguments of sc_layer4_v6m (word offsets fixed in sc_layer4_v6m.S); the asm copies
 * the first seven to its own frame (there the block pointers advance in place) and
 * keeps s in lr. */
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
/* sc_layer_v6m's parts in assembler: the blocks of four rows (sc_layer4_v6m.S) and
 * the two rows of the sincos head, s[0..1] += rows w0, w0 + n times a (sc_dense2_v6m.S). */
void sc_layer4_v6m(sc_v6m_layer_t *a);
void sc_dense2_v6m(const int8_t *w0, uint32_t n, const int16_t *a, int32_t *s);
void sc_layer_v6m(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                  uint16_t n_out, int32_t *acc, const int32_t *m, const uint8_t *s,
                  int16_t *out);
#endif
#if defined(__AVR__)
void sc_dense_avr(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                  uint16_t n_out, int32_t *acc);
/* sc_dense_avr_small (sc_dense_avr.S): 1 <= n_in <= 32, n_out <= 255, no fallback, so an
 * image whose layers all qualify does not link sc_dense_ref; sc_dense_avr: any dims;
 * sc_requant_avr (sc_requant_avr.S). */
void sc_dense_avr_small(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                        uint16_t n_out, int32_t *acc);
void sc_requant_avr(const int32_t *acc, const int32_t *m, const uint8_t *s, uint16_t n,
                    int16_t *out);
/* sc_deadband_avr (sc_eq1_avr.S): 1 if vx^2 + vy^2 < db^2 exactly, else 0. */
uint8_t sc_deadband_avr(int32_t vx, int32_t vy, uint32_t db);
#endif

/* Exact r = floor(num * 2^16 / den) for 0 <= num < den (the atan2 ratio), used by
 * sc_atan2.c instead of its 16-step restoring division where a divider exists.
 * ARMv7E-M (UDIV): for den >= 2^16 with k = clz(den), D = den >> (16 - k) is in
 * [2^15, 2^16) and q = (num << k) / D satisfies q* <= q <= q* + 2 for the true
 * q* (D * 2^(16-k) <= den < (D + 1) * 2^(16-k) and num << k < (D + 1) * 2^16, so
 * q - q* < (num << k) / (D (D + 1)) + 1 < 2^16 / D + 1 <= 3); at most two steps
 * down while q * den > num * 2^16 (a 64-bit UMULL compare) give q*. */
#if !defined(SC_USE_REF_KERNELS) && !defined(SC_DIV_Q16)
#if defined(__arm__) && defined(__ARM_ARCH_7EM__)
static inline uint32_t sc_div_q16_udiv(uint32_t num, uint32_t den)
{
    uint32_t k, q;
    uint64_t target;
    if (den < 65536u) {
        return (num << 16) / den;
    }
    k = (uint32_t)__builtin_clz(den);
    q = (num << k) / (den >> (16u - k));
    target = (uint64_t)num << 16;
    while ((uint64_t)q * den > target) {
        q--;
    }
    return q;
}
#define SC_DIV_Q16(num, den) sc_div_q16_udiv((num), (den))
#endif
#endif /* SC_DIV_Q16 */

#endif /* __ASSEMBLER__ */

#endif /* SC_KERNELS_H */

/*
 * Optimised Cortex-M kernels of the smartcup core (same results as sc_dense_ref /
 * sc_requant_ref bit for bit; tests: tests/bench/test_bench_kernels.py).
 *
 * sc_layer_dsp (ARMv7E-M, __ARM_FEATURE_DSP): a whole layer, the dense sums with
 * SMLAD/SXTB16 four rows at a time and, for hidden layers, the requantisation of
 * each block's four sums while they are in registers (SMMULR + USAT), in
 * sc_layer_dsp.S with its proofs; here the rows it leaves (sc_layer_dsp_rest) and
 * its exact fallback (sc_requant_dsp_exact). Their activations (in, out) are
 * in the activation layout of the target (SC_ACT_POS, sc_kernels.h).
 *
 * sc_layer_v6m (ARMv6-M, Cortex-M0/M0+): a whole layer over the list of its
 * nonzero inputs, four rows per pass, with the requantisation in registers (the
 * proofs are at the function; the blocks in sc_layer4_v6m.S, the head's two rows in
 * sc_dense2_v6m.S).
 */
#include "sc_internal.h"
#include "sc_kernels.h"
#include "smartcup.h"

#if defined(__arm__) && defined(__ARM_FEATURE_DSP)

void sc_requant_dsp_exact(const int32_t *acc, const int32_t *m, const uint8_t *s,
                          uint16_t n, int16_t *out);

/* The exact requantisation for any multiplier and shift (the fallback of
 * sc_layer_dsp; small, not fast). v = acc * m is exact in int64. v < 0: then
 * v + 2^(s-1) < 2^s, so the result is <= 0 and ReLU gives 0. v >= 0, s >= 1:
 * floor((v + 2^(s-1)) / 2^s) = floor((floor(v / 2^(s-1)) + 1) / 2) (nested floors
 * with integer divisors compose), i.e. s - 1 single-bit shifts, + 1, one more
 * shift; s == 0: v. out is in the activation layout over its n values (SC_ACT_POS). */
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
        out[SC_ACT_POS(j, n)] = (int16_t)(r > (uint64_t)SC_ACT_MAX ? (uint64_t)SC_ACT_MAX : r);
    }
}

void sc_layer_dsp_rest(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                       uint16_t n_out, int32_t *acc, const int32_t *m, const uint8_t *s,
                       int16_t *out);

/* Rows sc_layer_dsp leaves (n_out % 4 rows other than the two of a head, or every
 * row when n_in % 4 != 0 or n_out < 2 (< 4 at -Os)); m == NULL: no requantisation.
 * in and out are in the activation layout over their n_in and n_out values
 * (SC_ACT_POS). */
void sc_layer_dsp_rest(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                       uint16_t n_out, int32_t *acc, const int32_t *m, const uint8_t *s,
                       int16_t *out)
{
    const uint32_t n = n_in;
    uint32_t j, i;
    for (j = 0; j < n_out; j++) { /* plain MACs: no shipped model comes here */
        const int8_t *w0 = w + j * n;
        int32_t s0 = b[j];
        for (i = 0; i < n; i++) {
            s0 += (int32_t)w0[i] * (int32_t)in[SC_ACT_POS(i, n)];
        }
        acc[j] = s0;
    }
    if (m != NULL) {
        sc_requant_dsp_exact(acc, m, s, n_out, out);
    }
}

#endif /* __ARM_FEATURE_DSP */

#if defined(__arm__) && defined(__ARM_ARCH_6M__)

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
 * The head's two rows (n_out % 4 == 2) by sc_dense2_v6m and sc_requant_ref; any other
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
        sc_layer4_v6m(&a);
    }
    if (n_out - j == 2u && n != 0u) { /* the sincos head */
        acc[j] = b[j];
        acc[j + 1u] = b[j + 1u];
        sc_dense2_v6m(w + j * n, n, in, acc + j);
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

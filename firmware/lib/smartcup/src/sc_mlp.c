/* The integer MLP, model info and self-test. The only translation unit that
 * includes the model tables of smartcup_model.h. */
#define SC_MODEL_DEFINE_TABLES
#include "smartcup_model.h"
#include "sc_cup.h" /* the chamber count, the body offset */

#include "sc_internal.h"
#include "smartcup.h"
#include "sc_kernels.h" /* the kernels and the activation layout of the target */

/* The DSP block stream of the model (smartcup_model_dsp.h, rendered by the exporter
 * beside smartcup_model.h) where the target runs it and the header is found. */
#if SC_DSP_BLOCKS && defined(__has_include)
#if __has_include("smartcup_model_dsp.h")
#include "smartcup_model_dsp.h"
#endif
#endif
#if SC_DSP_BLOCKS && defined(SC_MODEL_DSP_BLOCKS)
#define SC_MLP_DSP_BLOCKS SC_MODEL_DSP_BLOCKS
#else
#define SC_MLP_DSP_BLOCKS 0
#endif

#if !defined(SC_MODEL_FORMAT_VERSION) || (SC_MODEL_FORMAT_VERSION != SC_FORMAT_VERSION && \
                                           SC_MODEL_FORMAT_VERSION != SC_FORMAT_VERSION_CHAMBERS)
#error "smartcup_model.h has a different format version than this core: re-export it"
#endif
#if SC_MODEL_HEAD != SC_HEAD_SINCOS || SC_MODEL_N_OUT != 2
#error "smartcup_model.h: this core needs the sincos head"
#endif
#if SC_MODEL_N_LAYERS + 1 > SC_INFO_MAX_DIMS
#error "smartcup_model.h: too many layers"
#endif

typedef struct {
    int32_t *out;
    size_t cap;
    size_t pos;
} sc_trace_t;

/* One value into the trace: every value advances pos (so the caller learns the length
 * the whole trace needs); only those below cap are stored. */
static void trace_put(sc_trace_t *t, int32_t x)
{
    if (t->pos < t->cap) {
        t->out[t->pos] = x;
    }
    t->pos++;
}

static void trace_put32(sc_trace_t *t, const int32_t *v, uint16_t n)
{
    uint16_t i;
    for (i = 0; t != NULL && i < n; i++) {
        trace_put(t, v[i]);
    }
}

/* n activations, traced in order; il: they are stored interleaved (SC_ACT_POS). */
static void trace_put16(sc_trace_t *t, const int16_t *v, uint16_t n, uint8_t il)
{
    uint16_t i;
    for (i = 0; t != NULL && i < n; i++) {
        trace_put(t, v[il ? SC_ACT_POS(i, n) : i]);
    }
}

/* Inlined into each caller, so sc_mlp_predict (trace == NULL, fixed kernels) carries
 * neither the trace code nor indirect calls; an image that never calls sc_mlp_trace or
 * sc_mlp_predict_ref does not link their copies (-ffunction-sections --gc-sections). */
#if defined(__GNUC__)
#define SC_MLP_INLINE static inline __attribute__((always_inline))
#else
#define SC_MLP_INLINE static
#endif

/* SC_BENCH_MARK(id): a hook between the stages of the MLP for
 * benchmarks/bench_avr_profile.py, which defines it (an I/O register write that the
 * simavr runner timestamps); by default no code. Marks: 0x10 before the input stage,
 * 0x11 after it, 0x20 + l after layer l's dense kernel, 0x30 + l after its
 * requantisation, 0x50 before the atan2, 0x51 after it. */
#ifndef SC_BENCH_MARK
#define SC_BENCH_MARK(id) ((void)0)
#endif

/* Out-of-envelope check of one layer's int16 outputs (docs/fixed-point.md): any value
 * equal to hi, or to lo when check_lo, sets bit. Runs on the layer outputs after the
 * kernels, so every kernel variant gives the same flags. */
SC_MLP_INLINE uint8_t envelope_bits(const int16_t *v, uint16_t n, int16_t lo, uint8_t check_lo,
                                    int16_t hi, uint8_t bit)
{
    uint16_t i;
    for (i = 0; i < n; i++) {
        if (v[i] == hi || (check_lo && v[i] == lo)) {
            return bit;
        }
    }
    return 0u;
}

/* On ARM the layer loop is unrolled at compile time (the dims and table offsets become
 * constants, the loop bookkeeping goes): about 70-100 fewer instructions per
 * sc_mlp_predict with a fused layer kernel. Done where speed is asked for (-O2), and on
 * ARMv6-M also at -Os; AVR and Cortex-M4 at -Os keep the loop (flash first; AVR's
 * tables are PROGMEM reads that do not fold). */
#if defined(__arm__) && defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 8 && \
    (!defined(__OPTIMIZE_SIZE__) || defined(__ARM_ARCH_6M__))
#define SC_MLP_UNROLL 1
#else
#define SC_MLP_UNROLL 0
#endif

/* Input i of the input stage: sat_int16(rshift_round(clamp(g_i), k_i)).
 *
 * SC_INPUT_SSAT (sc_kernels.h: ARM with SSAT), for k_i <= 9: the same value as
 * sat_int16(rshift_round(sat25(g_i), k_i)), sat25 = the clamp to [-2^24, 2^24 - 1]
 * (SSAT #25), the outer clamp SSAT #16: two saturations and the rounding add.
 * Proof: f(x) = sat_int16(rshift_round(x, k)) is non-decreasing in x. sat25 and the
 * clamp to +-SC_P_MAX_CPA agree on [-2^24, 2^24 - 1] (2^24 <= SC_P_MAX_CPA, checked
 * below). Above it both give at least 2^24 - 1, where f is already 32767: for k >= 1
 * rshift_round(2^24 - 1, k) = floor((2^24 - 1 + 2^(k-1)) / 2^k) = 2^(24-k) >= 2^15
 * for k <= 9, and 2^24 - 1 >= 2^15 for k = 0. Below it both give at most -2^24,
 * where f is -32768: rshift_round(-2^24, k) = -2^(24-k) + floor(2^(k-1) / 2^k) =
 * -2^(24-k) <= -2^15. So f(sat25(g)) = f(clamp(g)) for every int32 g; the rounding
 * add cannot overflow (|sat25(g)| <= 2^24, 2^(k-1) <= 2^8).
 *
 * SC_INPUT_NOCLAMP (sc_kernels.h: ARMv6-M), for 2 <= k_i <= 9: the same value as
 * sat_int16(floor((floor(g_i / 2^(k-1)) + 1) / 2)), no clamp. The nested floors
 * (integer divisors compose) are rshift_round(g, k) = floor((g + 2^(k-1)) / 2^k),
 * and floor(g / 2^(k-1)) is in [-2^30, 2^30 - 1] for k >= 2, so the + 1 cannot
 * overflow for any int32 g. The clamp does not change the result: f is
 * non-decreasing, f(SC_P_MAX_CPA) = 32767 (rshift_round(x, k) >= 32767 for
 * x >= 32767 * 2^k - 2^(k-1), at most 16,776,448 for k <= 9) and f(-SC_P_MAX_CPA) =
 * -32768 (for x <= -32767 * 2^k - 2^(k-1) - 1, at least -16,776,961), both because
 * SC_P_MAX_CPA >= 2^24; beyond +-SC_P_MAX_CPA f stays at those values.
 *
 * SC_INPUT_FLOORS (sc_kernels.h: AVR), for any k_i: x = clamp(g_i), then for k >= 1
 * sat_int16(floor((floor(x / 2^(k-1)) + 1) / 2)), the same nested floors as above
 * (rshift_round(x, k) = floor((x / 2^(k-1) + 1) / 2) = floor((floor(x / 2^(k-1)) + 1) / 2):
 * floor(y + 1) = floor(y) + 1 and floor(floor(z) / 2) = floor(z / 2)); |x| <=
 * SC_P_MAX_CPA < 2^31 - 1, so the + 1 cannot overflow. No 2^(k-1) to build: on AVR a
 * variable shift is a loop per bit, so one shift loop of k - 1 bits and one bit instead
 * of 2^(k-1) (k - 1 bits) and a shift of k. */
#if SC_INPUT_SSAT || SC_INPUT_NOCLAMP
#if SC_P_MAX_CPA < 16777216L
#error "the input stage's fast path needs SC_P_MAX_CPA >= 2^24"
#endif
#endif
#if SC_INPUT_SSAT
#include <arm_acle.h>
#endif
#if SC_INPUT_NOCLAMP || SC_INPUT_FLOORS
/* floor(v / 2^s) without the implementation-defined >> of negative numbers */
SC_MLP_INLINE int32_t floor_shift32(int32_t v, uint8_t s)
{
    return v >= 0 ? (v >> s) : ~((~v) >> s);
}
#endif
SC_MLP_INLINE int16_t input_q(const int32_t *gauge_cpa, uint16_t i)
{
    const uint8_t k = SC_READ_U8(&sc_model_in_shift[i]);
    int32_t q;
#if SC_INPUT_SSAT
    if (k <= 9u) {
        return (int16_t)__ssat(sc_rshift_round32(__ssat(gauge_cpa[i], 25), k), 16);
    }
#endif
#if SC_INPUT_NOCLAMP
    if (k >= 2u && k <= 9u) {
        q = floor_shift32(floor_shift32(gauge_cpa[i], (uint8_t)(k - 1u)) + 1, 1u);
    } else
#endif
    {
#if SC_INPUT_FLOORS
        q = sc_clamp_gauge(gauge_cpa[i]);
        if (k != 0u) {
            q = floor_shift32(floor_shift32(q, (uint8_t)(k - 1u)) + 1, 1u);
        }
#else
        q = sc_rshift_round32(sc_clamp_gauge(gauge_cpa[i]), k);
#endif
    }
    if (q > 32767) {
        q = 32767;
    } else if (q < -32768) {
        q = -32768;
    }
    return (int16_t)q;
}

/* Where input i sits in the activation layout (SC_ACT_POS over the SC_MODEL_N_IN inputs;
 * fewer than four inputs form no full group and keep the plain order). */
#if SC_MODEL_N_IN >= 4
#define SC_IN_POS(i) SC_ACT_POS(i, SC_MODEL_N_IN)
#else
#define SC_IN_POS(i) (i)
#endif

SC_MLP_INLINE uint16_t mlp_run(const int32_t *gauge_cpa, sc_dense_fn dense,
                               sc_requant_fn requant, sc_layer_fn layer, sc_trace_t *trace,
                               uint8_t *flags)
{
    /* each activation buffer word-aligned (an even row length in a union with a word):
     * the fused DSP kernel reads its inputs by LDM */
    union {
        int16_t v[2][(SC_MODEL_MAX_WIDTH + 1) & ~1];
        uint32_t align;
    } buf;
    int16_t(*act)[(SC_MODEL_MAX_WIDTH + 1) & ~1] = buf.v;
    int32_t acc[SC_MODEL_MAX_WIDTH];
    uint8_t cur = 0;
    uint8_t l;
    uint16_t i;
#if defined(__AVR__)
    /* the requantisation tables' offset is boff: only the last layer is not hidden, so
     * at every hidden layer both offsets are the sum of the earlier layers' n_out (one
     * register pair fewer live across the kernel calls on AVR) */
    size_t woff = 0, boff = 0;
#define qoff boff
#else
    size_t woff = 0, boff = 0, qoff = 0;
#endif
#if SC_MLP_DSP_BLOCKS
    size_t doff = 0; /* the layer's first word in sc_model_dsp_blocks */
#endif
    uint16_t angle;
    /* the fused kernel of DSP targets keeps the activations interleaved */
    const uint8_t il = layer != NULL && SC_ACT_INTERLEAVED;

    SC_BENCH_MARK(0x10);
    /* 1. input stage: q0 = sat_int16(rshift_round(clamp(g), k)) */
#if SC_MLP_UNROLL && !defined(__OPTIMIZE_SIZE__) /* not at -Os: ARMv6-M +72 B for -53 */
    if (trace == NULL) { /* sc_mlp_predict and _flags: the positions and shifts fold */
        _Pragma("GCC unroll 4")
        for (i = 0; i < SC_MODEL_N_IN; i++) {
            act[0][il ? SC_IN_POS(i) : i] = input_q(gauge_cpa, i);
        }
    } else
#endif
    {
        for (i = 0; i < SC_MODEL_N_IN; i++) {
            act[0][il ? SC_IN_POS(i) : i] = input_q(gauge_cpa, i);
        }
    }
    if (trace != NULL) {
        trace_put16(trace, act[0], SC_MODEL_N_IN, il);
    }
    if (flags != NULL) {
        *flags = envelope_bits(act[0], SC_MODEL_N_IN, -32768, 1u, 32767, SC_MLP_OOE_INPUT);
    }

    SC_BENCH_MARK(0x11);
    /* 2./3. dense layers; hidden ones requantised to int16 0..SC_ACT_MAX */
#if SC_MLP_UNROLL
    _Pragma("GCC unroll 16")
#endif
    for (l = 0; l < SC_MODEL_N_LAYERS; l++) {
        uint16_t n_in = SC_READ_U8(&sc_model_dims[l]);
        uint16_t n_out = SC_READ_U8(&sc_model_dims[l + 1u]);
        uint8_t hidden = l + 1u < SC_MODEL_N_LAYERS;
#if SC_MLP_DSP_BLOCKS
        if (layer == sc_layer_dsp) { /* over the block stream */
            if (hidden) {
                const size_t words = (size_t)(n_out / 4u) * (8u + n_in);
                sc_layer_dsp_blk(&sc_model_dsp_blocks[doff], act[cur], n_in,
                                 &sc_model_dsp_blocks[doff + words], acc, act[cur ^ 1u]);
                doff += words;
            } else {
                sc_head2_dsp_blk(&sc_model_dsp_blocks[doff], act[cur], n_in, acc);
                doff += 2u + n_in / 2u;
            }
        } else
#endif
        if (layer != NULL) { /* dense and requantisation in one kernel */
            layer(&sc_model_w[woff], &sc_model_b[boff], act[cur], n_in, n_out, acc,
                  hidden ? &sc_model_m[qoff] : NULL, hidden ? &sc_model_s[qoff] : NULL,
                  act[cur ^ 1u]);
        } else {
            dense(&sc_model_w[woff], &sc_model_b[boff], act[cur], n_in, n_out, acc);
        }
        SC_BENCH_MARK(0x20 + l);
        if (trace != NULL) {
            trace_put32(trace, acc, n_out);
        }
        if (hidden) {
            if (layer == NULL) {
                requant(acc, &sc_model_m[qoff], &sc_model_s[qoff], n_out, act[cur ^ 1u]);
            }
            SC_BENCH_MARK(0x30 + l);
            cur ^= 1u;
            if (trace != NULL) {
                trace_put16(trace, act[cur], n_out, il);
            }
            if (flags != NULL) {
                *flags |= envelope_bits(act[cur], n_out, 0, 0u, SC_ACT_MAX, SC_MLP_OOE_ACT);
            }
#if !defined(__AVR__)
            qoff += n_out;
#endif
        }
        woff += (size_t)n_in * n_out;
        boff += n_out;
    }

#if defined(__AVR__)
#undef qoff
#endif
    /* 4. head sincos: the angle of (acc[0], acc[1]), the body offset added */
    SC_BENCH_MARK(0x50);
    angle = SC_BODY_OFFSET(sc_atan2_cdeg(acc[1], acc[0]));
    SC_BENCH_MARK(0x51);
    if (trace != NULL) {
        int32_t a32 = angle;
        trace_put32(trace, &a32, 1);
    }
    return angle;
}

uint16_t sc_mlp_predict(const int32_t *gauge_cpa)
{
    return mlp_run(gauge_cpa, SC_DENSE_KERNEL, SC_REQUANT_KERNEL, SC_LAYER_KERNEL, NULL, NULL);
}

uint16_t sc_mlp_predict_flags(const int32_t *gauge_cpa, uint8_t *flags)
{
#if defined(__AVR__) && defined(__OPTIMIZE_SIZE__)
    /* the flags written in place, their checks skipped for flags == NULL (the
     * sc_mlp_predict entry above) */
    return mlp_run(gauge_cpa, SC_DENSE_KERNEL, SC_REQUANT_KERNEL, SC_LAYER_KERNEL, NULL, flags);
#else
    uint8_t f = 0u;
    uint16_t angle =
        mlp_run(gauge_cpa, SC_DENSE_KERNEL, SC_REQUANT_KERNEL, SC_LAYER_KERNEL, NULL, &f);
    if (flags != NULL) {
        *flags = f;
    }
    return angle;
#endif
}

uint16_t sc_mlp_predict_ref(const int32_t *gauge_cpa)
{
    return mlp_run(gauge_cpa, sc_dense_ref, sc_requant_ref, NULL, NULL, NULL);
}

size_t sc_mlp_trace(const int32_t *gauge_cpa, int32_t *out, size_t cap)
{
    sc_trace_t t;
    t.out = out;
    t.cap = out == NULL ? 0 : cap;
    t.pos = 0;
    (void)mlp_run(gauge_cpa, SC_DENSE_KERNEL, SC_REQUANT_KERNEL, SC_LAYER_KERNEL, &t, NULL);
    return t.pos;
}

void sc_model_info(sc_model_info_t *info)
{
    uint8_t i;
    info->format_version = SC_MODEL_FORMAT_VERSION;
    info->core_version = SC_CORE_VERSION;
    info->head = SC_MODEL_HEAD;
    info->n_layers = SC_MODEL_N_LAYERS;
    for (i = 0; i < SC_INFO_MAX_DIMS; i++) { /* one loop: no memset idiom */
        info->dims[i] = i <= SC_MODEL_N_LAYERS ? SC_READ_U8(&sc_model_dims[i]) : 0u;
    }
    for (i = 0; i < 8u; i++) {
        info->hash[i] = SC_READ_U8(&sc_model_hash[i]);
    }
    info->trace_len = SC_MODEL_TRACE_LEN;
    info->n_tests = SC_MODEL_N_TESTS;
}

uint8_t sc_selftest(uint8_t *first_fail)
{
    uint8_t t, k, fails = 0;
    if (first_fail != NULL) {
        *first_fail = 0xFFu;
    }
    for (t = 0; t < SC_MODEL_N_TESTS; t++) {
        /* a vector of the MLP's inputs; eq. 1 reads the first SC_MODEL_N_CHAMBERS */
        int32_t g[SC_MODEL_N_IN];
        for (k = 0; k < (unsigned)SC_MODEL_N_IN; k++) {
            g[k] = SC_READ_I32(&sc_model_test_g[t * (unsigned)SC_MODEL_N_IN + k]);
        }
        if (sc_eq1_predict(g, SC_READ_U32(&sc_model_test_deadband[t])) !=
                SC_READ_U16(&sc_model_test_eq1[t]) ||
            sc_mlp_predict_flags(g, NULL) != SC_READ_U16(&sc_model_test_mlp[t])) {
            if (fails == 0 && first_fail != NULL) {
                *first_fail = t;
            }
            fails++;
        }
    }
    return fails;
}

/* Eq. 1 (model-based) for the cup's n chambers, integer (docs/fixed-point.md, "Eq. 1"). */
#include "sc_internal.h"
#include "smartcup_model.h"
#include "sc_cup.h" /* the chamber count, eq. 1's vectors and shifts, the body offset */
#include "smartcup.h"
#include "sc_kernels.h" /* sc_deadband_avr */

/* The dead-band compare vx^2 + vy^2 < db^2, exact. On AVR sc_deadband_avr
 * (sc_eq1_avr.S: max(|vx|, |vy|) >= db is outside, else three 32 x 32 -> 64 bit
 * squares by shift-and-add and an 8-byte compare; the uint64 C form links
 * __muldi3/__umulsidi3/__adddi3/__cmpdi2). The switch
 * SC_EQ1_DEADBAND_32 (smartcup.h) selects a portable C form without 64-bit arithmetic
 * (byte loops) instead, on any target. */
#if defined(__AVR__) && !defined(SC_EQ1_DEADBAND_32)
#define inside_deadband(vx, vy, db) sc_deadband_avr((vx), (vy), (db))
#elif defined(SC_EQ1_DEADBAND_32)
/* acc += x^2, acc a little-endian base-256 number of 8 digits: the 16 byte products
 * x_i x_j (each <= 255^2 < 2^16) are added at digit i + j with the carry propagated
 * until nothing is left to add: exact schoolbook multiplication. The callers' sums
 * stay below 2^64 (vx^2 + vy^2 < 2^63 for |vx|, |vy| < 2^31; db^2 < 2^64 alone), so
 * no carry leaves digit 7 and k never passes 7. */
static void add_square(uint8_t acc[8], uint32_t x)
{
    uint8_t d[4];
    uint8_t i, j, k;
    for (i = 0; i < 4u; i++) {
        d[i] = (uint8_t)x;
        x >>= 8;
    }
    for (i = 0; i < 4u; i++) {
        for (j = 0; j < 4u; j++) {
            uint16_t c = (uint16_t)((uint16_t)d[i] * d[j]);
            for (k = (uint8_t)(i + j); c != 0u; k++) {
                c = (uint16_t)(c + acc[k]);
                acc[k] = (uint8_t)c;
                c >>= 8;
            }
        }
    }
}

/* vx^2 + vy^2 < db^2 exactly, for |vx|, |vy| < 2^31 (the export's eq. 1 bound). Two
 * exact 32-bit pre-checks decide most cases (ax = |vx|, ay = |vy|; ax + ay < 2^32 fits):
 *   max(ax, ay) >= db  ->  vx^2 + vy^2 >= max^2 >= db^2: not inside;
 *   ax + ay < db       ->  vx^2 + vy^2 <= (ax + ay)^2 < db^2: inside;
 * the rest in byte arithmetic: both sides as 8-digit numbers, compared from the most
 * significant digit down. */
#if defined(__GNUC__)
__attribute__((noinline)) /* its own frame: sc_eq1_predict keeps few registers */
#endif
static uint8_t inside_deadband(int32_t vx, int32_t vy, uint32_t db)
{
    uint8_t mag[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    uint8_t lim[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    uint8_t k = 8;
    uint32_t ax = vx < 0 ? (uint32_t)0 - (uint32_t)vx : (uint32_t)vx;
    uint32_t ay = vy < 0 ? (uint32_t)0 - (uint32_t)vy : (uint32_t)vy;
    if (ax >= db || ay >= db) {
        return 0;
    }
    if (ax + ay < db) {
        return 1;
    }
    add_square(mag, ax);
    add_square(mag, ay);
    add_square(lim, db);
    do {
        k--;
        if (mag[k] != lim[k]) {
            return (uint8_t)(mag[k] < lim[k]);
        }
    } while (k != 0u);
    return 0; /* equal: not inside */
}
#else
static uint8_t inside_deadband(int32_t vx, int32_t vy, uint32_t db)
{
    uint64_t mag2 = (uint64_t)((int64_t)vx * vx) + (uint64_t)((int64_t)vy * vy);
    return (uint8_t)(mag2 < (uint64_t)db * db);
}
#endif

#if SC_MODEL_EQ1_PAPER
uint16_t sc_eq1_predict(const int32_t *gauge_cpa, uint32_t deadband_cpa)
{
    int32_t vx, vy;
#if defined(__AVR__)
    /* One copy of the clamp, not four inlined ones (~56 B each on AVR), and no array:
     * each clamped g_i added to or subtracted from vx and vy as it comes (chambers 1..4
     * = g[0..3]): the same sums as below, |v| < 2^27 at every step. */
    uint8_t i;
    vx = 0;
    vy = 0;
    for (i = 0; i < 4u; i++) {
        int32_t t = sc_clamp_gauge(gauge_cpa[i]);
        if (i == 0u || i == 3u) {
            vx -= t;
        } else {
            vx += t;
        }
        if (i < 2u) {
            vy += t;
        } else {
            vy -= t;
        }
    }
    /* no deadband_cpa > 0 test: for 0, vx^2 + vy^2 < 0 is false */
    if (inside_deadband(vx, vy, deadband_cpa)) {
        return (uint16_t)SC_NO_ANGLE;
    }
    return sc_atan2_cdeg(vy, vx);
#else
    int32_t g1 = sc_clamp_gauge(gauge_cpa[0]);
    int32_t g2 = sc_clamp_gauge(gauge_cpa[1]);
    int32_t g3 = sc_clamp_gauge(gauge_cpa[2]);
    int32_t g4 = sc_clamp_gauge(gauge_cpa[3]);
    vx = (g2 + g3) - (g1 + g4);
    vy = (g1 + g2) - (g3 + g4);
#endif
    /* P_i = -g_i: |v| <= 4 * SC_P_MAX_CPA < 2^27, no overflow */

    if (deadband_cpa > 0u && inside_deadband(vx, vy, deadband_cpa)) {
        return (uint16_t)SC_NO_ANGLE;
    }
    return sc_atan2_cdeg(vy, vx);
}
#else
/* The header's chamber vectors (int16 per chamber) */
static const int16_t sc_eq1_cx[SC_MODEL_N_CHAMBERS] SC_PROGMEM = SC_MODEL_EQ1_CX_INIT;
static const int16_t sc_eq1_cy[SC_MODEL_N_CHAMBERS] SC_PROGMEM = SC_MODEL_EQ1_CY_INIT;

/* t_i = rshift_round(clamp(g_i), SC_MODEL_EQ1_SHIFT), vx = -sum cx_i t_i,
 * vy = -sum cy_i t_i: the export proves max(sum|cx|, sum|cy|) * max|t| < 2^31, so
 * every product and partial sum fits int32. Dead-band: lim = deadband << e; lim >= 2^32
 * (deadband >> (32 - e) != 0) is inside (lim^2 >= 2^64 > vx^2 + vy^2, as |vx|, |vy| <
 * 2^31), else the exact compare of vx^2 + vy^2 < lim^2. */
uint16_t sc_eq1_predict(const int32_t *gauge_cpa, uint32_t deadband_cpa)
{
    int32_t sx = 0, sy = 0;
    uint8_t i;
    for (i = 0; i < (uint8_t)SC_MODEL_N_CHAMBERS; i++) {
        int32_t t = sc_rshift_round32(sc_clamp_gauge(gauge_cpa[i]), SC_MODEL_EQ1_SHIFT);
        sx += (int32_t)SC_READ_I16(&sc_eq1_cx[i]) * t;
        sy += (int32_t)SC_READ_I16(&sc_eq1_cy[i]) * t;
    }
    if (deadband_cpa > 0u) {
#if SC_MODEL_EQ1_DB_SHIFT > 0
        if ((deadband_cpa >> (32 - SC_MODEL_EQ1_DB_SHIFT)) != 0u) {
            return (uint16_t)SC_NO_ANGLE;
        }
#endif
        if (inside_deadband(-sx, -sy, deadband_cpa << SC_MODEL_EQ1_DB_SHIFT)) {
            return (uint16_t)SC_NO_ANGLE;
        }
    }
    return SC_BODY_OFFSET(sc_atan2_cdeg(-sy, -sx));
}
#endif /* SC_MODEL_EQ1_PAPER */

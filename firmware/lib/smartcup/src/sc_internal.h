/* Internal helpers of the smartcup core (not part of the API). */
#ifndef SC_INTERNAL_H
#define SC_INTERNAL_H

#include <stdint.h>

#include "smartcup.h"

/* The one rounding rule: floor((v + 2^(s-1)) / 2^s) for s >= 1, v for s == 0.
 * Negative values use ~((~t) >> s), which is floor(t / 2^s) without relying on the
 * implementation-defined >> of negative numbers. Callers guarantee no overflow
 * (the export proves it). SC_TEST_FLIP_ROUNDING: see smartcup.h. */
#ifdef SC_TEST_FLIP_ROUNDING
#define SC_HALF64(s) ((((int64_t)1) << ((s) - 1)) - 1)
#define SC_HALF32(s) ((((int32_t)1) << ((s) - 1)) - 1)
#else
#define SC_HALF64(s) (((int64_t)1) << ((s) - 1))
#define SC_HALF32(s) (((int32_t)1) << ((s) - 1))
#endif

static inline int64_t sc_rshift_round64(int64_t v, uint8_t s)
{
    int64_t t;
    if (s == 0) {
        return v;
    }
    t = v + SC_HALF64(s);
    return t >= 0 ? (t >> s) : ~((~t) >> s);
}

static inline int32_t sc_rshift_round32(int32_t v, uint8_t s)
{
    int32_t t;
    if (s == 0) {
        return v;
    }
    t = v + SC_HALF32(s);
    return t >= 0 ? (t >> s) : ~((~t) >> s);
}

static inline int32_t sc_clamp_gauge(int32_t g)
{
    if (g > SC_P_MAX_CPA) {
        return SC_P_MAX_CPA;
    }
    if (g < -SC_P_MAX_CPA) {
        return -SC_P_MAX_CPA;
    }
    return g;
}

#endif /* SC_INTERNAL_H */

/*
 * The cup macros of the model header (header format 2), defaulted for a format-1 header
 * (the paper's 4-chamber cup): include this file right after smartcup_model.h wherever
 * the chamber count, eq. 1's vectors, the channel map or the body offset are read
 * (docs/fixed-point.md, "Header format 2").
 *
 *   SC_MODEL_N_CHAMBERS        chambers n (3..8), == SC_MODEL_N_IN; the serial fields,
 *                              eq. 1's and the MLP's inputs are chambers 1..n in order
 *   SC_MODEL_EQ1_SHIFT         eq. 1's t_i = rshift_round(clamp(g_i), SC_MODEL_EQ1_SHIFT)
 *   SC_MODEL_EQ1_DB_SHIFT      eq. 1 compares |v| with deadband << SC_MODEL_EQ1_DB_SHIFT
 *   SC_MODEL_EQ1_CX_INIT, _CY_INIT   chamber i's int16 vector (cx_i, cy_i)
 *   SC_MODEL_CHANNEL_MAP_INIT  the sensor channel (mux port 0..7) of each chamber
 *   SC_MODEL_BODY_OFFSET_CDEG  0..35999, added (mod 36000) to every angle
 *   SC_MODEL_EQ1_PAPER         1: the paper's eq. 1 written out (format 1), 0: the vectors
 *
 * Format 1 gives n = 4, (cx, cy) = (1, -1), (-1, -1), (-1, 1), (1, 1), shifts 0, the
 * identity map and offset 0: the same eq. 1 and outputs as the paper's formula.
 */
#ifndef SC_CUP_H
#define SC_CUP_H

#include <stdint.h>

#ifndef SMARTCUP_MODEL_H
#error "include smartcup_model.h before sc_cup.h"
#endif

#if !defined(SC_MODEL_N_CHAMBERS) && defined(SC_MODEL_FORMAT_VERSION) && \
    SC_MODEL_FORMAT_VERSION == SC_FORMAT_VERSION_CHAMBERS
#error "smartcup_model.h: a format-2 header without its cup macros (SC_MODEL_N_CHAMBERS ...)"
#endif
#ifndef SC_MODEL_N_CHAMBERS
#define SC_MODEL_N_CHAMBERS 4
#define SC_MODEL_EQ1_SHIFT 0
#define SC_MODEL_EQ1_DB_SHIFT 0
#define SC_MODEL_EQ1_CX_INIT { 1, -1, -1, 1 }
#define SC_MODEL_EQ1_CY_INIT { -1, -1, 1, 1 }
#define SC_MODEL_CHANNEL_MAP_INIT { 0, 1, 2, 3 }
#define SC_MODEL_BODY_OFFSET_CDEG 0
#define SC_MODEL_EQ1_PAPER 1
#else
#define SC_MODEL_EQ1_PAPER 0
#endif

/* A search policy header (SC_MODEL_POLICY, docs/search.md "The search policy") has an MLP
 * of the policy's features; every other header an MLP of the chamber pressures. */
#if SC_MODEL_N_CHAMBERS < 3 || SC_MODEL_N_CHAMBERS > 8 || \
    (SC_MODEL_N_CHAMBERS != SC_MODEL_N_IN && !defined(SC_MODEL_POLICY))
#error "smartcup_model.h: the chamber count must be 3..8 and equal the MLP's inputs"
#endif
#if SC_MODEL_EQ1_DB_SHIFT < 0 || SC_MODEL_EQ1_DB_SHIFT > 8
#error "smartcup_model.h: eq. 1's dead-band shift must be 0..8"
#endif
#if SC_MODEL_BODY_OFFSET_CDEG < 0 || SC_MODEL_BODY_OFFSET_CDEG > 35999
#error "smartcup_model.h: the body offset must be 0..35999 cdeg"
#endif

/* The body offset: (a + SC_MODEL_BODY_OFFSET_CDEG) mod 36000 of an angle 0..35999
 * (SC_NO_ANGLE is never passed); the angle itself when the offset is 0. */
#if SC_MODEL_BODY_OFFSET_CDEG != 0
static inline uint16_t sc_body_offset(uint16_t a)
{
    uint32_t r = (uint32_t)a + (uint32_t)SC_MODEL_BODY_OFFSET_CDEG;
    return (uint16_t)(r >= 36000u ? r - 36000u : r);
}
#define SC_BODY_OFFSET(a) sc_body_offset(a)
#else
#define SC_BODY_OFFSET(a) (a)
#endif

#endif /* SC_CUP_H */

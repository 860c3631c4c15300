/*
 * Cup state of every sensor cycle and the automatic tare at boot. GENERATED from
 * codegen/protocol.toml by `python -m smartcup.codegen.render_protocol`: edit the
 * spec, not this file. Python: smartcup.cupstate (docs/cup-state.md).
 *
 * With the gauge pressures g_i (cPa) and the vacuum v_i = -g_i:
 *   UNKNOWN  a chamber is invalid this cycle, or no tare is in force;
 *   SEALED   every v_i >= seal_cpa;
 *   CONTACT  not sealed and v_1 + v_2 + v_3 + v_4 >= contact_cpa;
 *   FREE     otherwise.
 * Both angles (eq. 1 and MLP) are computed in CONTACT only.
 */
#ifndef SMARTCUP_SC_CUPSTATE_H
#define SMARTCUP_SC_CUPSTATE_H

/* State codes: bits 0..1 of the cup byte (SC_RECORD_OFF_CUP). */
#define SC_STATE_UNKNOWN 0u /* a chamber invalid, or no tare */
#define SC_STATE_FREE 1u /* free air */
#define SC_STATE_CONTACT 2u /* on a surface, not sealed: directions are given */
#define SC_STATE_SEALED 3u /* every chamber at least the seal threshold below the tare */
#define SC_STATE_MASK 0x03u
/* Flags of the cup byte; the bits not named are 0. */
#define SC_CUP_MLP_OUT_OF_ENVELOPE 0x04u /* the integer MLP left its calibrated ranges */

/* Thresholds after reset (SET_THRESHOLDS changes them, in RAM) and the automatic
 * tare: the first AUTO_TARE_SAMPLES all-valid cycles, averaged as TARE does, taken
 * when every chamber's mean is within MIN..MAX (absolute) and max - min <= SPREAD. */
#define SC_DEFAULT_CONTACT_CPA 8000u /* contact threshold after reset: summed vacuum, 80 Pa */
#define SC_DEFAULT_SEAL_CPA 1500000uL /* seal threshold after reset: every chamber's vacuum, 15 kPa */
#define SC_THRESHOLD_MIN_CPA 1u /* smallest contact or seal threshold */
#define SC_THRESHOLD_MAX_CPA 17236893uL /* = FULL_SCALE_CPA: largest contact or seal threshold */
#define SC_AUTO_TARE_SAMPLES 8u /* valid cycles averaged for the automatic tare at boot */
#define SC_AUTO_TARE_MIN_CPA 9000000uL /* automatic tare: each chamber at least 90 kPa absolute */
#define SC_AUTO_TARE_MAX_CPA 10600000uL /* automatic tare: each chamber at most 106 kPa absolute */
#define SC_AUTO_TARE_SPREAD_CPA 300000uL /* automatic tare: max - min over the chambers at most 3 kPa */

#endif /* SMARTCUP_SC_CUPSTATE_H */

/*
 * Cup state of every sensor cycle and the automatic tare at boot
 * (docs/protocol.md, "Cup state" and "Automatic tare"). Shared with Python:
 * smartcup.cupstate holds the same numbers (a test parses this file and
 * compares), so keep one `#define SC_<NAME> <integer>u` per line.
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

/* State codes: bits 0..1 of the cup-state byte (record offset 45). */
#define SC_STATE_UNKNOWN 0u
#define SC_STATE_FREE 1u
#define SC_STATE_CONTACT 2u
#define SC_STATE_SEALED 3u
#define SC_STATE_MASK 0x03u
/* Bit 2 of the cup-state byte: the integer MLP left its calibrated ranges
 * (never set yet); bits 3..7 are 0. */
#define SC_CUP_MLP_OUT_OF_ENVELOPE 0x04u

/* Thresholds after reset (SET_THRESHOLDS changes them, in RAM). */
#define SC_DEFAULT_CONTACT_CPA 8000u    /* 80 Pa summed over the chambers */
#define SC_DEFAULT_SEAL_CPA 1500000u    /* 15 kPa in every chamber */
#define SC_THRESHOLD_MIN_CPA 1u
#define SC_THRESHOLD_MAX_CPA 17236893u  /* the sensor's full scale */

/* Automatic tare: the first AUTO_TARE_SAMPLES all-valid cycles, averaged as
 * TARE does; taken when every chamber's mean is within MIN..MAX (absolute)
 * and max - min <= SPREAD, else the next window is tried. */
#define SC_AUTO_TARE_SAMPLES 8u
#define SC_AUTO_TARE_MIN_CPA 9000000u   /* 90 kPa */
#define SC_AUTO_TARE_MAX_CPA 10600000u  /* 106 kPa */
#define SC_AUTO_TARE_SPREAD_CPA 300000u /* 3 kPa */

#endif /* SMARTCUP_SC_CUPSTATE_H */

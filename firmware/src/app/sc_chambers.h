/*
 * The image's chamber count and the mux port of each chamber after reset, from the
 * model header (smartcup_model.h, on the include path) through the core's sc_cup.h:
 * SC_MODEL_N_CHAMBERS and SC_MODEL_CHANNEL_MAP_INIT (the sensor channel, a mux port
 * 0..7, of chamber 1..N) of a format-2 header; a format-1 header is the paper's cup,
 * 4 chambers on ports 0..3. SC_N_CH is the firmware's chamber count: every per-chamber
 * array of the protocol (sc_proto.h) and of the application has SC_N_CH elements, and
 * the core reads SC_N_CH gauge pressures per vector (sc_cup.h: SC_MODEL_N_IN is the same).
 */
#ifndef SMARTCUP_SC_CHAMBERS_H
#define SMARTCUP_SC_CHAMBERS_H

#include "smartcup_model.h"
#include "sc_cup.h"

#define SC_N_CH ((uint8_t)SC_MODEL_N_CHAMBERS)
/* bit i set for each chamber i: every chamber valid */
#define SC_ALL_VALID ((uint8_t)((1u << SC_MODEL_N_CHAMBERS) - 1u))

#endif /* SMARTCUP_SC_CHAMBERS_H */

/*
 * The model/core facts the protocol reports (INFO, SELFTEST, TRACE, the
 * start-up banner), read from the C core (firmware/lib/smartcup/src/smartcup.h).
 * app_core.c is the only file of the application that knows the core's info,
 * self-test and trace interfaces.
 */
#ifndef SMARTCUP_APP_CORE_H
#define SMARTCUP_APP_CORE_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    uint8_t core_version[3];
    uint8_t hash[8];
    uint8_t format_version;
    uint8_t head;
    uint8_t n_layers;
    uint8_t dims[8];
    uint16_t trace_len;
    uint8_t n_tests;
} app_core_info_t;

void app_core_info(app_core_info_t *info);
/* Fills n (test vectors) and passed; returns the first failing index or 0xFF. */
uint8_t app_core_selftest(uint16_t *n, uint16_t *passed);
/* 1 if TRACE is built in (enough RAM for the whole trace vector). */
int app_core_trace_supported(void);
/* Eq. 1 of the SC_N_CH gauge pressures g (cPa) with the dead-band: centidegrees or
 * SC_NO_ANGLE, through the C core. */
uint16_t app_core_eq1(const int32_t *g, uint32_t deadband_cpa);
/* The integer MLP of the SC_N_CH gauge pressures g; *ooe (if not NULL) gets the
 * core's out-of-envelope flags. */
uint16_t app_core_mlp(const int32_t *g, uint8_t *ooe);
/* Runs the MLP trace of the SC_N_CH gauge pressures g; returns the trace length and
 * points *vals at app_core.c's trace buffer holding it (valid until the next
 * call), or 0 if unsupported. */
uint16_t app_core_trace(const int32_t *g, const int32_t **vals);

#ifdef __cplusplus
}
#endif

#endif /* SMARTCUP_APP_CORE_H */

#ifndef SMARTCUP_MPRLS_H
#define SMARTCUP_MPRLS_H
#include <stdint.h>

#include "smartcup.h"
/*
 * Honeywell MPRLS ported pressure sensor, 0..25 psi absolute, transfer
 * function B (10 %..90 % of 2^24 counts), I2C address 0x18.
 */
#define MPRLS_ADDR 0x18u
#define MPRLS_ST_POWERED 0x40u
#define MPRLS_ST_BUSY 0x20u
#define MPRLS_ST_INTEGRITY 0x04u
#define MPRLS_ST_SATURATION 0x01u
#define MPRLS_ST_RESERVED 0x9Au /* bits the datasheet defines as 0 */
#define MPRLS_COUNTS_MIN 0x19999Aul
#define MPRLS_COUNTS_MAX 0xE66666ul
/* 25 psi = 17236892.5 cPa exactly; SC_P_MAX_CPA is it rounded half up, so the exact
 * full scale doubled is 2 * SC_P_MAX_CPA - 1. */
#define MPRLS_FULL_SCALE_2X_CPA (2ull * (uint64_t)SC_P_MAX_CPA - 1ull)
#define MPRLS_COUNTS_SPAN (MPRLS_COUNTS_MAX - MPRLS_COUNTS_MIN) /* 0xCCCCCC: 0..25 psi */

/* Writes 0xAA 0x00 0x00: start a conversion. HAL_I2C_* code. */
int mprls_start(void);
/* Reads status + 24-bit big-endian counts. HAL_I2C_* code. */
int mprls_read(uint8_t *status, uint32_t *counts);
/* Checks a non-busy reading; returns 0 if valid, else SC_ST_* bits
 * (INTEGRITY, SATURATION, NOT_POWERED, OUT_OF_RANGE). */
uint16_t mprls_check(uint8_t status, uint32_t counts);
/* counts (0x19999A..0xE66666) -> cPa, exact, round half up:
 * (x * FS2 + SPAN) / (2 * SPAN) with x = counts - 0x19999A, FS2 the doubled full
 * scale (MPRLS_FULL_SCALE_2X_CPA) and SPAN = MPRLS_COUNTS_SPAN.
 * Python mirror: smartcup.sensors.counts_to_cpa. */
uint32_t mprls_counts_to_cpa(uint32_t counts);
#endif

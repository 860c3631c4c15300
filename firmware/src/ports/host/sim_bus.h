/*
 * Simulated I2C bus of the host port: a PCA9546A 1-to-4 switch at 0x70 and
 * one Honeywell MPRLS at 0x18 behind each of its channels, at the byte level,
 * with injectable faults (docs/protocol.md, SET_FAULT). Portable C99 (no
 * POSIX): time comes from hal_millis(). Used by the host port (hal_host.c)
 * and by the C unit tests.
 */
#ifndef SMARTCUP_SIM_BUS_H
#define SMARTCUP_SIM_BUS_H

#include <stddef.h>
#include <stdint.h>

#define SIM_DEFAULT_P_CPA 10132500u /* one standard atmosphere */
#define SIM_DEFAULT_CONV_MS 5u

typedef struct {
    uint32_t writes, reads;   /* transactions seen (any address) */
    uint32_t conversions;     /* MPRLS conversions started */
    uint8_t mux_ctrl;         /* current control register */
} sim_bus_stats_t;

void sim_bus_reset(void);
/* Conversion (busy) time in ms of every MPRLS. */
void sim_bus_set_conv_ms(uint32_t ms);
/* 0 ok, -2 bad chamber. */
int sim_bus_set_pressure(uint8_t chamber, uint32_t p_cpa);
/* 0 ok, -2 bad target/fault (SC_FAULT_* of sc_proto.h). */
int sim_bus_set_fault(uint8_t target, uint8_t fault);
/* Datasheet transfer function: 0x19999A + p * 0xCCCCCC / 25 psi, rounded
 * half up, clamped to 0xFFFFFF. Python: smartcup.hil.sensors.cpa_to_counts. */
uint32_t sim_counts_from_cpa(uint32_t p_cpa);
const sim_bus_stats_t *sim_bus_stats(void);

int sim_bus_write(uint8_t addr7, const uint8_t *data, size_t len);
int sim_bus_read(uint8_t addr7, uint8_t *data, size_t len);

#endif

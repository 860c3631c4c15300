/*
 * Simulated I2C bus of the host port: the shared chip model (src/sim/sim_chips.h:
 * PCA9546A at 0x70, one MPRLS at 0x18 behind each channel, SET_FAULT's faults)
 * on the host port's clock, hal_millis() in ms, with a settable conversion
 * time. Portable C99 (no POSIX). Used by the host port (hal_host.c), the C
 * unit tests and the fuzz targets.
 */
#ifndef SMARTCUP_SIM_BUS_H
#define SMARTCUP_SIM_BUS_H

#include <stddef.h>
#include <stdint.h>

#include "sim/sim_chips.h"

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
 * half up, clamped to 0xFFFFFF. Python: smartcup.sensors.cpa_to_counts. */
uint32_t sim_counts_from_cpa(uint32_t p_cpa);
/* The switch (4: PCA9546A, 8: PCA9548A) and each chamber's port: 0, or -2. */
int sim_bus_set_mux(uint8_t ports, const uint8_t *port); /* one port per chamber */
const sim_bus_stats_t *sim_bus_stats(void);

int sim_bus_write(uint8_t addr7, const uint8_t *data, size_t len);
int sim_bus_read(uint8_t addr7, uint8_t *data, size_t len);

#endif

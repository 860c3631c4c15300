/*
 * The host port's simulated bus: one sim_chips_t (src/sim/sim_chips.c) on
 * hal_millis(), and the transaction counts the C unit tests check.
 */
#include "sim_bus.h"

#include "hal.h"
#include "sc_chambers.h"

typedef char sim_i2c_codes_match_hal[(SIM_I2C_OK == HAL_I2C_OK &&
                                      SIM_I2C_NACK_ADDR == HAL_I2C_NACK_ADDR &&
                                      SIM_I2C_BUS_ERROR == HAL_I2C_BUS_ERROR) ? 1 : -1];

static sim_chips_t chips;
static sim_bus_stats_t stats;

void sim_bus_reset(void)
{
    static const uint8_t map[SC_N_CH] = SC_MODEL_CHANNEL_MAP_INIT;
    /* the image's cup: its chambers on the ports the firmware selects after reset */
    (void)sim_chips_init_n(&chips, SIM_DEFAULT_CONV_MS, SC_N_CH, map);
    stats.writes = stats.reads = stats.conversions = 0;
    stats.mux_ctrl = 0;
}

void sim_bus_set_conv_ms(uint32_t ms)
{
    chips.conv_ticks = ms;
}

uint32_t sim_counts_from_cpa(uint32_t p_cpa)
{
    return sim_chips_counts(p_cpa);
}

int sim_bus_set_pressure(uint8_t chamber, uint32_t p_cpa)
{
    return sim_chips_set_pressure(&chips, chamber, p_cpa);
}

int sim_bus_set_fault(uint8_t target, uint8_t fault)
{
    return sim_chips_set_fault(&chips, target, fault);
}

int sim_bus_set_mux(uint8_t ports, const uint8_t *port)
{
    return sim_chips_set_mux(&chips, ports, port);
}

const sim_bus_stats_t *sim_bus_stats(void)
{
    stats.mux_ctrl = chips.mux_ctrl;
    stats.conversions = chips.n_conv_started;
    return &stats;
}

int sim_bus_write(uint8_t addr7, const uint8_t *data, size_t len)
{
    stats.writes++;
    return sim_chips_write(&chips, addr7, data, len, hal_millis());
}

int sim_bus_read(uint8_t addr7, uint8_t *data, size_t len)
{
    stats.reads++;
    return sim_chips_read(&chips, addr7, data, len, hal_millis());
}

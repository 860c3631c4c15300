/* The HAL functions of every build whose chips are the simulated ones on sim_bus: the
 * host port, the fuzzers and the C unit tests (each adds its own UART, clock, LED, idle,
 * board name and stack figure). */
#include <stddef.h>
#include <stdint.h>

#include "hal.h"
#include "sim_bus.h"

int hal_i2c_write(uint8_t addr7, const uint8_t *data, size_t len)
{
    return sim_bus_write(addr7, data, len);
}

int hal_i2c_read(uint8_t addr7, uint8_t *data, size_t len)
{
    return sim_bus_read(addr7, data, len);
}

uint8_t hal_board_id(void)
{
    return SC_BOARD_HOST;
}

int hal_sim_set_pressure(uint8_t chamber, uint32_t p_cpa)
{
    return sim_bus_set_pressure(chamber, p_cpa);
}

int hal_sim_set_fault(uint8_t target, uint8_t fault)
{
    return sim_bus_set_fault(target, fault);
}

/*
 * The emu-arm board's I2C bus: hal_i2c_write()/hal_i2c_read() answered by the
 * shared model of the I2C switch and one MPRLS per chamber (src/sim/sim_chips.h:
 * the image's SC_N_CH chambers on the ports of its channel map) on the
 * board's microsecond clock (5 ms conversions), so the real drivers in
 * src/app/ run unchanged. Host control: hal_sim_set_pressure(),
 * hal_sim_set_fault() (the protocol's SET_SIM_PRESSURE and SET_FAULT).
 */
#include <stddef.h>
#include <stdint.h>

#include "emu_arm.h"
#include "hal.h"
#include "sc_chambers.h"
#include "sim/sim_chips.h"

/* Conversion time modelled after the datasheet's 5 ms maximum. */
#define SIM_MPRLS_CONVERSION_US 5000u

typedef char sim_i2c_codes_match_hal[(SIM_I2C_OK == HAL_I2C_OK &&
                                      SIM_I2C_NACK_ADDR == HAL_I2C_NACK_ADDR &&
                                      SIM_I2C_BUS_ERROR == HAL_I2C_BUS_ERROR) ? 1 : -1];

static sim_chips_t chips;
static uint8_t chips_up;

/* The chips power up with the first use (.bss is zero: no constructor). */
static sim_chips_t *bus(void)
{
    if (!chips_up) {
        static const uint8_t map[SC_N_CH] = SC_MODEL_CHANNEL_MAP_INIT;
        (void)sim_chips_init_n(&chips, SIM_MPRLS_CONVERSION_US, SC_N_CH, map);
        chips_up = 1u;
    }
    return &chips;
}

int hal_i2c_write(uint8_t addr7, const uint8_t *data, size_t len)
{
    emu_arm_activity();
    return sim_chips_write(bus(), addr7, data, len, emu_arm_micros());
}

int hal_i2c_read(uint8_t addr7, uint8_t *data, size_t len)
{
    emu_arm_activity();
    return sim_chips_read(bus(), addr7, data, len, emu_arm_micros());
}

int hal_sim_set_pressure(uint8_t chamber, uint32_t p_cpa)
{
    return sim_chips_set_pressure(bus(), chamber, p_cpa);
}

int hal_sim_set_fault(uint8_t target, uint8_t fault)
{
    return sim_chips_set_fault(bus(), target, fault);
}

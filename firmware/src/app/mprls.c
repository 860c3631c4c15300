#include "mprls.h"

#include "hal.h"
#include "sc_status.h"

int mprls_start(void)
{
    static const uint8_t cmd[3] = {0xAAu, 0x00u, 0x00u};
    return hal_i2c_write(MPRLS_ADDR, cmd, 3);
}

int mprls_read(uint8_t *status, uint32_t *counts)
{
    uint8_t b[4];
    int r = hal_i2c_read(MPRLS_ADDR, b, 4);
    if (r != HAL_I2C_OK) {
        return r;
    }
    *status = b[0];
    *counts = ((uint32_t)b[1] << 16) | ((uint32_t)b[2] << 8) | (uint32_t)b[3];
    return HAL_I2C_OK;
}

uint16_t mprls_check(uint8_t status, uint32_t counts)
{
    uint16_t bits = 0;
    if (!(status & MPRLS_ST_POWERED)) {
        bits |= SC_ST_NOT_POWERED;
    }
    if (status & (MPRLS_ST_INTEGRITY | MPRLS_ST_RESERVED)) {
        bits |= SC_ST_INTEGRITY;
    }
    if (status & MPRLS_ST_SATURATION) {
        bits |= SC_ST_SATURATION;
    }
    if (counts < MPRLS_COUNTS_MIN || counts > MPRLS_COUNTS_MAX) {
        bits |= SC_ST_OUT_OF_RANGE;
    }
    return bits;
}

uint32_t mprls_counts_to_cpa(uint32_t counts)
{
    /* 25 psi over MPRLS_COUNTS_SPAN counts, both doubled to stay integral;
     * 64-bit: x * MPRLS_FULL_SCALE_2X_CPA < 2^24 * 2^26 = 2^50. */
    uint64_t x;
    if (counts <= MPRLS_COUNTS_MIN) {
        return 0;
    }
    if (counts > MPRLS_COUNTS_MAX) {
        counts = MPRLS_COUNTS_MAX;
    }
    x = (uint64_t)(counts - MPRLS_COUNTS_MIN);
    return (uint32_t)((x * MPRLS_FULL_SCALE_2X_CPA + MPRLS_COUNTS_SPAN) /
                      (2ull * MPRLS_COUNTS_SPAN));
}

#include "pca9546a.h"

#include "hal.h"

int pca9546a_select(uint8_t port)
{
    uint8_t b = (uint8_t)(1u << (port & 7u));
    return hal_i2c_write(PCA9546A_ADDR, &b, 1);
}

int pca9546a_disable(void)
{
    uint8_t b = 0;
    return hal_i2c_write(PCA9546A_ADDR, &b, 1);
}

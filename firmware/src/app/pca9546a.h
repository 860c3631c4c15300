#ifndef SMARTCUP_PCA9546A_H
#define SMARTCUP_PCA9546A_H
#include <stdint.h>

#include "sc_proto.h"
/* TI/NXP PCA9546A (4 ports) and PCA9548A (8 ports) I2C switches at 0x70: the
 * same control register, bit p connects downstream port p. */
#define PCA9546A_ADDR SC_MUX_ADDR
/* Connects only port p (0..7): writes 1 << p. Returns a HAL_I2C_* code. */
int pca9546a_select(uint8_t port);
/* Disconnects every port (writes 0). */
int pca9546a_disable(void);
#endif

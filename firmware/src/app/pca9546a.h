#ifndef SMARTCUP_PCA9546A_H
#define SMARTCUP_PCA9546A_H
#include <stdint.h>
/* TI/NXP PCA9546A 1-to-4 I2C switch. Control register: bit i connects
 * downstream channel i. */
#define PCA9546A_ADDR 0x70u
/* Connects only channel ch (0..3): writes 1 << ch. Returns a HAL_I2C_* code. */
int pca9546a_select(uint8_t ch);
/* Disconnects every channel (writes 0). */
int pca9546a_disable(void);
#endif

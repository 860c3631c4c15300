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
/* 1 if `ports` is a known switch (SC_MUX_PORTS_PCA9546A or _PCA9548A) and port[0..n-1]
 * are distinct ports below it (n <= 8), else 0: the one rule of SET_MUX, for the
 * firmware and the simulated chips. */
static inline int pca9546a_map_valid(uint8_t ports, const uint8_t *port, uint8_t n)
{
    uint8_t i, seen = 0;
    if (ports != SC_MUX_PORTS_PCA9546A && ports != SC_MUX_PORTS_PCA9548A) {
        return 0;
    }
    for (i = 0; i < n; i++) {
        if (port[i] >= ports || (seen & (1u << port[i]))) {
            return 0;
        }
        seen = (uint8_t)(seen | (1u << port[i]));
    }
    return 1;
}
#endif

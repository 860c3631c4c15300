/* Arduino port internals shared by the sketch (main.cpp) and the HAL. */
#ifndef SMARTCUP_HAL_ARDUINO_H
#define SMARTCUP_HAL_ARDUINO_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Serial at 115200, Wire at 400 kHz (with a bus timeout), LED pin, and on
 * AVR the emu-avr probe. Call once from setup() before app_init(). */
void hal_arduino_begin(void);

#ifdef __cplusplus
}
#endif

#endif

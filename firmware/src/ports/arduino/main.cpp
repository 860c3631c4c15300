/*
 * Arduino sketch of the smartcup firmware: the same file for the Feather
 * ESP32-S3 cup board, the Uno and emu-avr. All behaviour lives in the portable
 * application core (src/app/); this only starts the port and runs the loop.
 */
#include <Arduino.h>

#include "hal_arduino.h"

extern "C" {
#include "app.h" /* src/app/ is on the include path (avr.mk, platformio.ini) */
}

#if defined(ARDUINO_ARCH_AVR)
/* Cycle marker 0 around each app_poll() for the simavr runner (GPIOR2 is
 * otherwise unused; on a real Uno the two writes cost 2 cycles). */
#define POLL_MARK_BEGIN() (GPIOR2 = 0x80)
#define POLL_MARK_END() (GPIOR2 = 0x00)
#else
#define POLL_MARK_BEGIN() ((void)0)
#define POLL_MARK_END() ((void)0)
#endif

void setup()
{
    hal_arduino_begin();
    app_init();
}

void loop()
{
    POLL_MARK_BEGIN();
    app_poll();
    POLL_MARK_END();
}

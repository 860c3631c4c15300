/*
 * Arduino-framework port of src/hal.h: one source for the cup board
 * (Adafruit Feather ESP32-S3, [env:feather_esp32s3]), the ATmega328P Uno
 * ([env:uno]) and the emulated Uno of the simavr runner (emu-avr, the same
 * binary as the Uno build: the board is told apart at run time).
 *
 * UART: HardwareSerial `Serial` at 115200 8N1. I2C: `Wire` at 400 kHz with a
 * bus timeout so a stuck bus never blocks the loop for more than a few ms.
 */
#include <Arduino.h>
#include <Wire.h>

#include "hal_arduino.h"

extern "C" {
#include "../../hal.h"
}

#if defined(ARDUINO_ARCH_AVR)
#include <avr/io.h>
#include <avr/interrupt.h>
#include <avr/sleep.h>
#elif defined(ARDUINO_ARCH_ESP32)
#include <freertos/FreeRTOS.h>
#include <freertos/task.h>
#else
#error "smartcup Arduino port: unsupported architecture (AVR or ESP32 expected)"
#endif

#define HAL_I2C_HZ 400000UL
#define HAL_BAUD 115200UL
/* Longest time a single I2C transfer may take before the bus is reset. */
#define HAL_I2C_TIMEOUT_US 3000UL
/* Wire's transfer buffer: BUFFER_LENGTH on AVR, I2C_BUFFER_LENGTH on ESP32. */
#if defined(BUFFER_LENGTH)
#define HAL_WIRE_BUFFER BUFFER_LENGTH
#elif defined(I2C_BUFFER_LENGTH)
#define HAL_WIRE_BUFFER I2C_BUFFER_LENGTH
#else
#define HAL_WIRE_BUFFER 32
#endif

/* ---- emu-avr side channel ----------------------------------------------------
 * The simavr runner (firmware/tools/simavr_runner) intercepts the ATmega328P
 * general purpose I/O registers, which neither the Arduino core nor this
 * firmware use otherwise: bytes written to GPIOR1 shift into a data register,
 * a command written to GPIOR0 runs and leaves its result in GPIOR0. On a real
 * chip GPIOR0 just holds the value written, so the probe below tells the Uno
 * from emu-avr. */
#if defined(ARDUINO_ARCH_AVR)
#define SIM_CMD_PROBE 0x01
#define SIM_CMD_PRESSURE 0x10
#define SIM_CMD_FAULT 0x20
#define SIM_PROBE_REPLY 0xA5
#define SIM_OK 0x00

static uint8_t g_emulated;

static uint8_t sim_command(uint8_t cmd, uint32_t data)
{
    GPIOR1 = (uint8_t)(data >> 24);
    GPIOR1 = (uint8_t)(data >> 16);
    GPIOR1 = (uint8_t)(data >> 8);
    GPIOR1 = (uint8_t)data;
    GPIOR0 = cmd;
    return GPIOR0;
}

/* Stack painting: fill the RAM between the end of .bss/.noinit (_end) and the
 * stack pointer with a pattern before any C code runs; hal_stack_unused()
 * counts the bytes still holding it. Runs in .init3 (after the stack pointer
 * is set, before .data/.bss are initialised), so it must not use the stack. */
extern uint8_t _end;
#define STACK_PAINT 0xC5

extern "C" void smartcup_paint_stack(void) __attribute__((naked, used, section(".init3")));
extern "C" void smartcup_paint_stack(void)
{
    uint8_t *p = &_end;
    uint8_t *sp = (uint8_t *)SP;
    while (p < sp)
        *p++ = STACK_PAINT;
}
#endif

void hal_arduino_begin(void)
{
    Serial.begin(HAL_BAUD);
    Wire.begin();
    Wire.setClock(HAL_I2C_HZ);
#if defined(ARDUINO_ARCH_AVR)
    Wire.setWireTimeout(HAL_I2C_TIMEOUT_US, true);
    g_emulated = sim_command(SIM_CMD_PROBE, 0) == SIM_PROBE_REPLY;
#elif defined(ARDUINO_ARCH_ESP32)
    Wire.setTimeOut((uint16_t)((HAL_I2C_TIMEOUT_US + 999UL) / 1000UL));
#endif
    pinMode(LED_BUILTIN, OUTPUT);
    digitalWrite(LED_BUILTIN, LOW);
}

/* ---- UART ------------------------------------------------------------------- */
extern "C" int hal_uart_read(uint8_t *byte)
{
    int c = Serial.read();
    if (c < 0)
        return 0;
    *byte = (uint8_t)c;
    return 1;
}

extern "C" void hal_uart_write(const uint8_t *data, size_t len)
{
    Serial.write(data, len);
}

/* ---- I2C ---------------------------------------------------------------------- */
static int i2c_timed_out(void)
{
#if defined(ARDUINO_ARCH_AVR)
    if (Wire.getWireTimeoutFlag()) {
        Wire.clearWireTimeoutFlag();
        return 1;
    }
#endif
    return 0;
}

extern "C" int hal_i2c_write(uint8_t addr7, const uint8_t *data, size_t len)
{
    uint8_t r;
    if (len > HAL_WIRE_BUFFER)
        return HAL_I2C_BUS_ERROR;
    Wire.beginTransmission(addr7);
    if (len > 0 && Wire.write(data, len) != len) {
        Wire.endTransmission(true);
        return HAL_I2C_BUS_ERROR;
    }
    /* endTransmission: 0 ok, 1 too long, 2 address NACK, 3 data NACK,
     * 4 other error, 5 timeout */
    r = Wire.endTransmission(true);
    i2c_timed_out();
    switch (r) {
    case 0: return HAL_I2C_OK;
    case 2: return HAL_I2C_NACK_ADDR;
    case 3: return HAL_I2C_NACK_DATA;
    default: return HAL_I2C_BUS_ERROR;
    }
}

extern "C" int hal_i2c_read(uint8_t addr7, uint8_t *data, size_t len)
{
    size_t n, i;
    if (len == 0 || len > HAL_WIRE_BUFFER)
        return HAL_I2C_BUS_ERROR;
    n = Wire.requestFrom(addr7, (uint8_t)len, (uint8_t)1);
    if (i2c_timed_out()) {
        while (Wire.available())
            (void)Wire.read();
        return HAL_I2C_BUS_ERROR;
    }
    if (n != len) {
        while (Wire.available())
            (void)Wire.read();
        /* the AVR and ESP32 cores both return 0 when the address was NACKed */
        return n == 0 ? HAL_I2C_NACK_ADDR : HAL_I2C_BUS_ERROR;
    }
    for (i = 0; i < len; i++) {
        int c = Wire.read();
        if (c < 0)
            return HAL_I2C_BUS_ERROR;
        data[i] = (uint8_t)c;
    }
    return HAL_I2C_OK;
}

/* ---- time, LED, idle ------------------------------------------------------------ */
extern "C" uint32_t hal_millis(void)
{
    return (uint32_t)millis();
}

extern "C" void hal_led(int on)
{
    digitalWrite(LED_BUILTIN, on ? HIGH : LOW);
}

extern "C" void hal_idle(void)
{
#if defined(ARDUINO_ARCH_AVR)
    /* Idle sleep until the next interrupt: UART RX, TWI, or the 1.024 ms
     * timer 0 tick behind millis(), so this returns within about 1 ms. The
     * check and the sleep are atomic (the instruction after SEI runs before
     * any interrupt), so a byte that arrived meanwhile is never slept on. */
    set_sleep_mode(SLEEP_MODE_IDLE);
    cli();
    if (Serial.available() == 0) {
        sleep_enable();
        sei();
        sleep_cpu();
        sleep_disable();
    }
    sei();
#else
    yield();
#endif
}

/* ---- board identity ----------------------------------------------------------- */
extern "C" uint8_t hal_board_id(void)
{
#if defined(ARDUINO_ARCH_AVR)
    return g_emulated ? SC_BOARD_EMU_AVR : SC_BOARD_UNO;
#else
    return SC_BOARD_FEATHER_ESP32S3;
#endif
}

extern "C" const char *hal_board_name(void)
{
#if defined(ARDUINO_ARCH_AVR)
    return g_emulated ? "emu-avr" : "uno";
#else
    return "feather_esp32s3";
#endif
}

/* ---- emulated sensor chips --------------------------------------------------------- */
extern "C" int hal_sim_set_pressure(uint8_t chamber, uint32_t p_cpa)
{
#if defined(ARDUINO_ARCH_AVR)
    /* the side channel carries the chamber in 4 bits; the runner's chips refuse
     * chambers beyond the image's cup */
    if (!g_emulated || chamber > 0x0Fu)
        return -1;
    return sim_command((uint8_t)(SIM_CMD_PRESSURE | chamber), p_cpa) == SIM_OK ? 0 : -1;
#else
    (void)chamber;
    (void)p_cpa;
    return -1;
#endif
}

extern "C" int hal_sim_set_fault(uint8_t target, uint8_t fault)
{
#if defined(ARDUINO_ARCH_AVR)
    /* The runner numbers targets and faults as SET_FAULT (docs/protocol.md)
     * and refuses combinations its chips do not have. */
    if (!g_emulated)
        return -1;
    return sim_command(SIM_CMD_FAULT, (uint32_t)target << 8 | fault) == SIM_OK ? 0 : -2;
#else
    (void)target;
    (void)fault;
    return -1;
#endif
}

/* ---- diagnostics -------------------------------------------------------------- */
extern "C" uint32_t hal_stack_unused(void)
{
#if defined(ARDUINO_ARCH_AVR)
    const uint8_t *p = &_end;
    const uint8_t *sp = (const uint8_t *)SP;
    uint32_t n = 0;
    while (p < sp && *p == STACK_PAINT) {
        p++;
        n++;
    }
    return n;
#else
    /* ESP-IDF's FreeRTOS counts the loop task's stack in bytes */
    return (uint32_t)uxTaskGetStackHighWaterMark(NULL);
#endif
}

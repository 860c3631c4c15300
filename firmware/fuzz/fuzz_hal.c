/*
 * hal.h for the fuzz targets: the host port's simulated I2C bus
 * (src/ports/host/sim_bus.c) with a virtual clock and an in-memory UART, so
 * that every run is deterministic and its output can be checked.
 */
#include <stdlib.h>
#include <string.h>

#include "fuzz_common.h"
#include "hal.h"
#include "sim_bus.h"

uint32_t fz_now;
uint8_t fz_out[FZ_OUT_CAP];
size_t fz_out_len;
const uint8_t *fz_in;
size_t fz_in_len, fz_in_pos;

int hal_uart_read(uint8_t *byte)
{
    if (fz_in == NULL || fz_in_pos >= fz_in_len) {
        return 0;
    }
    *byte = fz_in[fz_in_pos++];
    return 1;
}

void hal_uart_write(const uint8_t *data, size_t len)
{
    if (len > FZ_OUT_CAP - fz_out_len) {
        fz_fail("harness output buffer full (checks not run often enough)");
    }
    memcpy(&fz_out[fz_out_len], data, len);
    fz_out_len += len;
}

uint32_t hal_millis(void)
{
    return fz_now;
}

void hal_led(int on)
{
    (void)on;
}

void hal_idle(void)
{
}

const char *hal_board_name(void)
{
    return "host-fuzz";
}

uint32_t hal_stack_unused(void)
{
    return 0xFFFFFFFFu;
}

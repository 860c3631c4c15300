/*
 * CRC-16/CCITT-FALSE, written by hand, bitwise (no 512-byte table: the AVR
 * build keeps flash and RAM small). It must stay bit-exact with Python's
 * binascii.crc_hqx(data, 0xFFFF): tests/hil/test_protocol_codec.py and the
 * C unit tests compare both on random data.
 */
#include "crc16.h"

uint16_t sc_crc16_byte(uint16_t crc, uint8_t b)
{
    uint8_t k;
    crc = (uint16_t)(crc ^ ((uint16_t)b << 8));
    for (k = 0; k < 8u; k++) {
        if (crc & 0x8000u) {
            crc = (uint16_t)((uint16_t)(crc << 1) ^ 0x1021u);
        } else {
            crc = (uint16_t)(crc << 1);
        }
    }
    return crc;
}

uint16_t sc_crc16_update(uint16_t crc, const uint8_t *data, size_t len)
{
    size_t i;
    for (i = 0; i < len; i++) {
        crc = sc_crc16_byte(crc, data[i]);
    }
    return crc;
}

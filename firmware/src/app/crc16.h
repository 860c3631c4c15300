#ifndef SMARTCUP_CRC16_H
#define SMARTCUP_CRC16_H
#include <stddef.h>
#include <stdint.h>
/* CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, xorout 0.
 * sc_crc16_update(0xFFFF, data, len) == Python binascii.crc_hqx(data, 0xFFFF);
 * check value over "123456789" is 0x29B1. */
#define SC_CRC16_INIT 0xFFFFu
uint16_t sc_crc16_update(uint16_t crc, const uint8_t *data, size_t len);
uint16_t sc_crc16_byte(uint16_t crc, uint8_t b);
#endif

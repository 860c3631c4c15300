/*
 * Little-endian field access for protocol payloads (docs/protocol.md: every
 * multi-byte field is little-endian, no padding). Header-only, no state.
 */
#ifndef SMARTCUP_SC_BYTES_H
#define SMARTCUP_SC_BYTES_H

#include <stdint.h>

static inline void sc_put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}
static inline void sc_put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}
static inline uint16_t sc_get_u16(const uint8_t *p)
{
    return (uint16_t)((uint16_t)p[0] | ((uint16_t)p[1] << 8));
}
static inline uint32_t sc_get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}
/* Two's complement without implementation-defined conversion. */
static inline int32_t sc_get_i32(const uint8_t *p)
{
    uint32_t u = sc_get_u32(p);
    if (u & 0x80000000u) {
        return -(int32_t)(~u) - 1;
    }
    return (int32_t)u;
}
static inline void sc_put_i32(uint8_t *p, int32_t v)
{
    sc_put_u32(p, (uint32_t)v);
}

#endif /* SMARTCUP_SC_BYTES_H */

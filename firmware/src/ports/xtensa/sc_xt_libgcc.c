/*
 * The integer helpers of libgcc that the Xtensa images need: 64-bit multiply and 32-bit
 * divide/modulo. Debian's LX106 libgcc.a lacks __muldi3, __udivsi3, __umodsi3 and __divsi3
 * (on the ESP8266 they live in ROM); the windowed (LLVM) image links no libgcc at all and
 * takes every one, __modsi3 included, from here.
 *
 * Written with 32-bit operations only (MUL16/MULL, shifts, adds, compares), so no
 * compiler turns them back into calls of themselves. Semantics are C's: quotients
 * truncate toward zero, the remainder has the dividend's sign. Division by zero and
 * __divsi3(INT32_MIN, -1) are undefined in C; here they return the values the loops give
 * (quotient 0xFFFFFFFF and remainder a for an unsigned divide by 0; INT32_MIN, 0 for the
 * overflow), never trap. Tested under QEMU against Python (HELPERS request of main.c).
 */
#include <stdint.h>

unsigned long long __muldi3(unsigned long long a, unsigned long long b);
unsigned int __udivsi3(unsigned int a, unsigned int b);
unsigned int __umodsi3(unsigned int a, unsigned int b);
int __divsi3(int a, int b);
int __modsi3(int a, int b);

/* the full 64-bit product of two uint32, from four 16 x 16 -> 32 products */
static void mul32x32(uint32_t x, uint32_t y, uint32_t *hi, uint32_t *lo)
{
    uint32_t x0 = x & 0xFFFFu, x1 = x >> 16, y0 = y & 0xFFFFu, y1 = y >> 16;
    uint32_t p00 = x0 * y0, p01 = x0 * y1, p10 = x1 * y0, p11 = x1 * y1;
    /* at most 3 * 0xFFFF: no carry lost */
    uint32_t mid = (p00 >> 16) + (p01 & 0xFFFFu) + (p10 & 0xFFFFu);
    *lo = (mid << 16) | (p00 & 0xFFFFu);
    *hi = p11 + (p01 >> 16) + (p10 >> 16) + (mid >> 16);
}

/* a * b mod 2^64 (signed and unsigned alike in two's complement) */
unsigned long long __muldi3(unsigned long long a, unsigned long long b)
{
    uint32_t alo = (uint32_t)(a & 0xFFFFFFFFu), ahi = (uint32_t)(a >> 32);
    uint32_t blo = (uint32_t)(b & 0xFFFFFFFFu), bhi = (uint32_t)(b >> 32);
    uint32_t hi, lo;
    mul32x32(alo, blo, &hi, &lo);
    hi += alo * bhi + ahi * blo; /* the cross terms' low words; the rest is past bit 63 */
    return ((unsigned long long)hi << 32) | lo;
}

/* restoring binary long division: *q = a / b, *r = a % b (b == 0: q = 0xFFFFFFFF, r = a) */
static void udivmod(uint32_t a, uint32_t b, uint32_t *q, uint32_t *r)
{
    uint32_t quot = 0, rem = 0;
    int i;
    for (i = 31; i >= 0; i--) {
        /* rem < b <= 2^32 - 1 before the shift, so rem's top bit is carried separately */
        uint32_t top = rem >> 31;
        rem = (rem << 1) | ((a >> i) & 1u);
        if (top != 0u || rem >= b) {
            rem -= b;
            quot |= 1u << i;
        }
    }
    *q = quot;
    *r = rem;
}

unsigned int __udivsi3(unsigned int a, unsigned int b)
{
    uint32_t q, r;
    udivmod(a, b, &q, &r);
    return q;
}

unsigned int __umodsi3(unsigned int a, unsigned int b)
{
    uint32_t q, r;
    udivmod(a, b, &q, &r);
    return r;
}

/* |v| as uint32 (INT32_MIN -> 2^31) without signed overflow */
static uint32_t magnitude(int32_t v)
{
    return v < 0 ? 0u - (uint32_t)v : (uint32_t)v;
}

/* uint32 two's-complement bits back to int32 without an implementation-defined conversion */
static int32_t from_bits(uint32_t u)
{
    if (u <= 0x7FFFFFFFu) {
        return (int32_t)u;
    }
    return (int32_t)(u - 0x80000000u) - 0x7FFFFFFF - 1;
}

int __divsi3(int a, int b)
{
    uint32_t q, r;
    udivmod(magnitude(a), magnitude(b), &q, &r);
    return from_bits((a < 0) != (b < 0) ? 0u - q : q);
}

int __modsi3(int a, int b)
{
    uint32_t q, r;
    udivmod(magnitude(a), magnitude(b), &q, &r);
    return from_bits(a < 0 ? 0u - r : r);
}

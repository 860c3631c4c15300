/* COBS and CRC-16 against known vectors and random round trips. */
#include <string.h>

#include "cobs.h"
#include "crc16.h"
#include "test_hal.h"

static void known(const uint8_t *in, size_t n, const uint8_t *exp, size_t en)
{
    uint8_t out[600];
    size_t k = sc_cobs_encode(in, n, out, sizeof out);
    CHECK_EQ(k, en);
    CHECK(k == en && memcmp(out, exp, en) == 0);
}

void test_cobs_crc(void)
{
    static const uint8_t digits[] = "123456789";
    uint8_t a[600], e[700];
    size_t n, trial;

    CHECK_EQ(sc_crc16_update(SC_CRC16_INIT, digits, 9), 0x29B1);
    CHECK_EQ(sc_crc16_update(SC_CRC16_INIT, digits, 0), 0xFFFF);
    {
        /* The PING example of docs/protocol.md: 00 01 01 -> crc 0xef8c */
        static const uint8_t ping[] = {0x00, 0x01, 0x01};
        CHECK_EQ(sc_crc16_update(SC_CRC16_INIT, ping, 3), 0xEF8C);
    }

    {
        static const uint8_t i0[] = {0x00}, e0[] = {0x01, 0x01};
        static const uint8_t i1[] = {0x11, 0x22, 0x00, 0x33}, e1[] = {0x03, 0x11, 0x22, 0x02, 0x33};
        static const uint8_t i2[] = {0x00, 0x00}, e2[] = {0x01, 0x01, 0x01};
        static const uint8_t e3[] = {0x01};
        known(i0, 1, e0, 2);
        known(i1, 4, e1, 5);
        known(i2, 2, e2, 3);
        known(i0, 0, e3, 1);
    }
    /* 254 non-zero bytes: FF + 254 bytes + 01 (original COBS) */
    memset(a, 0x42, 254);
    n = sc_cobs_encode(a, 254, e, sizeof e);
    CHECK_EQ(n, 256);
    CHECK_EQ(e[0], 0xFF);
    CHECK_EQ(e[255], 0x01);
    CHECK_EQ(sc_cobs_decode_inplace(e, n), 254);

    /* too small output buffer */
    CHECK_EQ(sc_cobs_encode(a, 254, e, 100), 0);

    /* malformed */
    {
        uint8_t b1[] = {0x00}, b2[] = {0x05, 0x01, 0x02}, b3[] = {0x03, 0x01, 0x00};
        CHECK_EQ(sc_cobs_decode_inplace(b1, 1), -1);
        CHECK_EQ(sc_cobs_decode_inplace(b2, 3), -1);
        CHECK_EQ(sc_cobs_decode_inplace(b3, 3), -1);
    }

    /* random round trips, zero-heavy and zero-free */
    t_srand(7u);
    for (trial = 0; trial < 3000; trial++) {
        size_t len = t_rand() % 600u, i, k;
        uint32_t mode = t_rand() % 3u;
        long d;
        for (i = 0; i < len; i++) {
            uint8_t v = (uint8_t)t_rand();
            if (mode == 0u && (t_rand() & 3u) == 0u) {
                v = 0;
            }
            if (mode == 1u && v == 0u) {
                v = 1;
            }
            a[i] = v;
        }
        k = sc_cobs_encode(a, len, e, sizeof e);
        CHECK(k > 0u && k <= SC_COBS_MAX_ENCODED(len));
        for (i = 0; i < k; i++) {
            if (e[i] == 0u) {
                break;
            }
        }
        CHECK_EQ(i, k);
        d = sc_cobs_decode_inplace(e, k);
        CHECK_EQ(d, (long)len);
        CHECK(d == (long)len && memcmp(a, e, len) == 0);
    }
}

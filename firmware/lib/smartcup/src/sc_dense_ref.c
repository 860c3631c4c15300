/* The plain reference kernels (docs/fixed-point.md, MLP steps 2-3). Optimised
 * kernels are tested for equality against these. */
#include "sc_internal.h"
#include "smartcup.h"

void sc_dense_ref(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                  uint16_t n_out, int32_t *acc)
{
    uint16_t j, i;
    for (j = 0; j < n_out; j++) {
        /* the export proves |b| + sum |w| * |in| < 2^31 for every partial sum */
        int32_t sum = SC_READ_I32(&b[j]);
        const int8_t *row = w + (size_t)j * n_in;
        for (i = 0; i < n_in; i++) {
            sum += (int32_t)SC_READ_I8(&row[i]) * (int32_t)in[i];
        }
        acc[j] = sum;
    }
}

void sc_requant_ref(const int32_t *acc, const int32_t *m, const uint8_t *s, uint16_t n,
                    int16_t *out)
{
    uint16_t j;
    for (j = 0; j < n; j++) {
        /* |acc * m| < 2^46, S <= 62: no overflow in int64 */
        int64_t v = sc_rshift_round64((int64_t)acc[j] * SC_READ_I32(&m[j]), SC_READ_U8(&s[j]));
        if (v < 0) {
            v = 0; /* ReLU */
        } else if (v > SC_ACT_MAX) {
            v = SC_ACT_MAX;
        }
        out[j] = (int16_t)v;
    }
}

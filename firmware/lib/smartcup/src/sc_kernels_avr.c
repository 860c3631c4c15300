/*
 * The AVR kernels of the smartcup core (bit-exact with sc_dense_ref / sc_requant_ref;
 * tests/bench/test_bench_kernels.py runs them in simavr against the reference).
 * The kernels are in assembler with their proofs: sc_dense_avr_small in
 * sc_dense_avr.S, sc_requant_avr in sc_requant_avr.S (prototypes in sc_kernels.h).
 * Here the dense kernel for any dims: sc_dense_avr_small where it applies, else the
 * reference.
 */
#include "sc_kernels.h"
#include "smartcup.h"

#if defined(__AVR__)

#define SC_AVR_LIST_MAX 32u /* sc_dense_avr_small's capacity (inputs) */

void sc_dense_avr(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                  uint16_t n_out, int32_t *acc)
{
    if (n_in != 0u && n_in <= SC_AVR_LIST_MAX && n_out <= 255u) {
        sc_dense_avr_small(w, b, in, n_in, n_out, acc);
    } else {
        sc_dense_ref(w, b, in, n_in, n_out, acc);
    }
}

#else

/* ISO C: a translation unit must not be empty. */
typedef int sc_kernels_avr_unused;

#endif /* __AVR__ */

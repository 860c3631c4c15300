/*
 * Kernel selection of the smartcup core (included by sc_mlp.c before it picks
 * SC_DENSE_KERNEL / SC_REQUANT_KERNEL).
 *
 * By default the optimised kernels of the target are used:
 *   Cortex-M4/M7 (ARMv7E-M, DSP)  sc_dense_dsp   + sc_requant_umlal  (sc_kernels_arm.c)
 *   Cortex-M3 (ARMv7-M)           sc_dense_ref   + sc_requant_umlal
 *   Cortex-M0/M0+ (ARMv6-M)       sc_dense_v6m   + sc_requant_split  (sc_kernels_arm.c, _c.c)
 *   AVR                           sc_dense_avr   + sc_requant_avr    (sc_kernels_avr.c)
 *   anything else (host)          sc_dense_rows2 + sc_requant_split  (sc_kernels_c.c)
 * Every one equals the plain reference kernels bit for bit (tests/test_bench_kernels.py).
 * -DSC_USE_REF_KERNELS selects the reference kernels; -DSC_DENSE_KERNEL=name /
 * -DSC_REQUANT_KERNEL=name select any kernel explicitly.
 */
#ifndef SC_KERNELS_H
#define SC_KERNELS_H

#include <stdint.h>

#include "smartcup.h"

void sc_dense_rows2(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                    uint16_t n_out, int32_t *acc);
void sc_requant_split(const int32_t *acc, const int32_t *m, const uint8_t *s, uint16_t n,
                      int16_t *out);
#if defined(__arm__) && defined(__ARM_FEATURE_DSP)
void sc_dense_dsp(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                  uint16_t n_out, int32_t *acc);
#endif
#if defined(__arm__) && (defined(__ARM_ARCH_7EM__) || defined(__ARM_ARCH_7M__))
void sc_requant_umlal(const int32_t *acc, const int32_t *m, const uint8_t *s, uint16_t n,
                      int16_t *out);
#endif
#if defined(__arm__) && defined(__ARM_ARCH_6M__)
void sc_dense_v6m(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                  uint16_t n_out, int32_t *acc);
#endif
#if defined(__AVR__)
void sc_dense_avr(const int8_t *w, const int32_t *b, const int16_t *in, uint16_t n_in,
                  uint16_t n_out, int32_t *acc);
void sc_requant_avr(const int32_t *acc, const int32_t *m, const uint8_t *s, uint16_t n,
                    int16_t *out);
#endif

#if !defined(SC_USE_REF_KERNELS)
#if !defined(SC_DENSE_KERNEL)
#if defined(__arm__) && defined(__ARM_FEATURE_DSP)
#define SC_DENSE_KERNEL sc_dense_dsp
#elif defined(__arm__) && (defined(__ARM_ARCH_7EM__) || defined(__ARM_ARCH_7M__))
#define SC_DENSE_KERNEL sc_dense_ref
#elif defined(__arm__) && defined(__ARM_ARCH_6M__)
#define SC_DENSE_KERNEL sc_dense_v6m
#elif defined(__AVR__)
#define SC_DENSE_KERNEL sc_dense_avr
#else
#define SC_DENSE_KERNEL sc_dense_rows2
#endif
#endif /* SC_DENSE_KERNEL */
#if !defined(SC_REQUANT_KERNEL)
#if defined(__arm__) && (defined(__ARM_ARCH_7EM__) || defined(__ARM_ARCH_7M__))
#define SC_REQUANT_KERNEL sc_requant_umlal
#elif defined(__AVR__)
#define SC_REQUANT_KERNEL sc_requant_avr
#else
#define SC_REQUANT_KERNEL sc_requant_split
#endif
#endif /* SC_REQUANT_KERNEL */
#endif /* SC_USE_REF_KERNELS */

#endif /* SC_KERNELS_H */

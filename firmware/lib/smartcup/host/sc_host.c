/* Host-only batch entry points for the Python harness (smartcup.c_engine, ctypes).
 * Not part of the firmware library build (PlatformIO builds src/ only). */
#include <stddef.h>
#include <stdint.h>

#include "smartcup.h"
#include "smartcup_model.h"
#include "sc_cup.h"

#define N SC_MODEL_N_IN /* values per vector: the MLP's inputs (eq. 1 reads the first
                          * SC_MODEL_N_CHAMBERS; the same count but in a policy header) */

/* eq1[k], mlp[k] for the k-th vector g[N k .. N k + N - 1] with dead-band deadband[k]. */
void sc_host_predict_batch(const int32_t *g, const uint32_t *deadband, size_t n, uint16_t *eq1,
                           uint16_t *mlp)
{
    size_t k;
    for (k = 0; k < n; k++) {
        eq1[k] = sc_eq1_predict(&g[N * k], deadband[k]);
        mlp[k] = sc_mlp_predict(&g[N * k]);
    }
}

/* The MLP angle and its out-of-envelope flags. */
void sc_host_predict_flags_batch(const int32_t *g, size_t n, uint16_t *mlp, uint8_t *flags)
{
    size_t k;
    for (k = 0; k < n; k++) {
        mlp[k] = sc_mlp_predict_flags(&g[N * k], &flags[k]);
    }
}

/* The MLP through the plain reference kernels only. */
void sc_host_mlp_ref_batch(const int32_t *g, size_t n, uint16_t *mlp)
{
    size_t k;
    for (k = 0; k < n; k++) {
        mlp[k] = sc_mlp_predict_ref(&g[N * k]);
    }
}

/* Full traces, stride values per vector; returns the trace length. */
size_t sc_host_trace_batch(const int32_t *g, size_t n, int32_t *trace, size_t stride)
{
    size_t k, len = 0;
    for (k = 0; k < n; k++) {
        len = sc_mlp_trace(&g[N * k], &trace[k * stride], stride);
    }
    return len;
}

void sc_host_atan2_batch(const int32_t *y, const int32_t *x, size_t n, uint16_t *out)
{
    size_t k;
    for (k = 0; k < n; k++) {
        out[k] = sc_atan2_cdeg(y[k], x[k]);
    }
}

size_t sc_host_n_chambers(void)
{
    return SC_MODEL_N_CHAMBERS;
}

size_t sc_host_n_in(void)
{
    return SC_MODEL_N_IN;
}

size_t sc_host_trace_len(void)
{
    return SC_MODEL_TRACE_LEN;
}

void sc_host_model_info(sc_model_info_t *info)
{
    sc_model_info(info);
}

size_t sc_host_model_info_size(void)
{
    return sizeof(sc_model_info_t);
}

/* Standalone host test of the C core (built by tests/ccore/test_c_core_sanitize.py with
 * -fsanitize=undefined,address). Reads vectors with their expected outputs, one per
 * line, written by the Python reference:
 *     g0 ... g(n-1) deadband eq1 mlp t0 t1 ... t(SC_MODEL_TRACE_LEN-1)
 * with n = SC_MODEL_N_IN (the chambers; a policy header's features, eq. 1 on the first
 * SC_MODEL_N_CHAMBERS)
 * and checks sc_eq1_predict, sc_mlp_predict, sc_mlp_predict_ref, sc_mlp_trace (full,
 * short buffer, NULL buffer), sc_selftest and sc_model_info. Prints a summary; exit 0
 * when everything matched, 1 on a mismatch, 2 on bad input. */
#include <stdio.h>

#include "smartcup.h"
#include "smartcup_model.h"
#include "sc_cup.h"

#define N SC_MODEL_N_IN

static int check_vector(const int32_t *g, uint32_t deadband, uint16_t eq1, uint16_t mlp,
                        const int32_t *expect)
{
    int32_t trace[SC_MODEL_TRACE_LEN];
    int32_t shortbuf[3];
    int i;

    if (sc_eq1_predict(g, deadband) != eq1 || sc_mlp_predict(g) != mlp ||
        sc_mlp_predict_ref(g) != mlp) {
        return 0;
    }
    if (sc_mlp_trace(g, trace, SC_MODEL_TRACE_LEN) != SC_MODEL_TRACE_LEN) {
        return 0;
    }
    for (i = 0; i < SC_MODEL_TRACE_LEN; i++) {
        if (trace[i] != expect[i]) {
            return 0;
        }
    }
    if (sc_mlp_trace(g, shortbuf, 3) != SC_MODEL_TRACE_LEN || shortbuf[0] != expect[0] ||
        shortbuf[2] != expect[2]) {
        return 0;
    }
    return sc_mlp_trace(g, NULL, 0) == SC_MODEL_TRACE_LEN;
}

int main(int argc, char **argv)
{
    static int32_t expect[SC_MODEL_TRACE_LEN];
    FILE *f;
    long n = 0, bad = 0;
    sc_model_info_t info;
    uint8_t first = 0;

    if (argc != 2) {
        fprintf(stderr, "usage: %s VECTORS.txt\n", argv[0]);
        return 2;
    }
    f = fopen(argv[1], "r");
    if (f == NULL) {
        perror(argv[1]);
        return 2;
    }
    for (;;) {
        long long v[N + 3];
        int32_t g[N];
        int k;
        int got = fscanf(f, "%lld", &v[0]);
        if (got == EOF) {
            break;
        }
        for (k = 1; got == 1 && k < N + 3; k++) {
            got = fscanf(f, "%lld", &v[k]);
        }
        if (got != 1) {
            fprintf(stderr, "line %ld: bad vector\n", n + 1);
            fclose(f);
            return 2;
        }
        for (k = 0; k < SC_MODEL_TRACE_LEN; k++) {
            long long t;
            if (fscanf(f, "%lld", &t) != 1) {
                fprintf(stderr, "line %ld: bad trace\n", n + 1);
                fclose(f);
                return 2;
            }
            expect[k] = (int32_t)t;
        }
        for (k = 0; k < N; k++) {
            g[k] = (int32_t)v[k];
        }
        if (!check_vector(g, (uint32_t)v[N], (uint16_t)v[N + 1], (uint16_t)v[N + 2], expect)) {
            if (bad == 0) {
                fprintf(stderr, "first mismatch: vector %ld g=", n);
                for (k = 0; k < N; k++) {
                    fprintf(stderr, " %ld", (long)g[k]);
                }
                fprintf(stderr, "\n");
            }
            bad++;
        }
        n++;
    }
    fclose(f);
    if (sc_selftest(&first) != 0 || first != 0xFFu) {
        fprintf(stderr, "self-test failed at vector %u\n", (unsigned)first);
        bad++;
    }
    sc_model_info(&info);
    if (info.format_version != SC_MODEL_FORMAT_VERSION || info.dims[0] != N || info.trace_len != SC_MODEL_TRACE_LEN ||
        info.core_version != SC_CORE_VERSION || info.n_tests != SC_MODEL_N_TESTS) {
        fprintf(stderr, "model info wrong\n");
        bad++;
    }
    printf("vectors=%ld mismatches=%ld hash=%s\n", n, bad, SC_MODEL_HASH_HEX);
    return bad ? 1 : 0;
}

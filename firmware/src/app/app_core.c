/*
 * The only file of the application that knows the C core's info, self-test
 * and trace interfaces (firmware/lib/smartcup/src/smartcup.h).
 */
#include <string.h>

#include "app_core.h"
#include "sc_chambers.h"
#include "sc_proto.h"
#include "smartcup.h"

/* The protocol's full scale (rendered from codegen/protocol.toml, used by the simulated
 * chips and the fuzz oracle) is the core's input clamp. */
#if SC_FULL_SCALE_CPA != SC_P_MAX_CPA
#error "codegen/protocol.toml FULL_SCALE_CPA differs from SC_P_MAX_CPA (smartcup.h)"
#endif

/* TRACE needs the whole trace vector in RAM (540 B for 4-16-32-16-2): built
 * in everywhere except on AVR unless the port asks for it. */
#ifndef SC_APP_TRACE_CAP
#if defined(__AVR__)
#define SC_APP_TRACE_CAP 0
#else
#define SC_APP_TRACE_CAP 160
#endif
#endif

uint16_t app_core_eq1(const int32_t *g, uint32_t deadband_cpa)
{
    return sc_eq1_predict(g, deadband_cpa);
}

uint16_t app_core_mlp(const int32_t *g, uint8_t *ooe)
{
    return sc_mlp_predict_flags(g, ooe);
}

void app_core_info(app_core_info_t *out)
{
    sc_model_info_t mi;
    uint8_t i;
    memset(&mi, 0, sizeof mi);
    sc_model_info(&mi);
    out->core_version[0] = (uint8_t)(mi.core_version >> 16);
    out->core_version[1] = (uint8_t)(mi.core_version >> 8);
    out->core_version[2] = (uint8_t)mi.core_version;
    memcpy(out->hash, mi.hash, 8);
#ifndef SC_TEST_FORMAT_SKEW
    out->format_version = (uint8_t)mi.format_version;
#else /* mutant: the device reports another model format than its header's */
    out->format_version = (uint8_t)(mi.format_version + 1u);
#endif
    out->head = mi.head;
    out->n_layers = mi.n_layers;
    for (i = 0; i < 8u; i++) {
        out->dims[i] = i < SC_INFO_MAX_DIMS ? mi.dims[i] : 0u;
    }
    out->trace_len = mi.trace_len;
    out->n_tests = mi.n_tests;
}

uint8_t app_core_selftest(uint16_t *n, uint16_t *passed)
{
    sc_model_info_t mi;
    uint8_t first = 0xFFu, fails;
    memset(&mi, 0, sizeof mi);
    sc_model_info(&mi);
    fails = sc_selftest(&first);
    *n = mi.n_tests;
    *passed = (uint16_t)(fails <= mi.n_tests ? (unsigned)mi.n_tests - fails : 0u);
    return first;
}

#if SC_APP_TRACE_CAP > 0
static int32_t trace_buf[SC_APP_TRACE_CAP];
#endif

int app_core_trace_supported(void)
{
#if SC_APP_TRACE_CAP > 0
    sc_model_info_t mi;
    memset(&mi, 0, sizeof mi);
    sc_model_info(&mi);
    return mi.trace_len > 0u && mi.trace_len <= SC_APP_TRACE_CAP;
#else
    return 0;
#endif
}

uint16_t app_core_trace(const int32_t *g, const int32_t **vals)
{
#if SC_APP_TRACE_CAP > 0
    size_t total;
    if (!app_core_trace_supported()) {
        return 0;
    }
    total = sc_mlp_trace(g, trace_buf, SC_APP_TRACE_CAP);
    if (total == 0u || total > SC_APP_TRACE_CAP) {
        return 0;
    }
    *vals = trace_buf;
    return (uint16_t)total;
#else
    (void)g;
    (void)vals;
    return 0;
#endif
}

/* The search policy (sc_policy.h). With SC_HAVE_POLICY (set by the build with
 * POLICY_HEADER_DIR first on the include path and neither the model's header directory
 * nor the application's generated headers on it) the core's MLP driver is compiled here
 * a second time against the policy header, its public functions renamed; without it
 * the image carries no policy. */
#include "sc_policy.h"

#ifdef SC_HAVE_POLICY

#define sc_mlp_predict sc_policy_mlp_predict
#define sc_mlp_predict_flags sc_policy_mlp_predict_flags
#define sc_mlp_predict_ref sc_policy_mlp_predict_ref
#define sc_mlp_trace sc_policy_mlp_trace
#define sc_model_info sc_policy_model_info
#define sc_selftest sc_policy_selftest
#include "sc_mlp.c"

#if !defined(SC_MODEL_POLICY) || SC_MODEL_POLICY != 1
#error "POLICY_HEADER_DIR: smartcup_model.h is not a search policy header"
#endif

#if SC_MODEL_N_CHAMBERS != SC_POLICY_CHAMBERS
#error "policy header: its chamber count is not the policy format's (SC_POLICY_CHAMBERS)"
#endif

#define SC_POL_H SC_MODEL_POLICY_HISTORY
#define SC_POL_N SC_MODEL_N_CHAMBERS
#define SC_POL_G (SC_POL_H * SC_POL_N)           /* gauge features */
#define SC_POL_U (2 * (SC_POL_H - 1))            /* command features */
#if SC_POL_G + SC_POL_U != SC_MODEL_N_IN
#error "policy header: SC_MODEL_N_IN is not H n + 2 (H - 1)"
#endif

#if SC_MODEL_POLICY_DIRS != 16
#error "policy header: the command sectors are 16 of 22.5 deg"
#endif

static const int16_t pol_cos[SC_MODEL_POLICY_DIRS] SC_PROGMEM = SC_MODEL_POLICY_DIR_COS_INIT;
static const int16_t pol_sin[SC_MODEL_POLICY_DIRS] SC_PROGMEM = SC_MODEL_POLICY_DIR_SIN_INIT;

/* The history, oldest first: the last H gauge frames, and 1 + the direction-table index
 * of the last H - 1 commands (0: no command; all zero is the reset state). The feature
 * vector is built on the stack at each tick: 21 B less static RAM than keeping it whole
 * (the Uno's stack). */
static int32_t pol_g[SC_POL_G];
static uint8_t pol_k[SC_POL_H - 1];
static uint8_t pol_frames;

uint8_t sc_policy_chambers(void)
{
    return (uint8_t)SC_POL_N;
}

void sc_policy_reset(void)
{
    uint8_t i;
    for (i = 0; i < SC_POL_G; i++) {
        pol_g[i] = 0;
    }
    for (i = 0; i < SC_POL_H - 1; i++) {
        pol_k[i] = 0;
    }
    pol_frames = 0;
}

uint8_t sc_policy_frames(void)
{
    return pol_frames;
}

uint16_t sc_policy_step(const int32_t *g)
{
    int32_t feat[SC_MODEL_N_IN];
    uint8_t i;
    uint16_t cmd;
    if (pol_frames == 0u) {
        for (i = 0; i < SC_POL_G; i++) {
            pol_g[i] = g[i % SC_POL_N];
        }
    } else {
        for (i = 0; i < SC_POL_G - SC_POL_N; i++) {
            pol_g[i] = pol_g[i + SC_POL_N];
        }
        for (i = 0; i < SC_POL_N; i++) {
            pol_g[SC_POL_G - SC_POL_N + i] = g[i];
        }
    }
    if (pol_frames < SC_POL_H) {
        pol_frames++;
    }
    for (i = 0; i < SC_POL_G; i++) {
        feat[i] = pol_g[i];
    }
    for (i = 0; i < SC_POL_H - 1; i++) {
        uint8_t k = pol_k[i];
        feat[SC_POL_G + 2u * i] = k == 0u ? 0 : SC_READ_I16(&pol_cos[k - 1u]);
        feat[SC_POL_G + 2u * i + 1u] = k == 0u ? 0 : SC_READ_I16(&pol_sin[k - 1u]);
    }
    cmd = sc_policy_mlp_predict(feat);
#ifdef SC_TEST_POLICY_NO_COMMAND_HISTORY
    return cmd; /* test only: the commands never enter the history (sc_policy.h) */
#endif
    for (i = 0; i + 1u < SC_POL_H - 1; i++) {
        pol_k[i] = pol_k[i + 1u];
    }
    /* k = floor((cdeg + 1125) / 2250) mod 16: the 22.5 deg sector of the command */
    pol_k[SC_POL_H - 2] = cmd == SC_NO_ANGLE
                              ? (uint8_t)0
                              : (uint8_t)(1u + (((uint32_t)cmd + 1125u) / 2250u) %
                                                   SC_MODEL_POLICY_DIRS);
    return cmd;
}

#else /* no policy in the image */

uint8_t sc_policy_chambers(void)
{
    return 0;
}

void sc_policy_reset(void)
{
}

uint8_t sc_policy_frames(void)
{
    return 0;
}

uint16_t sc_policy_step(const int32_t *g)
{
    (void)g;
    return 0xFFFFu;
}

#endif

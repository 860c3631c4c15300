/*
 * The search policy on the device (docs/search.md "The search policy", docs/protocol.md
 * POLICY_STEP): its history and one control tick. The policy is the C core's MLP driver
 * compiled a second time (sc_policy.c) against the policy's own model header, found in
 * the make variable POLICY_HEADER_DIR (default include/policy/, rendered by
 * `python -m smartcup.codegen.render_policy`); its public functions are renamed
 * sc_policy_mlp_*, the kernels are the core's. Built without POLICY_HEADER_DIR, the
 * image has no policy: sc_policy_chambers() is 0 and the other functions do nothing.
 *
 * The history (static in sc_policy.c, the one piece of application state outside
 * sc_app_t, sized by the policy header): the gauge frames (cPa, chambers 1..n) of the
 * last H ticks and the policy's own last H - 1 commands as direction-table vectors.
 *
 * Test-only switch (TEST_MUTANTS): SC_TEST_POLICY_NO_COMMAND_HISTORY, the commands never
 * enter the history, a deliberately wrong policy the tests must catch.
 */
#ifndef SMARTCUP_SC_POLICY_H
#define SMARTCUP_SC_POLICY_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The policy format's chamber count (smartcup.search.policy.CHAMBERS; sc_policy.c checks
 * the policy header against it). SC_POLICY_USABLE (where SC_MODEL_N_CHAMBERS, the image's
 * chamber count, is known): 0 in an image of another chamber count, which then calls
 * none of the functions below, so that the linker drops the policy (its flash and RAM
 * as without one) and POLICY_STEP replies NO_POLICY. */
#define SC_POLICY_CHAMBERS 4
#define SC_POLICY_USABLE (SC_MODEL_N_CHAMBERS == SC_POLICY_CHAMBERS)

/* The policy's chamber count (its gauge frames' length); 0 without a policy. */
uint8_t sc_policy_chambers(void);

/* Forgets the history: the next tick starts a new search. */
void sc_policy_reset(void);

/* Gauge frames in the history, 0..H. */
uint8_t sc_policy_frames(void);

/* One control tick: pushes the gauge frame g (sc_policy_chambers() values, cPa) into
 * the history (the first frame of a search fills every slot), runs the policy on the
 * features, pushes its command and returns it (centidegrees 0..35999, or SC_NO_ANGLE
 * when the network gives none). */
uint16_t sc_policy_step(const int32_t *g);

#ifdef __cplusplus
}
#endif

#endif /* SMARTCUP_SC_POLICY_H */

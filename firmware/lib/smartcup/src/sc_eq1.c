/* Paper eq. 1 (model-based), integer (docs/fixed-point.md, "Eq. 1"). */
#include "sc_internal.h"
#include "smartcup.h"

uint16_t sc_eq1_predict(const int32_t gauge_cpa[4], uint32_t deadband_cpa)
{
    int32_t g1 = sc_clamp_gauge(gauge_cpa[0]);
    int32_t g2 = sc_clamp_gauge(gauge_cpa[1]);
    int32_t g3 = sc_clamp_gauge(gauge_cpa[2]);
    int32_t g4 = sc_clamp_gauge(gauge_cpa[3]);
    /* P_i = -g_i: |v| <= 4 * SC_P_MAX_CPA < 2^27 */
    int32_t vx = (g2 + g3) - (g1 + g4);
    int32_t vy = (g1 + g2) - (g3 + g4);

    if (deadband_cpa > 0u) {
        uint64_t mag2 = (uint64_t)((int64_t)vx * vx) + (uint64_t)((int64_t)vy * vy);
        uint64_t db2 = (uint64_t)deadband_cpa * deadband_cpa;
        if (mag2 < db2) {
            return (uint16_t)SC_NO_ANGLE;
        }
    }
    return sc_atan2_cdeg(vy, vx);
}

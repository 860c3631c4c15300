/*
 * The sensor cycle: start all four conversions, wait, read each chamber,
 * re-poll busy ones until the timeout. A chamber is valid only when every
 * transaction of this cycle succeeded and its final status and counts pass
 * mprls_check(); nothing carries over from a previous cycle.
 */
#include "sensors.h"

#include "app_internal.h"
#include "hal.h"
#include "mprls.h"
#include "pca9546a.h"

#define PH_IDLE 0u
#define PH_WAIT 1u
#define PH_READ 2u

static uint8_t phase;
static uint8_t pending; /* bit i: chamber i awaits a non-busy reading */
static uint32_t t_start, t_next, started;
static sc_reading_t cur;

void sc_sensors_init(void)
{
    phase = PH_IDLE;
    pending = 0;
    started = 0;
}

int sc_sensors_busy(void)
{
    return phase != PH_IDLE;
}

uint32_t sc_sensors_started(void)
{
    return started;
}

static void fail(uint8_t ch, uint16_t why)
{
    cur.status |= (uint16_t)(why | (1u << ch));
    cur.valid &= (uint8_t)~(1u << ch);
    cur.p_cpa[ch] = 0;
    pending &= (uint8_t)~(1u << ch);
}

static void start_cycle(uint32_t now)
{
    uint8_t i;
    started++;
    cur.valid = 0x0Fu;
    cur.status = 0;
    pending = 0x0Fu;
    for (i = 0; i < SC_N_CH; i++) {
        cur.p_cpa[i] = 0;
        cur.raw_status[i] = 0xFFu;
        if (pca9546a_select(i) != HAL_I2C_OK) {
            sc_counters.i2c_errors++;
            fail(i, SC_ST_MUX_NACK);
        } else if (mprls_start() != HAL_I2C_OK) {
            sc_counters.i2c_errors++;
            fail(i, SC_ST_SENSOR_NACK);
        }
    }
    t_start = now;
    phase = PH_WAIT;
}

static void read_pending(uint32_t now)
{
    uint8_t i;
    int timed_out = (uint32_t)(now - t_start) >= SC_SENS_TIMEOUT_MS;
    for (i = 0; i < SC_N_CH; i++) {
        uint8_t st;
        uint32_t counts;
        uint16_t bad;
        if (!(pending & (1u << i))) {
            continue;
        }
        if (pca9546a_select(i) != HAL_I2C_OK) {
            sc_counters.i2c_errors++;
            fail(i, SC_ST_MUX_NACK);
            continue;
        }
        if (mprls_read(&st, &counts) != HAL_I2C_OK) {
            sc_counters.i2c_errors++;
            fail(i, SC_ST_SENSOR_NACK);
            continue;
        }
        cur.raw_status[i] = st;
        if (st & MPRLS_ST_BUSY) {
            if (timed_out) {
                sc_counters.busy_timeouts++;
                fail(i, SC_ST_BUSY_TIMEOUT);
            }
#ifndef SC_TEST_STALE_BUSY /* mutant: a timed-out chamber's stale counts pass as fresh */
            continue;
#else
            if (!timed_out) {
                continue;
            }
#endif
        }
        pending &= (uint8_t)~(1u << i);
        bad = mprls_check(st, counts);
        if (bad) {
            sc_counters.status_errors++;
            fail(i, bad);
        } else {
            cur.p_cpa[i] = mprls_counts_to_cpa(counts);
        }
    }
}

int sc_sensors_poll(uint32_t now, sc_reading_t *out)
{
    if (phase == PH_IDLE) {
        /* Even a cycle whose chambers all failed at the start waits: the
         * cycle rate never exceeds 1 / SC_SENS_WAIT_MS. */
        start_cycle(now);
        return 0;
    }
    if (phase == PH_WAIT) {
        if ((uint32_t)(now - t_start) < SC_SENS_WAIT_MS) {
            return 0;
        }
        phase = PH_READ;
        t_next = now;
    }
    if (pending != 0u) {
        if ((uint32_t)(now - t_next) >= 0x80000000u) {
            return 0; /* now < t_next: not yet time to re-poll */
        }
        read_pending(now);
        t_next = now + SC_SENS_REPOLL_MS;
        if (pending != 0u) {
            return 0;
        }
    }
    *out = cur;
    phase = PH_IDLE;
    return 1;
}

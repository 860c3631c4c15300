/*
 * The sensor cycle: start all SC_N_CH conversions together (each chamber's mux
 * port, then its MPRLS), wait, read each chamber,
 * re-poll busy ones until the timeout. A chamber is valid only when every
 * transaction of this cycle succeeded and its final status and counts pass
 * mprls_check(); nothing carries over from a previous cycle.
 */
#include <stddef.h>

#include "sensors.h"

#include "hal.h"
#include "mprls.h"
#include "pca9546a.h"
#include "sc_status.h"

#define PH_IDLE 0u
#define PH_WAIT 1u
#define PH_READ 2u

#define N_CH SC_N_CH

const uint8_t sc_channel_map[SC_N_CH] = SC_MODEL_CHANNEL_MAP_INIT;

void sc_sensors_init(sc_sensors_t *s, sc_counters_t *counters)
{
    const uint8_t *map = sc_channel_map;
    uint8_t i;
    s->counters = counters;
    s->phase = PH_IDLE;
    s->pending = 0;
    s->started = 0;
    s->mux_ports = N_CH > SC_MUX_PORTS_PCA9546A ? SC_MUX_PORTS_PCA9548A : SC_MUX_PORTS_DEFAULT;
    for (i = 0; i < N_CH; i++) {
        s->port[i] = map[i];
        s->port_next[i] = map[i];
        if (map[i] >= SC_MUX_PORTS_PCA9546A) {
            s->mux_ports = SC_MUX_PORTS_PCA9548A;
        }
    }
}

int sc_sensors_set_mux(sc_sensors_t *s, uint8_t ports, const uint8_t *port)
{
    uint8_t i;
    if (!pca9546a_map_valid(ports, port, N_CH)) {
        return -1;
    }
    s->mux_ports = ports;
    for (i = 0; i < N_CH; i++) {
        s->port_next[i] = port[i];
    }
    return 0;
}

int sc_sensors_busy(const sc_sensors_t *s)
{
    return s->phase != PH_IDLE;
}

uint32_t sc_sensors_started(const sc_sensors_t *s)
{
    return s->started;
}

/* Chambers 1..4 have their own CHi_INVALID bit; the others only their valid bit. */
static void fail(sc_sensors_t *s, uint8_t ch, uint16_t why)
{
    s->cur.status |= (uint16_t)(why | (ch < 4u ? (1u << ch) : 0u));
    s->cur.valid &= (uint8_t)~(1u << ch);
    s->cur.p_cpa[ch] = 0;
    s->pending &= (uint8_t)~(1u << ch);
}

static void start_cycle(sc_sensors_t *s, uint32_t now)
{
    uint8_t i;
    s->started++;
    s->cur.valid = SC_ALL_VALID;
    s->cur.status = 0;
    s->pending = SC_ALL_VALID;
    for (i = 0; i < N_CH; i++) {
        s->port[i] = s->port_next[i];
    }
    for (i = 0; i < N_CH; i++) {
        s->cur.p_cpa[i] = 0;
        s->cur.raw_status[i] = 0xFFu;
        if (pca9546a_select(s->port[i]) != HAL_I2C_OK) {
            s->counters->i2c_errors++;
            fail(s, i, SC_ST_MUX_NACK);
        } else if (mprls_start() != HAL_I2C_OK) {
            s->counters->i2c_errors++;
            fail(s, i, SC_ST_SENSOR_NACK);
        }
    }
    s->t_start = now;
    s->phase = PH_WAIT;
}

static void read_pending(sc_sensors_t *s, uint32_t now)
{
    uint8_t i;
    int timed_out = (uint32_t)(now - s->t_start) >= SC_SENS_TIMEOUT_MS;
    for (i = 0; i < N_CH; i++) {
        uint8_t st;
        uint32_t counts;
        uint16_t bad;
        if (!(s->pending & (1u << i))) {
            continue;
        }
        if (pca9546a_select(s->port[i]) != HAL_I2C_OK) {
            s->counters->i2c_errors++;
            fail(s, i, SC_ST_MUX_NACK);
            continue;
        }
        if (mprls_read(&st, &counts) != HAL_I2C_OK) {
            s->counters->i2c_errors++;
            fail(s, i, SC_ST_SENSOR_NACK);
            continue;
        }
        s->cur.raw_status[i] = st;
        if (st & MPRLS_ST_BUSY) {
            if (timed_out) {
                s->counters->busy_timeouts++;
                fail(s, i, SC_ST_BUSY_TIMEOUT);
            }
#ifndef SC_TEST_STALE_BUSY /* mutant: a timed-out chamber's stale counts pass as fresh */
            continue;
#else
            if (!timed_out) {
                continue;
            }
#endif
        }
        s->pending &= (uint8_t)~(1u << i);
        bad = mprls_check(st, counts);
        if (bad) {
            s->counters->status_errors++;
            fail(s, i, bad);
        } else {
            s->cur.p_cpa[i] = mprls_counts_to_cpa(counts);
        }
    }
}

int sc_sensors_poll(sc_sensors_t *s, uint32_t now, sc_reading_t *out)
{
    if (s->phase == PH_IDLE) {
        /* Even a cycle whose chambers all failed at the start waits: the
         * cycle rate never exceeds 1 / SC_SENS_WAIT_MS. */
        start_cycle(s, now);
        return 0;
    }
    if (s->phase == PH_WAIT) {
        if ((uint32_t)(now - s->t_start) < SC_SENS_WAIT_MS) {
            return 0;
        }
        s->phase = PH_READ;
        s->t_next = now;
    }
    if (s->pending != 0u) {
        if ((uint32_t)(now - s->t_next) >= 0x80000000u) {
            return 0; /* now < t_next: not yet time to re-poll */
        }
        read_pending(s, now);
        s->t_next = now + SC_SENS_REPOLL_MS;
        if (s->pending != 0u) {
            return 0;
        }
    }
    if (out != NULL) {
        *out = s->cur;
    }
    s->phase = PH_IDLE;
    return 1;
}

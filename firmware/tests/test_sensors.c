/* MPRLS / PCA9546A drivers and the sensor cycle against the simulated bus,
 * with every fault kind: flagged, never stale, recovered. */
#include <string.h>

#include "hal.h"
#include "mprls.h"
#include "pca9546a.h"
#include "sc_status.h"
#include "sensors.h"
#include "sim_bus.h"
#include "test_hal.h"

/* The sensor cycle under test, with its own counters (not the application's). */
static sc_counters_t counters;
static sc_sensors_t sens;

/* Runs one complete cycle; returns its duration in ms. */
static uint32_t cycle(sc_reading_t *r)
{
    uint32_t t0 = t_now, guard = 0;
    while (!sc_sensors_poll(&sens, t_now, r) && guard++ < 1000u) {
        t_now++;
    }
    CHECK(guard < 1000u);
    return t_now - t0;
}

static void fault_case(uint8_t target, uint8_t fault, uint16_t expect_bit, uint8_t expect_valid)
{
    sc_reading_t r;
    uint8_t i;
    sim_bus_set_fault(target, fault);
    cycle(&r);
    CHECK_EQ(r.valid, expect_valid);
    CHECK((r.status & expect_bit) == expect_bit);
    CHECK_EQ(r.status & SC_ST_CH_INVALID_MASK, T_INV_BITS(expect_valid));
    for (i = 0; i < SC_N_CH; i++) {
        if (!(expect_valid & (1u << i))) {
            CHECK_EQ(r.p_cpa[i], 0); /* nothing stale */
        }
    }
    /* recovers by itself in the next cycle once the fault clears */
    sim_bus_set_fault(SC_FAULT_TARGET_ALL, SC_FAULT_NONE);
    t_now += 3;
    cycle(&r);
    CHECK_EQ(r.valid, SC_ALL_VALID);
    CHECK_EQ(r.status, 0);
}

void test_sensors(void)
{
    sc_reading_t r;
    uint32_t p, d;
    uint8_t i;

    /* transfer function and its inverse */
    CHECK_EQ(mprls_counts_to_cpa(0x19999A), 0);
    CHECK_EQ(mprls_counts_to_cpa(0xE66666), 17236893);
    CHECK_EQ(mprls_counts_to_cpa(0x000000), 0);
    CHECK_EQ(mprls_counts_to_cpa(0xFFFFFF), 17236893);
    CHECK_EQ(sim_counts_from_cpa(0), 0x19999A);
    CHECK_EQ(sim_counts_from_cpa(17236893), 0xE66666);
    CHECK_EQ(sim_counts_from_cpa(0xFFFFFFFFu), 0xFFFFFF);
    for (p = 0; p <= 17236893u; p += 9973u) {
        uint32_t q = mprls_counts_to_cpa(sim_counts_from_cpa(p));
        /* one count is 1.284 cPa: round trip within half a count */
        CHECK(q + 1u >= p && q <= p + 1u);
    }
    CHECK_EQ(mprls_counts_to_cpa(sim_counts_from_cpa(10132500u)), 10132500);
    CHECK_EQ(mprls_check(0x40, 0x800000), 0);
    CHECK_EQ(mprls_check(0x00, 0x800000), SC_ST_NOT_POWERED);
    CHECK_EQ(mprls_check(0x44, 0x800000), SC_ST_INTEGRITY);
    CHECK_EQ(mprls_check(0x41, 0x800000), SC_ST_SATURATION);
    CHECK_EQ(mprls_check(0x48, 0x800000), SC_ST_INTEGRITY);
    CHECK_EQ(mprls_check(0x40, 0x199999), SC_ST_OUT_OF_RANGE);
    CHECK_EQ(mprls_check(0x40, 0xE66667), SC_ST_OUT_OF_RANGE);

    /* the mux: select writes 1 << ch */
    t_reset();
    CHECK_EQ(pca9546a_select(2), HAL_I2C_OK);
    CHECK_EQ(sim_bus_stats()->mux_ctrl, 0x04);
    CHECK_EQ(pca9546a_disable(), HAL_I2C_OK);
    CHECK_EQ(sim_bus_stats()->mux_ctrl, 0x00);
    /* no channel connected: the MPRLS address is NACKed */
    CHECK_EQ(mprls_start(), HAL_I2C_NACK_ADDR);

    /* a healthy cycle: N conversions, 5 ms, exact pressures */
    t_reset();
    sc_sensors_init(&sens, &counters);
    for (i = 0; i < SC_N_CH; i++) {
        sim_bus_set_pressure(i, 10000000u + 12345u * i);
    }
    d = cycle(&r);
    CHECK_EQ(d, SC_SENS_WAIT_MS);
    CHECK_EQ(r.valid, SC_ALL_VALID);
    CHECK_EQ(r.status, 0);
    CHECK_EQ(sim_bus_stats()->conversions, SC_N_CH);
    for (i = 0; i < SC_N_CH; i++) {
        CHECK_EQ(r.p_cpa[i], mprls_counts_to_cpa(sim_counts_from_cpa(10000000u + 12345u * i)));
        CHECK_EQ(r.raw_status[i], 0x40);
    }
    CHECK_EQ(sc_sensors_started(&sens), 1);

    /* slow conversion (8 ms): busy re-polled, no timeout */
    sim_bus_set_conv_ms(8);
    d = cycle(&r);
    CHECK_EQ(d, 8);
    CHECK_EQ(r.valid, SC_ALL_VALID);
    /* conversion slower than the timeout: every chamber times out, no stale value */
    sim_bus_set_conv_ms(30);
    d = cycle(&r);
    CHECK(d >= SC_SENS_TIMEOUT_MS && d <= SC_SENS_TIMEOUT_MS + 2u);
    CHECK_EQ(r.valid, 0);
    CHECK_EQ(r.status, T_INV_BITS(0) | SC_ST_BUSY_TIMEOUT);
    for (i = 0; i < SC_N_CH; i++) {
        CHECK_EQ(r.p_cpa[i], 0);
        CHECK_EQ(r.raw_status[i], 0x60);
    }
    sim_bus_set_conv_ms(SIM_DEFAULT_CONV_MS);
    t_now += 40;
    cycle(&r);
    CHECK_EQ(r.valid, SC_ALL_VALID);

    /* every fault kind on chamber 1, then on the last chamber, then on the mux */
    fault_case(1, SC_FAULT_NACK, SC_ST_SENSOR_NACK, T_VALID_BUT(1));
    fault_case(1, SC_FAULT_BUSY_FOREVER, SC_ST_BUSY_TIMEOUT, T_VALID_BUT(1));
    fault_case(1, SC_FAULT_INTEGRITY, SC_ST_INTEGRITY, T_VALID_BUT(1));
    fault_case(1, SC_FAULT_SATURATION, SC_ST_SATURATION, T_VALID_BUT(1));
    fault_case(1, SC_FAULT_NOT_POWERED, SC_ST_NOT_POWERED, T_VALID_BUT(1));
    fault_case(1, SC_FAULT_BUS_ERROR, SC_ST_SENSOR_NACK, T_VALID_BUT(1));
    fault_case(SC_N_CH - 1u, SC_FAULT_NACK, SC_ST_SENSOR_NACK, T_VALID_BUT(SC_N_CH - 1u));
    fault_case(SC_N_CH - 1u, SC_FAULT_INTEGRITY, SC_ST_INTEGRITY, T_VALID_BUT(SC_N_CH - 1u));
    fault_case(SC_FAULT_TARGET_MUX, SC_FAULT_NACK, SC_ST_MUX_NACK, 0x00);
    fault_case(SC_FAULT_TARGET_MUX, SC_FAULT_BUS_ERROR, SC_ST_MUX_NACK, 0x00);

    /* pressure beyond full scale: out of range, invalid */
    sim_bus_set_pressure(0, 18000000u);
    cycle(&r);
    CHECK_EQ(r.valid, T_VALID_BUT(0));
    CHECK_EQ(r.status, 0x01 | SC_ST_OUT_OF_RANGE);
    sim_bus_set_pressure(0, 10132500u);
    cycle(&r);
    CHECK_EQ(r.valid, SC_ALL_VALID);

    /* a fault that appears mid-cycle (after the start, before the read) */
    t_now += 1;
    CHECK(!sc_sensors_poll(&sens, t_now, &r)); /* starts */
    sim_bus_set_fault(2, SC_FAULT_NACK);
    t_now += 5;
    CHECK(sc_sensors_poll(&sens, t_now, &r));
    CHECK_EQ(r.valid, T_VALID_BUT(2));
    CHECK(r.status & SC_ST_SENSOR_NACK);
    sim_bus_set_fault(SC_FAULT_TARGET_ALL, SC_FAULT_NONE);

    /* the clock wrapping at 2^32 does not break the timing */
    t_now = 0xFFFFFFFEu;
    d = cycle(&r);
    CHECK_EQ(d, SC_SENS_WAIT_MS);
    CHECK_EQ(r.valid, SC_ALL_VALID);
}

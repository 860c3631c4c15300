/*
 * Byte-level models of the PCA9546A I2C mux and four MPRLS pressure sensors
 * for the emu-arm board (see sim_chips.h). This file replaces the I2C
 * peripheral of a real board; nothing in src/app/ knows it is simulated.
 *
 * PCA9546A (0x70): a write sets the control register (bits 0..3 connect
 * channels 0..3; several may be connected at once), a read returns it.
 * MPRLS (0x18, visible on a connected channel): writing 0xAA 0x00 0x00
 * starts a conversion that keeps the busy bit set for 5 ms; a read returns
 * the status byte followed by the 24-bit big-endian counts (the previous
 * result until the conversion has finished). When several
 * connected channels hold a responding sensor, the open-drain bus ANDs their
 * bytes, as on the real bus.
 */
#include <stddef.h>
#include <stdint.h>

#include "hal.h"
#include "sim_chips.h"

#define MPRLS_CMD_MEASURE 0xAAu
#define COUNTS_MIN 0x19999Au /* 10 % of 2^24 */
#define COUNTS_MAX 0xE66666u /* 90 % of 2^24 */
/* Full scale 25 psi = 25 * 6894.757 Pa = 17236892.5 cPa, kept exact as 2x. */
#define FULL_SCALE_2X_CPA 34473785u

typedef struct {
    uint32_t p_cpa;       /* pressure the host set (absolute, cPa) */
    uint32_t counts;      /* result of the last finished conversion */
    uint32_t pending;     /* result of the running conversion */
    uint32_t start_us;    /* when the running conversion started */
    uint8_t converting;   /* a conversion was started and may still be running */
    uint8_t fault;
} sim_mprls_t;

/* Until the host sets them, every chamber reads one standard atmosphere. */
#define SIM_DEFAULT_P_CPA 10132500u

static sim_mprls_t sensors[SIM_N_SENSORS] = {
    {SIM_DEFAULT_P_CPA, 0, 0, 0, 0, 0},
    {SIM_DEFAULT_P_CPA, 0, 0, 0, 0, 0},
    {SIM_DEFAULT_P_CPA, 0, 0, 0, 0, 0},
    {SIM_DEFAULT_P_CPA, 0, 0, 0, 0, 0},
};
static uint8_t mux_ctrl;
static uint8_t mux_fault;

uint32_t sim_mprls_counts(uint32_t p_cpa)
{
    /* counts = COUNTS_MIN + p * span / full_scale, rounded half up. */
    const uint64_t span = COUNTS_MAX - COUNTS_MIN;
    uint64_t c = ((uint64_t)p_cpa * span * 4u + FULL_SCALE_2X_CPA) / (2u * (uint64_t)FULL_SCALE_2X_CPA);
    c += COUNTS_MIN;
    return c > 0xFFFFFFu ? 0xFFFFFFu : (uint32_t)c;
}

/* Channels whose sensor answers at 0x18 right now (a sensor with a bus
 * error answers too, and spoils the transaction). */
static uint8_t responding_sensors(void)
{
    uint8_t mask = 0;
    uint8_t i;
    if (mux_fault == SC_FAULT_NACK) {
        return 0; /* a dead mux connects nothing */
    }
    for (i = 0; i < SIM_N_SENSORS; ++i) {
        if ((mux_ctrl & (1u << i)) && sensors[i].fault != SC_FAULT_NACK) {
            mask = (uint8_t)(mask | (1u << i));
        }
    }
    return mask;
}

static int bus_error(uint8_t mask)
{
    uint8_t i;
    for (i = 0; i < SIM_N_SENSORS; ++i) {
        if ((mask & (1u << i)) && sensors[i].fault == SC_FAULT_BUS_ERROR) {
            return 1;
        }
    }
    return 0;
}

static uint8_t mprls_status(sim_mprls_t *s)
{
    uint8_t st = MPRLS_ST_POWERED;
    if (s->converting) {
        if (s->fault == SC_FAULT_BUSY_FOREVER ||
            (uint32_t)(emu_arm_micros() - s->start_us) < SIM_MPRLS_CONVERSION_US) {
            st |= MPRLS_ST_BUSY;
        } else {
            s->converting = 0;
            s->counts = s->pending; /* the data registers change only now */
        }
    } else if (s->fault == SC_FAULT_BUSY_FOREVER) {
        st |= MPRLS_ST_BUSY;
    }
    switch (s->fault) {
    case SC_FAULT_INTEGRITY:
        st |= MPRLS_ST_MEMORY;
        break;
    case SC_FAULT_SATURATION:
        st |= MPRLS_ST_SATURATED;
        break;
    case SC_FAULT_NOT_POWERED:
        st &= (uint8_t)~MPRLS_ST_POWERED;
        break;
    default:
        break;
    }
    return st;
}

static void mprls_read(sim_mprls_t *s, uint8_t *out, size_t len)
{
    uint8_t bytes[4];
    uint32_t counts;
    size_t i;
    bytes[0] = mprls_status(s); /* may finish the conversion */
    counts = s->counts;         /* while busy: the previous (stale) result */
    bytes[1] = (uint8_t)(counts >> 16);
    bytes[2] = (uint8_t)(counts >> 8);
    bytes[3] = (uint8_t)counts;
    for (i = 0; i < len; ++i) {
        /* Past the 4 data bytes the device keeps sending 0xFF (released bus). */
        out[i] = (uint8_t)(out[i] & (i < 4u ? bytes[i] : 0xFFu));
    }
}

static void mprls_write(sim_mprls_t *s, const uint8_t *data, size_t len)
{
    if (len >= 1u && data[0] == MPRLS_CMD_MEASURE) {
        /* The sample is taken at the start of the conversion. */
        s->pending = sim_mprls_counts(s->p_cpa);
        s->start_us = emu_arm_micros();
        s->converting = 1;
    }
    /* Other bytes are accepted and ignored, as the sensor does. */
}

/* How the mux answers its address: OK, or the injected NACK / bus error. */
static int mux_answer(void)
{
    if (mux_fault == SC_FAULT_NACK) {
        return HAL_I2C_NACK_ADDR;
    }
    if (mux_fault == SC_FAULT_BUS_ERROR) {
        return HAL_I2C_BUS_ERROR;
    }
    return HAL_I2C_OK;
}

/* How the MPRLS address answers; on OK *mask holds the responding sensors. */
static int mprls_answer(uint8_t *mask)
{
    *mask = responding_sensors();
    if (*mask == 0u) {
        return HAL_I2C_NACK_ADDR;
    }
    if (bus_error(*mask)) {
        return HAL_I2C_BUS_ERROR;
    }
    return HAL_I2C_OK;
}

int hal_i2c_write(uint8_t addr7, const uint8_t *data, size_t len)
{
    uint8_t i;
    uint8_t mask;
    int rc;
    emu_arm_activity();
    if (addr7 == SIM_MUX_ADDR) {
        rc = mux_answer();
        if (rc != HAL_I2C_OK) {
            return rc;
        }
        if (len >= 1u) {
            /* The last byte written wins; bits 4..7 are not implemented. */
            mux_ctrl = (uint8_t)(data[len - 1u] & 0x0Fu);
        }
        return HAL_I2C_OK;
    }
    if (addr7 == SIM_MPRLS_ADDR) {
        rc = mprls_answer(&mask);
        if (rc != HAL_I2C_OK) {
            return rc;
        }
        for (i = 0; i < SIM_N_SENSORS; ++i) {
            if (mask & (1u << i)) {
                mprls_write(&sensors[i], data, len);
            }
        }
        return HAL_I2C_OK;
    }
    return HAL_I2C_NACK_ADDR;
}

int hal_i2c_read(uint8_t addr7, uint8_t *data, size_t len)
{
    size_t k;
    uint8_t i;
    uint8_t mask;
    int rc;
    emu_arm_activity();
    if (addr7 == SIM_MUX_ADDR) {
        rc = mux_answer();
        if (rc != HAL_I2C_OK) {
            return rc;
        }
        for (k = 0; k < len; ++k) {
            data[k] = mux_ctrl;
        }
        return HAL_I2C_OK;
    }
    if (addr7 == SIM_MPRLS_ADDR) {
        rc = mprls_answer(&mask);
        if (rc != HAL_I2C_OK) {
            return rc;
        }
        for (k = 0; k < len; ++k) {
            data[k] = 0xFFu; /* idle bus level; each device pulls bits low */
        }
        for (i = 0; i < SIM_N_SENSORS; ++i) {
            if (mask & (1u << i)) {
                mprls_read(&sensors[i], data, len);
            }
        }
        return HAL_I2C_OK;
    }
    return HAL_I2C_NACK_ADDR;
}

int hal_sim_set_pressure(uint8_t chamber, uint32_t p_cpa)
{
    if (chamber >= SIM_N_SENSORS) {
        return -2;
    }
    sensors[chamber].p_cpa = p_cpa;
    return 0;
}

int hal_sim_set_fault(uint8_t target, uint8_t fault)
{
    uint8_t i;
    if (fault > SC_FAULT_MAX) {
        return -2;
    }
    if (target == SC_FAULT_TARGET_ALL) {
        if (fault != SC_FAULT_NONE) {
            return -2;
        }
        mux_fault = SC_FAULT_NONE;
        for (i = 0; i < SIM_N_SENSORS; ++i) {
            sensors[i].fault = SC_FAULT_NONE;
        }
        return 0;
    }
    if (target == SC_FAULT_TARGET_MUX) {
        if (fault != SC_FAULT_NONE && fault != SC_FAULT_NACK && fault != SC_FAULT_BUS_ERROR) {
            return -2; /* the mux has no status byte */
        }
        mux_fault = fault;
        return 0;
    }
    if (target >= SIM_N_SENSORS) {
        return -2;
    }
    sensors[target].fault = fault;
    return 0;
}

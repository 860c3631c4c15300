/*
 * PCA9546A: a write stores the last byte's low nibble in the control
 * register (bit i connects channel i, several at once allowed); a read
 * returns it. A NACK-faulted mux answers nothing and connects nothing.
 * MPRLS: writing AA 00 00 starts a conversion (busy for conv_ms, the result
 * is the pressure at the start); a read returns status (0x40 powered,
 * 0x20 busy, 0x04 integrity, 0x01 saturation) then the 24-bit big-endian
 * counts of the last finished conversion (0 before the first). Several
 * connected responding sensors: the open-drain bus ANDs their bytes.
 */
#include "sim_bus.h"

#include "hal.h"
#include "sc_proto.h"

#define MUX_ADDR 0x70u
#define MPRLS_ADDR 0x18u
#define COUNTS_MIN 0x19999Aul
#define COUNTS_SPAN 0xCCCCCCul

typedef struct {
    uint32_t p_cpa;
    uint32_t counts;     /* last finished conversion */
    uint32_t pending;    /* counts of the running conversion */
    uint32_t start_ms;
    uint8_t converting;
    uint8_t fault;
} sim_mprls_t;

static sim_mprls_t sens[4];
static uint8_t mux_ctrl, mux_fault;
static uint32_t conv_ms = SIM_DEFAULT_CONV_MS;
static sim_bus_stats_t stats;

void sim_bus_reset(void)
{
    uint8_t i;
    for (i = 0; i < 4u; i++) {
        sens[i].p_cpa = SIM_DEFAULT_P_CPA;
        sens[i].counts = 0;
        sens[i].pending = 0;
        sens[i].start_ms = 0;
        sens[i].converting = 0;
        sens[i].fault = SC_FAULT_NONE;
    }
    mux_ctrl = 0;
    mux_fault = SC_FAULT_NONE;
    conv_ms = SIM_DEFAULT_CONV_MS;
    stats.writes = stats.reads = stats.conversions = 0;
    stats.mux_ctrl = 0;
}

void sim_bus_set_conv_ms(uint32_t ms)
{
    conv_ms = ms;
}

uint32_t sim_counts_from_cpa(uint32_t p_cpa)
{
    /* 25 psi = 17236892.5 cPa: counts = MIN + p * SPAN * 2 / 34473785 */
    uint64_t c = ((uint64_t)p_cpa * COUNTS_SPAN * 4u + 34473785u) / (2u * 34473785ull);
    c += COUNTS_MIN;
    return c > 0xFFFFFFu ? 0xFFFFFFul : (uint32_t)c;
}

int sim_bus_set_pressure(uint8_t chamber, uint32_t p_cpa)
{
    if (chamber >= 4u) {
        return -2;
    }
    sens[chamber].p_cpa = p_cpa;
    return 0;
}

int sim_bus_set_fault(uint8_t target, uint8_t fault)
{
    uint8_t i;
    if (fault > SC_FAULT_MAX) {
        return -2;
    }
    if (target == SC_FAULT_TARGET_ALL) {
        if (fault != SC_FAULT_NONE) {
            return -2;
        }
        for (i = 0; i < 4u; i++) {
            sens[i].fault = SC_FAULT_NONE;
        }
        mux_fault = SC_FAULT_NONE;
        return 0;
    }
    if (target == SC_FAULT_TARGET_MUX) {
        if (fault != SC_FAULT_NONE && fault != SC_FAULT_NACK && fault != SC_FAULT_BUS_ERROR) {
            return -2;
        }
        mux_fault = fault;
        return 0;
    }
    if (target >= 4u) {
        return -2;
    }
    sens[target].fault = fault;
    return 0;
}

const sim_bus_stats_t *sim_bus_stats(void)
{
    stats.mux_ctrl = mux_ctrl;
    return &stats;
}

/* Finishes a conversion whose time is up (not with BUSY_FOREVER). */
static void settle(sim_mprls_t *s, uint32_t now)
{
    if (s->converting && s->fault != SC_FAULT_BUSY_FOREVER &&
        (uint32_t)(now - s->start_ms) >= conv_ms) {
        s->converting = 0;
        s->counts = s->pending;
    }
}

static uint8_t status_of(const sim_mprls_t *s)
{
    uint8_t st = 0x40u;
    if (s->converting) {
        st |= 0x20u;
    }
    if (s->fault == SC_FAULT_INTEGRITY) {
        st |= 0x04u;
    }
    if (s->fault == SC_FAULT_SATURATION) {
        st |= 0x01u;
    }
    if (s->fault == SC_FAULT_NOT_POWERED) {
        st &= (uint8_t)~0x40u;
    }
    return st;
}

/* Channels connected now whose sensor answers; -1: a bus error. */
static int responders(void)
{
    uint8_t i, mask = 0;
    if (mux_fault == SC_FAULT_NACK || mux_fault == SC_FAULT_BUS_ERROR) {
        return 0;
    }
    for (i = 0; i < 4u; i++) {
        if (!(mux_ctrl & (1u << i))) {
            continue;
        }
        if (sens[i].fault == SC_FAULT_BUS_ERROR) {
            return -1;
        }
        if (sens[i].fault != SC_FAULT_NACK) {
            mask = (uint8_t)(mask | (1u << i));
        }
    }
    return mask;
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

/* How the MPRLS address answers; on OK *m holds the responding channels. */
static int mprls_answer(int *m)
{
    *m = responders();
    if (*m < 0) {
        return HAL_I2C_BUS_ERROR;
    }
    if (*m == 0) {
        return HAL_I2C_NACK_ADDR;
    }
    return HAL_I2C_OK;
}

int sim_bus_write(uint8_t addr7, const uint8_t *data, size_t len)
{
    stats.writes++;
    if (addr7 == MUX_ADDR) {
        int rc = mux_answer();
        if (rc != HAL_I2C_OK) {
            return rc;
        }
        if (len > 0u) {
            mux_ctrl = (uint8_t)(data[len - 1u] & 0x0Fu);
        }
        return HAL_I2C_OK;
    }
    if (addr7 == MPRLS_ADDR) {
        int m;
        uint8_t i;
        uint32_t now = hal_millis();
        int rc = mprls_answer(&m);
        if (rc != HAL_I2C_OK) {
            return rc;
        }
        for (i = 0; i < 4u; i++) {
            if (!(m & (1 << i))) {
                continue;
            }
            settle(&sens[i], now);
            if (len == 3u && data[0] == 0xAAu && data[1] == 0u && data[2] == 0u) {
                sens[i].converting = 1;
                sens[i].start_ms = now;
                sens[i].pending = sim_counts_from_cpa(sens[i].p_cpa);
                stats.conversions++;
            }
        }
        return HAL_I2C_OK;
    }
    return HAL_I2C_NACK_ADDR;
}

int sim_bus_read(uint8_t addr7, uint8_t *data, size_t len)
{
    size_t k;
    stats.reads++;
    if (addr7 == MUX_ADDR) {
        int rc = mux_answer();
        if (rc != HAL_I2C_OK) {
            return rc;
        }
        for (k = 0; k < len; k++) {
            data[k] = mux_ctrl;
        }
        return HAL_I2C_OK;
    }
    if (addr7 == MPRLS_ADDR) {
        int m;
        uint8_t i;
        uint32_t now = hal_millis();
        int rc = mprls_answer(&m);
        if (rc != HAL_I2C_OK) {
            return rc;
        }
        for (k = 0; k < len; k++) {
            data[k] = 0xFFu; /* released bus: wired-AND identity */
        }
        for (i = 0; i < 4u; i++) {
            uint8_t b[4];
            if (!(m & (1 << i))) {
                continue;
            }
            settle(&sens[i], now);
            b[0] = status_of(&sens[i]);
            b[1] = (uint8_t)(sens[i].counts >> 16);
            b[2] = (uint8_t)(sens[i].counts >> 8);
            b[3] = (uint8_t)sens[i].counts;
            for (k = 0; k < len && k < 4u; k++) {
                data[k] &= b[k];
            }
        }
        return HAL_I2C_OK;
    }
    return HAL_I2C_NACK_ADDR;
}

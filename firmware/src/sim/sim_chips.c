/* The simulated I2C switch + n MPRLS of every emulated board (see sim_chips.h). */
#include "sim_chips.h"

#include "app/pca9546a.h"

#define MUX_TARGET (1u << SIM_MAX_SENSORS)
#define COUNTS_MIN 0x19999Aul  /* 10 % of 2^24: 0 psi */
#define COUNTS_SPAN 0xCCCCCCul /* 80 % of 2^24: 0..25 psi */
/* 25 psi = 17236892.5 cPa, kept exact as 2x: the spec's full scale (SC_FULL_SCALE_CPA,
 * 25 psi rounded half up) doubled, minus 1. */
#define FULL_SCALE_2X_CPA (2ull * (uint64_t)SC_FULL_SCALE_CPA - 1ull)

static void sensor_power_on(sim_mprls_t *s)
{
    s->counts = 0;
    s->pending = 0;
    s->start = 0;
    s->converting = 0;
    s->cmd_len = 0;
    s->read_idx = 0;
}

void sim_chips_init(sim_chips_t *c, uint32_t conv_ticks)
{
    static const uint8_t ports4[4] = { 0, 1, 2, 3 };
    (void)sim_chips_init_n(c, conv_ticks, 4, ports4);
}

int sim_chips_init_n(sim_chips_t *c, uint32_t conv_ticks, uint8_t n, const uint8_t *port)
{
    uint8_t i, ports = SC_MUX_PORTS_PCA9546A;
    if (n < 3u || n > SIM_MAX_SENSORS) {
        return -2;
    }
    for (i = 0; i < n; i++) {
        if (port[i] >= SC_MUX_PORTS_PCA9546A) {
            ports = SC_MUX_PORTS_PCA9548A;
        }
    }
    if (n > SC_MUX_PORTS_PCA9546A) {
        ports = SC_MUX_PORTS_PCA9548A;
    }
    if (!pca9546a_map_valid(ports, port, n)) {
        return -2;
    }
    c->n_sensors = n;
    for (i = 0; i < SIM_MAX_SENSORS; i++) {
        sensor_power_on(&c->s[i]);
        c->s[i].p_cpa = SIM_DEFAULT_P_CPA;
        c->s[i].conversions = 0;
        c->s[i].fault = SC_FAULT_NONE;
        c->s[i].cmd[0] = c->s[i].cmd[1] = c->s[i].cmd[2] = 0;
        c->port[i] = i < n ? port[i] : 0u;
    }
    c->mux_ports = ports;
    c->conv_ticks = conv_ticks;
    c->mux_ctrl = 0;
    c->mux_fault = SC_FAULT_NONE;
    c->active = c->read = c->addr7 = c->targets = c->bus_error = 0;
    c->n_start = c->n_start_write = c->n_bytes = c->n_conv_started = 0;
    return 0;
}

uint32_t sim_chips_counts(uint32_t p_cpa)
{
    /* counts = MIN + p * SPAN / (25 psi), rounded half up: with the full scale
     * doubled, MIN + (4 p SPAN + FS2) / (2 FS2) */
    uint64_t c = ((uint64_t)p_cpa * COUNTS_SPAN * 4u + FULL_SCALE_2X_CPA) /
                 (2u * FULL_SCALE_2X_CPA);
    c += COUNTS_MIN;
    return c > 0xFFFFFFu ? 0xFFFFFFul : (uint32_t)c;
}

int sim_chips_set_pressure(sim_chips_t *c, uint8_t chamber, uint32_t p_cpa)
{
    if (chamber >= c->n_sensors) {
        return -2;
    }
    c->s[chamber].p_cpa = p_cpa;
    return 0;
}

int sim_chips_set_fault(sim_chips_t *c, uint8_t target, uint8_t fault)
{
    uint8_t i;
    if (fault > SC_FAULT_MAX) {
        return -2;
    }
    if (target == SC_FAULT_TARGET_ALL) {
        if (fault != SC_FAULT_NONE) {
            return -2;
        }
        for (i = 0; i < c->n_sensors; i++) {
            (void)sim_chips_set_fault(c, i, SC_FAULT_NONE);
        }
        c->mux_fault = SC_FAULT_NONE;
        return 0;
    }
    if (target == c->n_sensors) { /* the mux */
        if (fault != SC_FAULT_NONE && fault != SC_FAULT_NACK && fault != SC_FAULT_BUS_ERROR) {
            return -2; /* the mux has no status byte */
        }
        c->mux_fault = fault;
        return 0;
    }
    if (target >= c->n_sensors) {
        return -2;
    }
    if (c->s[target].fault == SC_FAULT_NACK && fault != SC_FAULT_NACK) {
        sensor_power_on(&c->s[target]); /* a reconnected chip comes up as after power-on */
    }
    c->s[target].fault = fault;
    return 0;
}

int sim_chips_set_mux(sim_chips_t *c, uint8_t ports, const uint8_t *port)
{
    uint8_t i;
    if (!pca9546a_map_valid(ports, port, c->n_sensors)) {
        return -2;
    }
    c->mux_ports = ports;
    for (i = 0; i < c->n_sensors; i++) {
        c->port[i] = port[i];
    }
    return 0;
}

/* Latches a conversion whose time is up (never with BUSY_FOREVER). */
static void settle(const sim_chips_t *c, sim_mprls_t *s, uint32_t now)
{
    if (s->converting && s->fault != SC_FAULT_BUSY_FOREVER &&
        (uint32_t)(now - s->start) >= c->conv_ticks) {
        s->converting = 0;
        s->counts = s->pending; /* the data registers change only now */
        s->conversions++;
    }
}

static uint8_t status_of(const sim_mprls_t *s)
{
    uint8_t st = SIM_MPRLS_POWERED;
    if (s->converting || s->fault == SC_FAULT_BUSY_FOREVER) {
        st |= SIM_MPRLS_BUSY;
    }
    if (s->fault == SC_FAULT_INTEGRITY) {
        st |= SIM_MPRLS_INTEGRITY;
    }
    if (s->fault == SC_FAULT_SATURATION) {
        st |= SIM_MPRLS_SATURATION;
    }
    if (s->fault == SC_FAULT_NOT_POWERED) {
        st &= (uint8_t)~SIM_MPRLS_POWERED;
    }
    return st;
}

int sim_chips_start(sim_chips_t *c, uint8_t addr7, uint8_t is_read, uint32_t now)
{
    uint8_t i;
    c->active = 0;
    c->targets = 0;
    c->bus_error = 0;
    c->addr7 = addr7;
    c->read = is_read ? 1u : 0u;
    c->n_start++;
    if (!is_read) {
        c->n_start_write++;
    }
    if (addr7 == SIM_MUX_ADDR) {
        if (c->mux_fault == SC_FAULT_NACK) {
            return 0;
        }
        c->bus_error = c->mux_fault == SC_FAULT_BUS_ERROR;
        c->targets = MUX_TARGET;
    } else if (addr7 == SIM_MPRLS_ADDR && c->mux_fault == SC_FAULT_NONE) {
        for (i = 0; i < c->n_sensors; i++) {
            sim_mprls_t *s = &c->s[i];
            if (!(c->mux_ctrl & (1u << c->port[i])) || s->fault == SC_FAULT_NACK) {
                continue;
            }
            if (s->fault == SC_FAULT_BUS_ERROR) {
                c->bus_error = 1;
            }
            settle(c, s, now);
            s->cmd_len = 0;
            s->read_idx = 0;
            c->targets = (uint16_t)(c->targets | (1u << i));
        }
    }
    c->active = c->targets != 0u;
    return c->active;
}

int sim_chips_write_byte(sim_chips_t *c, uint8_t byte, uint32_t now)
{
    uint8_t i;
    if (!c->active || c->read) {
        return 0;
    }
    c->n_bytes++;
    if (c->targets & MUX_TARGET) {
        /* a PCA9546A does not implement bits 4..7 */
        c->mux_ctrl = (uint8_t)(c->mux_ports == SC_MUX_PORTS_PCA9548A ? byte : byte & 0x0Fu);
        return 1;
    }
    for (i = 0; i < c->n_sensors; i++) {
        sim_mprls_t *s = &c->s[i];
        if (!(c->targets & (1u << i))) {
            continue;
        }
        settle(c, s, now);
        if (s->cmd_len < sizeof s->cmd) {
            s->cmd[s->cmd_len] = byte;
        }
        if (s->cmd_len < 255u) {
            s->cmd_len++;
        }
    }
    return 1;
}

uint8_t sim_chips_read_byte(sim_chips_t *c, uint32_t now)
{
    uint8_t i, v = 0xFFu; /* open-drain bus: released lines read high */
    if (!c->active || !c->read) {
        return v;
    }
    c->n_bytes++;
    if (c->targets & MUX_TARGET) {
        return c->mux_ctrl;
    }
    for (i = 0; i < c->n_sensors; i++) {
        sim_mprls_t *s = &c->s[i];
        uint8_t b;
        if (!(c->targets & (1u << i))) {
            continue;
        }
        settle(c, s, now);
        switch (s->read_idx) {
        case 0:
            b = status_of(s);
            break;
        case 1:
            b = (uint8_t)(s->counts >> 16);
            break;
        case 2:
            b = (uint8_t)(s->counts >> 8);
            break;
        case 3:
            b = (uint8_t)s->counts;
            break;
        default:
            b = 0xFFu;
            break;
        }
        if (s->read_idx < 255u) {
            s->read_idx++;
        }
        v &= b; /* several connected sensors: wired-AND, as on the real bus */
    }
    return v;
}

uint8_t sim_chips_stop(sim_chips_t *c, uint32_t now)
{
    uint8_t i, started = 0;
    if (c->active && !c->read && c->addr7 == SIM_MPRLS_ADDR) {
        for (i = 0; i < c->n_sensors; i++) {
            sim_mprls_t *s = &c->s[i];
            if (!(c->targets & (1u << i))) {
                continue;
            }
            settle(c, s, now);
            /* the measurement command; the sample is taken at its start */
            if (s->cmd_len == 3u && s->cmd[0] == 0xAAu && s->cmd[1] == 0u && s->cmd[2] == 0u) {
                s->converting = 1;
                s->start = now;
                s->pending = sim_chips_counts(s->p_cpa);
                c->n_conv_started++;
                started = (uint8_t)(started | (1u << i));
            }
        }
    }
    c->active = 0;
    c->targets = 0;
    c->bus_error = 0;
    return started;
}

/* START at one instant: the whole transaction's answer. */
static int start_whole(sim_chips_t *c, uint8_t addr7, uint8_t is_read, uint32_t now)
{
    if (!sim_chips_start(c, addr7, is_read, now)) {
        (void)sim_chips_stop(c, now);
        return SIM_I2C_NACK_ADDR;
    }
    if (c->bus_error) {
        (void)sim_chips_stop(c, now);
        return SIM_I2C_BUS_ERROR;
    }
    return SIM_I2C_OK;
}

int sim_chips_write(sim_chips_t *c, uint8_t addr7, const uint8_t *data, size_t len,
                    uint32_t now)
{
    size_t k;
    int rc = start_whole(c, addr7, 0, now);
    if (rc != SIM_I2C_OK) {
        return rc;
    }
    for (k = 0; k < len; k++) {
        (void)sim_chips_write_byte(c, data[k], now);
    }
    (void)sim_chips_stop(c, now);
    return SIM_I2C_OK;
}

int sim_chips_read(sim_chips_t *c, uint8_t addr7, uint8_t *data, size_t len, uint32_t now)
{
    size_t k;
    int rc = start_whole(c, addr7, 1, now);
    if (rc != SIM_I2C_OK) {
        return rc;
    }
    for (k = 0; k < len; k++) {
        data[k] = sim_chips_read_byte(c, now);
    }
    (void)sim_chips_stop(c, now);
    return SIM_I2C_OK;
}

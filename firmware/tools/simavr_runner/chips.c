/* Emulated PCA9546A + 4 x MPRLS (see chips.h for what is modelled). */
#include "chips.h"

#include <string.h>

/* 25 psi in centipascal is 17,236,892.5: work in half-centipascal so the
 * transfer function stays an exact integer ratio. */
#define FS_HALF_CPA 34473785ULL

void chips_init(chips_t *c, uint64_t conv_cycles)
{
    unsigned i;
    memset(c, 0, sizeof(*c));
    c->conv_cycles = conv_cycles;
    for (i = 0; i < 4u; i++) {
        c->s[i].p_cpa = CHIPS_BOOT_P_CPA; /* the firmware's automatic tare sees air */
    }
}

uint32_t chips_counts_from_cpa(uint32_t p_cpa)
{
    uint64_t span = MPRLS_COUNTS_MAX - MPRLS_COUNTS_MIN;
    uint64_t num = (uint64_t)p_cpa * 2u * span;
    uint64_t counts = MPRLS_COUNTS_MIN + (num + FS_HALF_CPA / 2u) / FS_HALF_CPA;
    if (counts > 0xFFFFFFu)
        counts = 0xFFFFFFu;
    return (uint32_t)counts;
}

/* Finish a conversion whose time is over. */
static void settle(chips_mprls_t *s, uint64_t now)
{
    if (s->converting && s->fault != CHIPS_FAULT_BUSY && now >= s->busy_until) {
        s->converting = 0;
        s->counts = chips_counts_from_cpa(s->p_cpa);
        s->conversions++;
    }
}

static int busy(const chips_mprls_t *s)
{
    return s->fault == CHIPS_FAULT_BUSY || s->converting;
}

static uint8_t status_of(const chips_mprls_t *s)
{
    uint8_t st = MPRLS_STATUS_POWERED;
    if (busy(s))
        st |= MPRLS_STATUS_BUSY;
    if (s->fault == CHIPS_FAULT_INTEGRITY)
        st |= MPRLS_STATUS_INTEGRITY;
    if (s->fault == CHIPS_FAULT_SATURATION)
        st |= MPRLS_STATUS_SATURATION;
    if (s->fault == CHIPS_FAULT_NOT_POWERED)
        st &= (uint8_t)~MPRLS_STATUS_POWERED;
    return st;
}

int chips_start(chips_t *c, uint8_t addr8, uint64_t now)
{
    unsigned i;
    c->active = 0;
    c->targets = 0;
    c->bus_error = 0;
    c->addr7 = (uint8_t)(addr8 >> 1);
    c->read = (uint8_t)(addr8 & 1u);
    c->n_start++;
    if (!c->read)
        c->n_start_write++;
    if (c->addr7 == CHIPS_MUX_ADDR) {
        if (c->mux_fault == CHIPS_FAULT_NACK)
            return 0;
        c->bus_error = c->mux_fault == CHIPS_FAULT_BUS_ERROR;
        c->targets = 1u << CHIPS_N;
    } else if (c->addr7 == CHIPS_MPRLS_ADDR) {
        for (i = 0; i < CHIPS_N; i++) {
            chips_mprls_t *s = &c->s[i];
            if (!(c->mux_ctrl & (1u << i)) || s->fault == CHIPS_FAULT_NACK)
                continue;
            if (s->fault == CHIPS_FAULT_BUS_ERROR)
                c->bus_error = 1;
            settle(s, now);
            s->cmd_len = 0;
            s->read_idx = 0;
            c->targets |= (uint8_t)(1u << i);
        }
    }
    c->active = c->targets != 0;
    return c->active;
}

int chips_write(chips_t *c, uint8_t byte, uint64_t now)
{
    unsigned i;
    if (!c->active || c->read)
        return 0;
    c->n_bytes++;
    if (c->targets & (1u << CHIPS_N)) {
        c->mux_ctrl = byte & 0x0Fu;
        return 1;
    }
    for (i = 0; i < CHIPS_N; i++) {
        chips_mprls_t *s = &c->s[i];
        if (!(c->targets & (1u << i)))
            continue;
        settle(s, now);
        if (s->cmd_len < sizeof(s->cmd))
            s->cmd[s->cmd_len] = byte;
        if (s->cmd_len < 255u)
            s->cmd_len++;
    }
    return 1;
}

uint8_t chips_read(chips_t *c, uint64_t now)
{
    unsigned i;
    uint8_t v = 0xFF; /* open-drain bus: released lines read high */
    if (!c->active || !c->read)
        return v;
    c->n_bytes++;
    if (c->targets & (1u << CHIPS_N))
        return c->mux_ctrl;
    for (i = 0; i < CHIPS_N; i++) {
        chips_mprls_t *s = &c->s[i];
        uint8_t b;
        if (!(c->targets & (1u << i)))
            continue;
        settle(s, now);
        switch (s->read_idx) {
        case 0: b = status_of(s); break;
        case 1: b = (uint8_t)(s->counts >> 16); break;
        case 2: b = (uint8_t)(s->counts >> 8); break;
        case 3: b = (uint8_t)s->counts; break;
        default: b = 0xFF; break;
        }
        if (s->read_idx < 255u)
            s->read_idx++;
        v &= b; /* several enabled ports: wired-AND, as on the real bus */
    }
    return v;
}

uint8_t chips_stop(chips_t *c, uint64_t now)
{
    unsigned i;
    uint8_t started = 0;
    if (c->active && !c->read && c->addr7 == CHIPS_MPRLS_ADDR) {
        for (i = 0; i < CHIPS_N; i++) {
            chips_mprls_t *s = &c->s[i];
            if (!(c->targets & (1u << i)))
                continue;
            settle(s, now);
            /* Output measurement command; ignored while busy. */
            if (s->cmd_len == 3 && s->cmd[0] == 0xAA && s->cmd[1] == 0x00 &&
                s->cmd[2] == 0x00 && !busy(s)) {
                s->converting = 1;
                s->busy_until = now + c->conv_cycles;
                started |= (uint8_t)(1u << i);
            }
        }
    }
    c->active = 0;
    c->targets = 0;
    c->bus_error = 0;
    return started;
}

int chips_set_pressure(chips_t *c, unsigned chamber, uint32_t p_cpa)
{
    if (chamber >= CHIPS_N)
        return -1;
    c->s[chamber].p_cpa = p_cpa;
    return 0;
}

int chips_set_fault(chips_t *c, unsigned target, unsigned fault)
{
    unsigned i;
    if (target == CHIPS_TARGET_ALL) {
        if (fault != CHIPS_FAULT_NONE)
            return -1;
        c->mux_fault = CHIPS_FAULT_NONE;
        for (i = 0; i < CHIPS_N; i++)
            chips_set_fault(c, i, CHIPS_FAULT_NONE);
        return 0;
    }
    if (target == CHIPS_TARGET_MUX) {
        if (fault != CHIPS_FAULT_NONE && fault != CHIPS_FAULT_NACK &&
            fault != CHIPS_FAULT_BUS_ERROR)
            return -1;
        c->mux_fault = (uint8_t)fault;
        return 0;
    }
    if (target >= CHIPS_N || fault > CHIPS_FAULT_MAX)
        return -1;
    if (c->s[target].fault == CHIPS_FAULT_NACK && fault != CHIPS_FAULT_NACK) {
        /* a reconnected chip comes up as after power-on */
        c->s[target].converting = 0;
        c->s[target].counts = 0;
    }
    c->s[target].fault = (uint8_t)fault;
    return 0;
}

/*
 * Emulated I2C chips of the cup board for the simavr runner: a PCA9546A
 * 1-to-4 I2C mux at 0x70 and four Honeywell MPRLS pressure sensors, all at
 * 0x18, one behind each mux port. Pure C, no simavr types: the bus model is
 * driven by the runner's TWI glue (runner.c) and by the host-side unit test.
 *
 * Facts modelled (../shared/REFERENCE.md, MPRLS and PCA9546A datasheets):
 *  - mux: writing a byte sets the control register (bit i enables port i,
 *    several may be enabled); reading returns it; power-on value 0.
 *  - MPRLS: write 0xAA 0x00 0x00 starts a conversion (busy for
 *    CHIPS_CONV_CYCLES); commands while busy are ignored; a read returns the
 *    status byte (0x40 powered, 0x20 busy, 0x04 memory integrity error,
 *    0x01 math saturation) then the 24-bit big-endian counts of the last
 *    completed conversion (stale while busy, as on the chip).
 *  - transfer function: counts = 10 % .. 90 % of 2^24 for 0 .. 25 psi.
 *  - absent devices (and disabled mux ports) do not ACK their address.
 *  - a bus error is raised by the runner's TWI glue (it forces the TWI status
 *    register to 0x00, "bus error", while `bus_error` is set).
 */
#ifndef SMARTCUP_SIMAVR_CHIPS_H
#define SMARTCUP_SIMAVR_CHIPS_H

#include <stdint.h>

#define CHIPS_MUX_ADDR 0x70
#define CHIPS_MPRLS_ADDR 0x18
#define CHIPS_N 4

/* Fault kinds, numbered as SET_FAULT in docs/protocol.md (SC_FAULT_*). */
#define CHIPS_FAULT_NONE 0
#define CHIPS_FAULT_NACK 1        /* device absent: its address is NACKed */
#define CHIPS_FAULT_BUSY 2        /* MPRLS: busy forever (0x20 never clears) */
#define CHIPS_FAULT_INTEGRITY 3   /* MPRLS: memory integrity error bit 0x04 */
#define CHIPS_FAULT_SATURATION 4  /* MPRLS: math saturation bit 0x01 */
#define CHIPS_FAULT_NOT_POWERED 5 /* MPRLS: powered bit 0x40 clear */
#define CHIPS_FAULT_BUS_ERROR 6   /* every transaction with it: TWI bus error */
#define CHIPS_FAULT_MAX 6

#define CHIPS_TARGET_MUX 4
#define CHIPS_TARGET_ALL 0xFF /* with CHIPS_FAULT_NONE: clear every fault */

#define MPRLS_STATUS_POWERED 0x40
#define MPRLS_STATUS_BUSY 0x20
#define MPRLS_STATUS_INTEGRITY 0x04
#define MPRLS_STATUS_SATURATION 0x01

#define MPRLS_COUNTS_MIN 0x19999AUL /* 10 % of 2^24: 0 psi */
#define MPRLS_COUNTS_MAX 0xE66666UL /* 90 % of 2^24: 25 psi */

typedef struct {
    uint32_t p_cpa;          /* pressure applied to the port, centipascal */
    uint32_t counts;         /* output register (last completed conversion) */
    uint64_t busy_until;     /* cycle at which the running conversion ends */
    uint8_t converting;      /* a conversion was started and not latched */
    uint8_t cmd[3];          /* command bytes of the current write */
    uint8_t cmd_len;
    uint8_t read_idx;        /* byte index of the current read */
    uint8_t fault;
    uint32_t conversions;    /* completed conversions (diagnostics) */
} chips_mprls_t;

typedef struct {
    uint8_t mux_ctrl;
    uint8_t mux_fault;
    chips_mprls_t s[CHIPS_N];
    uint64_t conv_cycles;    /* conversion time in CPU cycles */
    /* current transaction */
    uint8_t active;          /* a device ACKed the address */
    uint8_t addr7;
    uint8_t read;
    uint8_t targets;         /* bit i: sensor i addressed; bit 4: mux */
    uint8_t bus_error;       /* the addressed device has CHIPS_FAULT_BUS_ERROR */
    /* bus statistics */
    uint32_t n_start, n_start_write, n_bytes;
} chips_t;

void chips_init(chips_t *c, uint64_t conv_cycles);
/* Counts for a pressure (datasheet transfer function, rounded to nearest,
 * clamped to the 24-bit register). */
/* Pressure of every port after chips_init(): one standard atmosphere, as the
 * other emulated boards' chips. */
#define CHIPS_BOOT_P_CPA 10132500u

uint32_t chips_counts_from_cpa(uint32_t p_cpa);
/* Bus events; `now` is the CPU cycle. Return 1 for ACK, 0 for NACK. */
int chips_start(chips_t *c, uint8_t addr8, uint64_t now);
int chips_write(chips_t *c, uint8_t byte, uint64_t now);
uint8_t chips_read(chips_t *c, uint64_t now);
/* Returns a mask of the sensors that started a conversion at this STOP. */
uint8_t chips_stop(chips_t *c, uint64_t now);
/* Host controls. Return 0, or -1 for a bad argument. */
int chips_set_pressure(chips_t *c, unsigned chamber, uint32_t p_cpa);
int chips_set_fault(chips_t *c, unsigned target, unsigned fault);

#endif

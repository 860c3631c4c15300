/*
 * The simulated sensor chips of every emulated board: an I2C switch at 0x70
 * (a PCA9546A, 4 ports, or a PCA9548A, 8 ports) and one Honeywell MPRLS at 0x18
 * per chamber, n chambers (3..8; 4 after sim_chips_init), chamber i's on the port
 * given at init (any distinct ports, sim_chips_set_mux), at the byte level, with the
 * faults of SET_FAULT (docs/protocol.md): targets 0..n-1 the MPRLS of chamber i,
 * target n the switch.
 * One implementation for the host port (ports/host/sim_bus.c), the emu-arm
 * port (ports/emu_arm/sim_i2c.c) and the simavr runner (tools/simavr_runner):
 * each owns a sim_chips_t and feeds it its own clock. C99, no allocation, no
 * platform headers.
 *
 * Time is the caller's: `now` in ticks of any unit (ms on the host port, us on
 * emu-arm, CPU cycles in the simavr runner), uint32 and wrapping; only
 * differences are used, so a conversion may span the wrap.
 *
 * PCA9546A / PCA9548A: writing a byte sets the control register to its low
 *   nibble (PCA9546A: bits 4..7 are not implemented) or to the whole byte
 *   (PCA9548A); bit p connects port p, several at once allowed; the last byte
 *   of a write wins; a read returns the register; power-on value 0. With the NACK fault
 *   it does not ACK its address; with BUS_ERROR every transaction with it is a
 *   bus error. A faulted mux connects nothing.
 * MPRLS (on every connected channel): a write of exactly AA 00 00 starts a
 *   conversion at the STOP (again while one runs: it restarts) sampling the
 *   pressure at that moment; it stays busy for conv_ticks. A read returns the
 *   status byte (0x40 powered, 0x20 busy, 0x04 integrity, 0x01 saturation),
 *   then the 24-bit big-endian counts of the last finished conversion (0 before
 *   the first; the previous result while busy), then 0xFF. Several connected
 *   answering sensors: the open-drain bus ANDs their bytes. Faults: NACK
 *   (absent; comes back as after power-on), BUSY_FOREVER, INTEGRITY,
 *   SATURATION, NOT_POWERED (status bits), BUS_ERROR (any transaction that
 *   addresses it is a bus error).
 */
#ifndef SMARTCUP_SIM_CHIPS_H
#define SMARTCUP_SIM_CHIPS_H

#include <stddef.h>
#include <stdint.h>

#include "app/sc_proto.h" /* SC_FAULT_*: the fault targets and kinds */

#ifdef __cplusplus
extern "C" {
#endif

#define SIM_MUX_ADDR 0x70u
#define SIM_MPRLS_ADDR 0x18u
#define SIM_MAX_SENSORS 8u /* the ports of a PCA9548A */
#define SIM_DEFAULT_P_CPA 10132500u /* every chamber after init: one standard atmosphere */

/* MPRLS status bits (datasheet). */
#define SIM_MPRLS_POWERED 0x40u
#define SIM_MPRLS_BUSY 0x20u
#define SIM_MPRLS_INTEGRITY 0x04u
#define SIM_MPRLS_SATURATION 0x01u

/* Results of a whole transaction; the same numbers as HAL_I2C_* of hal.h. */
#define SIM_I2C_OK 0
#define SIM_I2C_NACK_ADDR 1
#define SIM_I2C_BUS_ERROR 3

typedef struct {
    uint32_t p_cpa;       /* pressure applied (absolute, cPa) */
    uint32_t counts;      /* output register: the last finished conversion */
    uint32_t pending;     /* counts of the running conversion */
    uint32_t start;       /* tick the running conversion started */
    uint32_t conversions; /* finished conversions (diagnostics) */
    uint8_t converting;   /* a conversion was started and not yet latched */
    uint8_t fault;        /* SC_FAULT_* */
    uint8_t cmd[3];       /* command bytes of the current write */
    uint8_t cmd_len;      /* bytes written in the current write (saturates at 255) */
    uint8_t read_idx;     /* byte index of the current read */
} sim_mprls_t;

typedef struct {
    sim_mprls_t s[SIM_MAX_SENSORS];
    uint8_t n_sensors;    /* chambers: sensors s[0..n_sensors-1] */
    uint32_t conv_ticks;  /* conversion time */
    uint8_t mux_ctrl;
    uint8_t mux_fault;    /* SC_FAULT_NONE, _NACK or _BUS_ERROR */
    uint8_t mux_ports;    /* 4: PCA9546A, 8: PCA9548A */
    uint8_t port[SIM_MAX_SENSORS]; /* mux port of chamber i's MPRLS */
    /* the transaction in progress */
    uint8_t active;       /* a device ACKed the address */
    uint8_t read;         /* 1: a read transaction */
    uint8_t addr7;
    uint16_t targets;     /* bit i: sensor i addressed; bit SIM_MAX_SENSORS: the mux */
    uint8_t bus_error;    /* the addressed device has the BUS_ERROR fault */
    /* statistics */
    uint32_t n_start;       /* START conditions (any address) */
    uint32_t n_start_write; /* of which write transactions */
    uint32_t n_bytes;       /* data bytes exchanged with an ACKing device */
    uint32_t n_conv_started;
} sim_chips_t;

/* Power-on state of the paper's cup: 4 chambers on ports 0..3 of a PCA9546A, every
 * chamber at SIM_DEFAULT_P_CPA, no faults. */
void sim_chips_init(sim_chips_t *c, uint32_t conv_ticks);
/* Power-on state of an n-chamber cup (3..SIM_MAX_SENSORS), chamber i's MPRLS on port
 * port[i] (distinct, each < 8) of a PCA9546A if n <= 4 and every port is below 4,
 * else of a PCA9548A. 0, or -2 (c unchanged) for n or ports out of range. */
int sim_chips_init_n(sim_chips_t *c, uint32_t conv_ticks, uint8_t n, const uint8_t *port);
/* Datasheet transfer function: 0x19999A + p * 0xCCCCCC / 25 psi, rounded half
 * up, clamped to 0xFFFFFF. Python: smartcup.sensors.cpa_to_counts. */
uint32_t sim_chips_counts(uint32_t p_cpa);
/* 0, or -2 for a chamber >= n_sensors. */
int sim_chips_set_pressure(sim_chips_t *c, uint8_t chamber, uint32_t p_cpa);
/* 0, or -2 for a pair SET_FAULT refuses (docs/protocol.md). */
int sim_chips_set_fault(sim_chips_t *c, uint8_t target, uint8_t fault);
/* The switch (ports 4: PCA9546A, 8: PCA9548A) and the port of each of the n_sensors
 * chambers' MPRLS (distinct, each < ports): 0, or -2 (nothing changed). */
int sim_chips_set_mux(sim_chips_t *c, uint8_t ports, const uint8_t *port);

/* ---- byte level: the bus events of one transaction -------------------------
 * START with a 7-bit address: 1 if a device ACKs (then c->bus_error says
 * whether the transaction is a bus error), 0 if NACKed. */
int sim_chips_start(sim_chips_t *c, uint8_t addr7, uint8_t is_read, uint32_t now);
/* A data byte from the master: 1 if ACKed. */
int sim_chips_write_byte(sim_chips_t *c, uint8_t byte, uint32_t now);
/* A data byte to the master (0xFF: released bus). */
uint8_t sim_chips_read_byte(sim_chips_t *c, uint32_t now);
/* STOP: runs a complete MPRLS command; returns the mask of the sensors that
 * started a conversion. */
uint8_t sim_chips_stop(sim_chips_t *c, uint32_t now);

/* ---- whole transactions (START, bytes, STOP at one instant) ---------------
 * SIM_I2C_OK, SIM_I2C_NACK_ADDR, or SIM_I2C_BUS_ERROR (no byte transferred). */
int sim_chips_write(sim_chips_t *c, uint8_t addr7, const uint8_t *data, size_t len,
                    uint32_t now);
int sim_chips_read(sim_chips_t *c, uint8_t addr7, uint8_t *data, size_t len, uint32_t now);

#ifdef __cplusplus
}
#endif

#endif /* SMARTCUP_SIM_CHIPS_H */

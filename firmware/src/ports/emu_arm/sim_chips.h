/*
 * Simulated I2C chips of the emu-arm board: a PCA9546A 1-to-4 mux at 0x70
 * and one Honeywell MPRLS at 0x18 behind each of its four channels. They
 * implement hal_i2c_write()/hal_i2c_read() at the byte level so the real
 * drivers in src/app/ run unchanged. Host control: hal_sim_set_pressure(),
 * hal_sim_set_fault() (reached through the protocol's SET_SIM_PRESSURE and
 * SET_FAULT commands).
 */
#ifndef EMU_ARM_SIM_CHIPS_H
#define EMU_ARM_SIM_CHIPS_H

#include <stdint.h>

#define SIM_MUX_ADDR 0x70u
#define SIM_MPRLS_ADDR 0x18u
#define SIM_N_SENSORS 4u

/* hal_sim_set_fault() targets and fault kinds: SC_FAULT_* of
 * src/app/sc_proto.h (docs/protocol.md, SET_FAULT). */
#include "app/sc_proto.h"

/* MPRLS status bits (datasheet). */
#define MPRLS_ST_POWERED 0x40u
#define MPRLS_ST_BUSY 0x20u
#define MPRLS_ST_MEMORY 0x04u
#define MPRLS_ST_SATURATED 0x01u

/* Conversion time modelled after the datasheet's 5 ms maximum. */
#define SIM_MPRLS_CONVERSION_US 5000u

/* The datasheet transfer function (10 %..90 % of 2^24 over 0..25 psi). */
uint32_t sim_mprls_counts(uint32_t p_cpa);

/* Microseconds since reset (board.c), wraps at 2^32. */
uint32_t emu_arm_micros(void);
/* Marks bus traffic: keeps the 1 ms wake-up tick running (board.c). */
void emu_arm_activity(void);

#endif /* EMU_ARM_SIM_CHIPS_H */

/*
 * Status word (uint16) of every sensor cycle. GENERATED from
 * codegen/protocol.toml by `python -m smartcup.codegen.render_protocol`: edit the
 * spec, not this file. Text stream: the status word as 4 lower-case hex digits;
 * binary records: at SC_RECORD_OFF_STATUS.
 *
 * Bits 0..3: chamber i (serial field i) is NOT fresh/valid this cycle; its
 * pressure prints "nan" and both angles print "nan". The other bits say why
 * (union over chambers) or qualify the angles; bit 15 qualifies the tare.
 */
#ifndef SMARTCUP_SC_STATUS_H
#define SMARTCUP_SC_STATUS_H

#define SC_ST_CH0_INVALID 0x0001u /* chamber 0 not fresh/valid this cycle */
#define SC_ST_CH1_INVALID 0x0002u /* chamber 1 not fresh/valid this cycle */
#define SC_ST_CH2_INVALID 0x0004u /* chamber 2 not fresh/valid this cycle */
#define SC_ST_CH3_INVALID 0x0008u /* chamber 3 not fresh/valid this cycle */
#define SC_ST_MUX_NACK 0x0010u /* PCA9546A select failed (NACK/bus error) */
#define SC_ST_SENSOR_NACK 0x0020u /* MPRLS did not ACK / bus error */
#define SC_ST_BUSY_TIMEOUT 0x0040u /* MPRLS still busy 20 ms after start */
#define SC_ST_INTEGRITY 0x0080u /* MPRLS status 0x04 or reserved bits set */
#define SC_ST_SATURATION 0x0100u /* MPRLS status 0x01 (math saturation) */
#define SC_ST_NOT_POWERED 0x0200u /* MPRLS status 0x40 clear */
#define SC_ST_OUT_OF_RANGE 0x0400u /* counts outside 0x19999A..0xE66666 */
#define SC_ST_NOT_TARED 0x0800u /* no tare yet: angles not computed */
#define SC_ST_CLAMPED 0x1000u /* some |gauge| > FULL_SCALE_CPA, clamped */
#define SC_ST_DEADBAND 0x2000u /* eq. 1 inside the dead-band: no angle */
#define SC_ST_NO_ANGLE 0x4000u /* no angles this cycle */
#define SC_ST_AUTO_TARE 0x8000u /* the tare in force was taken automatically at boot */
#define SC_ST_CH_INVALID_MASK 0x000Fu
#define SC_NO_ANGLE_CDEG 0xFFFFu

#endif /* SMARTCUP_SC_STATUS_H */

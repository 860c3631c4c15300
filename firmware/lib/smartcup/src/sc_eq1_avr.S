/*
 * sc_deadband_avr (AVR), eq. 1's dead-band compare used by sc_eq1.c on AVR; C prototype
 * in sc_kernels.h: returns 1 if vx^2 + vy^2 < db^2 exactly, else 0, for any int32 vx,
 * vy and uint32 db. avr-gcc ABI: vx in r22..r25, vy in r18..r21, db in r14..r17, the
 * result in r24; r2-r17 and r28-r29 saved, r1 zero on return.
 *
 * Each square is the exact 64-bit product x * x of a 32-bit magnitude x (|vx|, |vy| as
 * uint32, so INT32_MIN gives 2^31; db as is), by 32 steps of shift-and-add: the
 * product H:L (8 bytes, L = the low 4) starts as H = 0, L = x; a step adds x to H
 * when bit 0 of L is set (the carry out kept) and shifts carry:H:L right by one bit.
 * After 32 steps every bit of the multiplier has left L and H:L = x * x (the
 * schoolbook sum of x << i over the set bits i, low bits first). S = |vx|^2 + |vy|^2
 * < 2 * 2^62 = 2^63 fits 8 bytes without overflow; db^2 < 2^64 does too. The compare
 * S < db^2 is one 8-byte subtract chain (CP/CPC): its final carry is the result.
 * Pre-check, exact: |vy| >= db or |vx| >= db gives vx^2 + vy^2 >= db^2, not inside
 * (returned before any square; so db = 0 is never inside), the square routine's entry
 * for |vx|, |vy| compares each magnitude with db and reports it in T.
 *
 * Registers: S = r2..r9, vx kept in r10..r13 while |vy|^2 is formed; the square
 * routine takes x in r18..r21, returns x * x in r18..r25 (r18 the lowest byte), uses
 * r26, r27, r30, r31 (x) and r0 (the step count).
 */

#if defined(__AVR__)
#include "sc_asm_avr.h" /* sc_avr_func, sc_avr_push, sc_avr_pop, sc_avr_neg32 */

	sc_avr_func sc_deadband_avr
	sc_avr_push r2, r3, r4, r5, r6, r7, r8, r9, r10, r11, r12, r13
	movw r10, r22	/* vx kept */
	movw r12, r24
	rcall 10f	/* |vy|^2 */
	brts 20f	/* |vy| >= db: not inside */
	movw r2, r18	/* S = |vy|^2 */
	movw r4, r20
	movw r6, r22
	movw r8, r24
	movw r18, r10	/* |vx|^2 */
	movw r20, r12
	rcall 10f
	brts 20f	/* |vx| >= db: not inside */
	add r2, r18	/* S += |vx|^2 (< 2^63: no carry out) */
	adc r3, r19
	adc r4, r20
	adc r5, r21
	adc r6, r22
	adc r7, r23
	adc r8, r24
	adc r9, r25
	movw r18, r14	/* db^2 */
	movw r20, r16
	rcall 11f
	cp r2, r18	/* C = S < db^2 */
	cpc r3, r19
	cpc r4, r20
	cpc r5, r21
	cpc r6, r22
	cpc r7, r23
	cpc r8, r24
	cpc r9, r25
20:	/* from a pre-check: C = 0 */
	clr r24	/* EOR leaves C */
	rol r24
	sc_avr_pop r2, r3, r4, r5, r6, r7, r8, r9, r10, r11, r12, r13
	ret

10:	/* x = |r18..r21| (two's complement negation; 0x80000000 stays, = 2^31 unsigned);
	 * x >= db: T = 1 and C = 0, no square; else T = 0 and x * x */
	clt
	sbrs r21, 7
	rjmp 14f
	sc_avr_neg32 r18, r19, r20, r21
14:
	cp r18, r14
	cpc r19, r15
	cpc r20, r16
	cpc r21, r17
	brcs 11f
	set
	ret
11:	/* r18..r25 = x * x, x = r18..r21 */
	movw r26, r18	/* x */
	movw r30, r20
	ldi r22, 32
	mov r0, r22	/* 32 steps */
	clr r22	/* H = 0 */
	clr r23
	movw r24, r22
12:
	clc
	sbrs r18, 0
	rjmp 13f
	add r22, r26	/* H += x, carry out kept for the shift */
	adc r23, r27
	adc r24, r30
	adc r25, r31
13:
	ror r25	/* carry:H:L >>= 1 */
	ror r24
	ror r23
	ror r22
	ror r21
	ror r20
	ror r19
	ror r18
	dec r0
	brne 12b
	ret
	.size sc_deadband_avr, . - sc_deadband_avr

#endif /* __AVR__ */
#if defined(__ELF__) && defined(__linux__)
	.section .note.GNU-stack, "", %progbits /* a host build: no executable stack */
#endif

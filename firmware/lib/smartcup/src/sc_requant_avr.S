/*
 * sc_requant_avr (AVR), the requantisation kernel selected by sc_kernels.h; C prototype
 * there (sc_requant_fn): out[j] = clamp(rshift_round(acc[j] * m[j], s[j]), 0, 32767)
 * for j < n, acc and out in RAM, m and s in flash (SC_PROGMEM). avr-gcc ABI: acc in
 * r24:r25, m in r22:r23, s in r20:r21, n in r18:r19, out in r16:r17; r2-r17 and r28-r29
 * saved, r1 zero on return.
 *
 * For t = acc[j], the format's multiplier 2^14 <= m < 2^15 (docs/fixed-point.md; the
 * export never writes others: m is read as its low 16 bits, exact for any
 * 0 <= m < 2^16) and any shift s = 0..255, with P = t * m:
 *   t < 0:  t * m + 2^(s-1) <= 2^(s-1) - m < 2^s, so the reference's floor is <= 0
 *           (s == 0: t * m < 0): ReLU gives 0. (t == 0 gives P = 0 below: 0.)
 *   t >= 0: 0 <= P < 2^31 * 2^16 = 2^47, six bytes (eight 8x8 MULs, every partial
 *           sum <= P, so nothing carries out of byte 5). With X = floor(P / 2^(s-1))
 *           for s >= 1 and X = 2P for s == 0 (2P < 2^48),
 *             floor((P + 2^(s-1)) / 2^s) = floor((X + 1) / 2)
 *           (floor((y + 1) / 2) = floor((floor(y) + 1) / 2) for real y = P / 2^(s-1)),
 *           and for s == 0 floor((2P + 1) / 2) = P, the reference's v. X is P shifted
 *           right by e = s - 1: whole bytes while e >= 8 (two at a time while e >= 16;
 *           zeros shifted in; any e up to 254 ends with the right X, 0 once e >= 47),
 *           then e < 8 bits (for e = 6, 7: left by 8 - e into byte 3, and bytes 1..3
 *           taken: the same floor, (B << (8 - e)) >> 8 = B >> e). The result is
 *           above 32767 iff X + 1 >= 2^16: iff bytes 3..5 are nonzero before the bit
 *           shift (X >= 2^24 >> 7), byte 2 after it, or X + 1 == 2^16 (bit 15 of
 *           (X + 1) >> 1, the carry rotated in): then 32767.
 *
 * The sign byte of t is read first (LDD): for t < 0 the other bytes, m[j] and s[j]
 * are not read, their pointers only advanced.
 *
 * Registers: t = r8..r11, m = r12:r13, P = r4..r7 (bytes 0..3) and r24:r25 (bytes
 * 4..5), e = r16, zero = r14, count = r18:r19; Y walks acc, X walks out, Z reads m
 * (pointer kept in r22:r23) and s (kept in r20:r21).
 */

#if defined(__AVR__)
#include "sc_asm_avr.h" /* sc_avr_func, sc_avr_push, sc_avr_pop */

	sc_avr_func sc_requant_avr
	sc_avr_push r4, r5, r6, r7, r8, r9, r10, r11, r12, r13, r14, r16, r28, r29
	movw r28, r24	/* Y = acc */
	movw r26, r16	/* X = out */
	clr r14	/* zero (r1 is MUL's) */
	cp r18, r1
	cpc r19, r1
	brne 20f
	rjmp 29f
20:
	ldd r11, Y+3	/* the sign byte of t */
	sbrs r11, 7
	rjmp 21f
	adiw r28, 4	/* t < 0: 0; acc, s and m past entry j */
	subi r20, lo8(-1)
	sbci r21, hi8(-1)
	subi r22, lo8(-4)
	sbci r23, hi8(-4)
	clr r4
	clr r5
	rjmp 9f
21:
	ld r8, Y+	/* t >= 0 */
	ld r9, Y+
	ld r10, Y+
	adiw r28, 1
	movw r30, r20
	lpm r16, Z+	/* e = s[j] */
	movw r20, r30
	movw r30, r22
	lpm r12, Z+	/* m[j], its low half */
	lpm r13, Z+
	adiw r30, 2
	movw r22, r30
	mul r8, r12
	movw r4, r0
	mul r10, r12
	movw r6, r0
	mul r11, r13
	movw r24, r0
	mul r9, r12
	add r5, r0
	adc r6, r1
	adc r7, r14
	adc r24, r14
	adc r25, r14
	mul r8, r13
	add r5, r0
	adc r6, r1
	adc r7, r14
	adc r24, r14
	adc r25, r14
	mul r9, r13
	add r6, r0
	adc r7, r1
	adc r24, r14
	adc r25, r14
	mul r11, r12
	add r7, r0
	adc r24, r1
	adc r25, r14
	mul r10, r13
	add r7, r0
	adc r24, r1
	adc r25, r14
	/* e = s - 1; s == 0: P doubled, e = 0 */
	subi r16, 1
	brcc 1f
	lsl r4
	rol r5
	rol r6
	rol r7
	rol r24
	rol r25
	clr r16
	rjmp 1f
2:	/* one byte */
	mov r4, r5
	mov r5, r6
	mov r6, r7
	mov r7, r24
	mov r24, r25
	clr r25
	subi r16, 8
1:
	cpi r16, 16	/* two bytes at once (the usual s is 17..32) */
	brlo 5f
	movw r4, r6
	movw r6, r24
	clr r24
	clr r25
	subi r16, 16
	rjmp 1b
5:
	cpi r16, 8
	brsh 2b
	or r7, r24
	or r7, r25
	brne 8f
	/* now bytes 3..5 are 0; e = 6, 7: (bytes 0..3 << (8 - e)) >> 8 instead */
	cpi r16, 6
	brlo 4f
	subi r16, 8
	neg r16
6:
	lsl r4
	rol r5
	rol r6
	rol r7
	dec r16
	brne 6b
	mov r4, r5
	mov r5, r6
	mov r6, r7
	rjmp 10f
3:	/* one bit, of bytes 0..2 */
	lsr r6
	ror r5
	ror r4
4:
	subi r16, 1
	brcc 3b
10:
	tst r6
	brne 8f
	/* (X + 1) >> 1 with the carry of X + 1 as bit 15 */
	sec
	adc r4, r14
	adc r5, r14
	ror r5
	brpl 7f
8:	/* 32767 */
	clr r4
	dec r4
	mov r5, r4
	lsr r5
	rjmp 9f
7:
	ror r4
9:
	st X+, r4
	st X+, r5
	subi r18, 1
	sbci r19, 0
	breq 29f
	rjmp 20b	/* beyond BRNE's reach */
29:
	clr r1
	sc_avr_pop r4, r5, r6, r7, r8, r9, r10, r11, r12, r13, r14, r16, r28, r29
	ret
	.size sc_requant_avr, . - sc_requant_avr
#endif /* __AVR__ */
#if defined(__ELF__) && defined(__linux__)
	.section .note.GNU-stack, "", %progbits /* a host build: no executable stack */
#endif

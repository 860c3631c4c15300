/*
 * sc_atan2_cdeg (AVR): the integer atan2 of sc_atan2.c (docs/fixed-point.md, "Integer
 * atan2"), the same value for every int32 y, x; sc_atan2.c holds the table T
 * (sc_atan_table, 65 uint16 in flash) and the portable C form. avr-gcc ABI: y in
 * r22..r25, x in r18..r21, the result in r24:r25; only call-clobbered registers used,
 * r1 zero on return.
 *
 * Steps, with ax = |x|, ay = |y| as uint32 (two's complement negation: INT32_MIN
 * gives 2^31):
 *  1. ax = ay = 0: 0.
 *  2. num = min(ax, ay), den = max(ax, ay) (swap when ay > ax). num == den: i = 64,
 *     f = 0. Else r = floor(num * 2^16 / den) < 2^16 by 16 steps of restoring
 *     division: rem = num; each step rem <<= 1 (rem < den <= 2^31: fits 32 bits),
 *     and rem -= den when rem >= den; the compare's carry (1 = rem < den) is rotated
 *     into r, so r is complemented after the 16 steps. i = r >> 10 (<= 63),
 *     f = r & 1023.
 *  3. a = T[i] when f = 0 (the interpolation term is (0 + 512) >> 10 = 0), else
 *     a = T[i] + ((d * f + 512) >> 10) with d = T[i+1] - T[i] < 2^10: d * f < 2^20 in
 *     three bytes from four 8 x 8 MULs (the high bytes of d and f are <= 3).
 *  4. swap: a = 92160 - a; a then 3 bytes, <= 92160.
 *  5. The quadrant: when the signs of x and y differ (x, y < 0 tested on the sign bits,
 *     so 0 counts as >= 0) a = -a; then + 184320 for x < 0, + 368640 for x >= 0 > y.
 *     big = a for x, y >= 0, 368640 - a, 184320 - a, 184320 + a: 0 <= big <= 368640.
 *  6. c = (big * 100 + 512) >> 10 = (big * 25 + 128) >> 8 (numerator and denominator
 *     divided by 4; big * 25 <= 9216000 < 2^24: three bytes from three MULs by 25;
 *     c = bytes 1..2, plus 1 when byte 0 >= 128, the carry of + 128), then c - 36000
 *     when c >= 36000.
 *
 * Registers: flags in r31 during steps 1-2, then r18: bit 0 swap, bit 1 y < 0, bit 2
 * x < 0, bit 3 the signs differ (y < 0 sets bits 1 and 3, then x < 0 adds 12: bit 2
 * set and bit 3 toggled); num = rem in r22..r25, den in r18..r21, r in r26:r27, the
 * step count in r30; Z reads T; a (then big) in r22, r23, r26.
 */

#if defined(__AVR__)
#include "sc_asm_avr.h" /* sc_avr_func, sc_avr_neg32 */

	sc_avr_func sc_atan2_cdeg
	clr r31
	sbrs r25, 7
	rjmp 1f
	ori r31, 0x0a	/* y < 0, signs differ (so far) */
	sc_avr_neg32 r22, r23, r24, r25	/* ay = -y */
1:
	sbrs r21, 7
	rjmp 2f
	subi r31, 0xf4	/* x < 0: + 12 */
	sc_avr_neg32 r18, r19, r20, r21	/* ax = -x */
2:
	cp r18, r22	/* ax - ay */
	cpc r19, r23
	cpc r20, r24
	cpc r21, r25
	brcc 3f	/* ax >= ay: num = ay, den = ax in place */
	ori r31, 0x01	/* swap */
	movw r26, r18
	movw r18, r22
	movw r22, r26
	movw r26, r20
	movw r20, r24
	movw r24, r26
3:
	cp r18, r1	/* den = 0: both zero */
	cpc r19, r1
	cpc r20, r1
	cpc r21, r1
	brne 4f
	clr r24
	clr r25
	ret
4:
	clr r26	/* f = 0 */
	clr r27
	ldi r30, 64	/* i = 64 */
	cp r22, r18	/* num == den: r = 65536 */
	cpc r23, r19
	cpc r24, r20
	cpc r25, r21
	breq 6f
	ldi r30, 16	/* r = 0 (in r26:r27), 16 steps */
5:
	lsl r22	/* rem <<= 1 */
	rol r23
	rol r24
	rol r25
	cp r22, r18
	cpc r23, r19
	cpc r24, r20
	cpc r25, r21
	brcs 51f	/* rem < den: carry 1 */
	sub r22, r18	/* rem -= den: carry 0 */
	sbc r23, r19
	sbc r24, r20
	sbc r25, r21
51:
	rol r26
	rol r27
	dec r30
	brne 5b
	com r26	/* r */
	com r27
	mov r30, r27	/* i = r >> 10 */
	lsr r30
	lsr r30
	andi r27, 0x03	/* f = r & 1023 */
6:
	mov r18, r31	/* the flags */
	clr r31
	lsl r30	/* Z = T + 2 i */
	subi r30, lo8(-(sc_atan_table))
	sbci r31, hi8(-(sc_atan_table))
	lpm r22, Z+	/* a = T[i] */
	lpm r23, Z+
	cp r26, r1
	cpc r27, r1
	breq 7f	/* f = 0 */
	lpm r20, Z+	/* d = T[i+1] - T[i] */
	lpm r21, Z
	sub r20, r22
	sbc r21, r23
	mul r20, r26	/* d * f in r19:r25:r24 */
	movw r24, r0
	clr r19
	mul r20, r27
	add r25, r0
	adc r19, r1
	mul r21, r26
	add r25, r0
	adc r19, r1
	mul r21, r27
	add r19, r0
	clr r1
	subi r25, 0xfe	/* + 512: bytes 1..2 + 2 */
	sbci r19, 0xff
	lsr r19	/* >> 10: bytes 1..2 >> 2 */
	ror r25
	lsr r19
	ror r25
	add r22, r25
	adc r23, r19
7:
	clr r26	/* a in r26:r23:r22 */
	sbrs r18, 0
	rjmp 8f
	ldi r20, lo8(92160)	/* a = 92160 - a */
	ldi r21, hi8(92160)
	ldi r24, hh8(92160)
	sub r20, r22
	sbc r21, r23
	sbc r24, r26
	movw r22, r20
	mov r26, r24
8:
	sbrs r18, 3
	rjmp 9f
	com r26	/* signs differ: a = -a */
	com r23
	neg r22
	sbci r23, 0xff
	sbci r26, 0xff
9:
	sbrc r18, 2
	rjmp 10f
	sbrs r18, 1
	rjmp 11f
	subi r22, lo8(-368640)	/* x >= 0 > y */
	sbci r23, hi8(-368640)
	sbci r26, hh8(-368640)
	rjmp 11f
10:
	subi r22, lo8(-184320)	/* x < 0 */
	sbci r23, hi8(-184320)
	sbci r26, hh8(-184320)
11:
	ldi r20, 25	/* c = (big * 25 + 128) >> 8 in r25:r24 */
	mul r23, r20	/* big byte 1 * 25: bytes 1..2 */
	movw r24, r0
	mul r26, r20	/* byte 2 * 25: byte 2 */
	add r25, r0
	mul r22, r20	/* byte 0 * 25: bytes 0..1 */
	add r24, r1
	clr r1	/* EOR leaves C */
	adc r25, r1
	sbrc r0, 7	/* + 128 carries into byte 1 iff byte 0 >= 128 */
	adiw r24, 1
	cpi r24, lo8(36000)
	ldi r20, hi8(36000)
	cpc r25, r20
	brcs 12f
	subi r24, lo8(36000)
	sbci r25, hi8(36000)
12:
	ret
	.size sc_atan2_cdeg, . - sc_atan2_cdeg

#endif /* __AVR__ */
#if defined(__ELF__) && defined(__linux__)
	.section .note.GNU-stack, "", %progbits /* a host build: no executable stack */
#endif

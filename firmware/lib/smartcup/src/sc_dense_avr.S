/*
 * sc_dense_avr_small (AVR), the dense kernel selected by sc_kernels.h when every layer
 * has at most 32 inputs; C prototype there (sc_dense_fn); sc_dense_avr
 * (sc_kernels_avr.c) sends the other layers to sc_dense_ref. avr-gcc ABI: w in
 * r24:r25, b in r22:r23, in in r20:r21, n_in in r18:r19, n_out in r16:r17, acc in
 * r14:r15 (w and b in flash, in and acc in RAM); r2-r17 and r28-r29 saved, r1 zero on
 * return. Needs 1 <= n_in <= 32 and n_out <= 255 (n_in == 0 or n_out == 0 returns at
 * once); 97 bytes of stack for the list below.
 *
 * The hidden layers' activations are non-negative (0..32767), the weights int8. With
 * w' = w + 128 (0..255, one SUBI) every product is unsigned, so the 8x8 MUL results
 * need no sign extension:
 *   sum_i w_i a_i = sum_i w'_i a_i - 128 * sum_i a_i,
 *   sum_i w'_i a_i = L + 256 H,  L = sum w'_i lo(a_i),  H = sum w'_i hi(a_i),
 * with L, H kept in 24-bit register accumulators (for n <= 32 inputs below 2^16:
 * L, H <= 32 * 255 * 255 < 2^24). corr = 128 * sum a is computed once per layer.
 * About half the hidden activations are 0 (ReLU), and a zero input adds nothing to L,
 * H or sum a: the nonzero inputs are listed once per layer, each with the number of
 * weights to skip before it, and every row runs over the list only (per MAC: 3 x LD,
 * ADD/ADC, LPM, SUBI, 2 x (MUL + ADD/ADC/ADC), four per loop pass: 22.75 cycles, against
 * 19.5 per MAC for every input; the break-even is 86 % nonzero).
 * Each row's sum b - corr + L + 256 H modulo 2^32 is the reference's int32 sum exactly
 * (the export proves it below 2^31 in magnitude), stored as its bits. corr is folded
 * into the accumulators' start: with cl = 128 (sum a & 1) and c = ceil(sum a / 2),
 * -corr = cl - 256 c (sum a even: cl = 0 and 256 c = corr; odd: cl = 128 and
 * 256 c = corr + 128), so L starts at cl (L stays below 128 + 32 * 255 * 255 < 2^24)
 * and H at -c modulo 2^24 (H sits in bytes 1..3 of the 32-bit sum, so H is needed
 * modulo 2^24 only).
 *
 * A layer with a negative activation (the input layer) runs on the unsigned inputs
 * a_i = in_i + 32768 modulo 2^16 (the high byte XOR 0x80) and then subtracts
 * 32768 * sw from each row, sw = sum_i w_i (|sw| <= 32 * 128, int16), modulo 2^32:
 * 32768 sw = 65536 floor(sw / 2) + 32768 (sw & 1), so byte 0 stays, byte 1 loses
 * (sw & 1) << 7 and bytes 2..3 floor(sw / 2) (ASR/ROR), with the borrow carried up
 * (LD/ST keep the flags).
 *
 * Passes: (1) = (2) with flip = 0, the high bytes ORed meanwhile: if any input is
 * negative, (2) again with flip = 0x80 (T set for (4)); (2) the list,
 * for each nonzero a_i in order (gap, lo(a_i), hi(a_i)) with gap the zero inputs since
 * the previous one, then the gap to the row's end, and corr (sum a <= 32 * 65535 <
 * 2^21, summed into bytes 1..3, i.e. 256 * sum a, then halved: no bit is lost, byte 0
 * gets bit 0); (3) the rows: Z walks the weights of all rows in order (contiguous,
 * row-major), skipping the gaps; X the list (reset per row); the bias is read with Z
 * swapped out for a moment, the sum stored through Y; (4) the flip correction.
 *
 * Registers in (3): L = r4, r25, r18; H = r19, r20, r21; count = r17, w' = r24,
 * lo/hi = r13/r12, zero = r7, rows = r16, b = r22:r23, acc = Y (r28:r29), groups of
 * four list entries = r5, list length 3 nnz + 1 = r6, the start of L = r8 (cl) and of H =
 * r9..r11 (-c); w = r2:r3, n_in = r14 and n_out = r15 kept for (4).
 */

#if defined(__AVR__)
#include "sc_asm_avr.h" /* sc_avr_func, sc_avr_push, sc_avr_pop */
#include <avr/io.h>

#define SC_AVR_LIST_BYTES 97 /* 3 * 32 + 1 */

/* Z (r30, r31) += the next list byte, a gap (r7 = 0); r12 scratch. */
	.macro sc_dense_avr_gap
	ld r12, X+
	add r30, r12
	adc r31, r7
	.endm

/* One list entry (gap, lo(a_i), hi(a_i)) of pass (3): Z skips the gap, w' = the
 * weight at Z (Z advanced), L += w' lo(a_i), H += w' hi(a_i). */
	.macro sc_dense_avr_entry
	sc_dense_avr_gap
	lpm r24, Z+
	subi r24, 0x80
	ld r13, X+
	ld r12, X+
	mul r24, r13
	add r4, r0
	adc r25, r1
	adc r18, r7
	mul r24, r12
	add r19, r0
	adc r20, r1
	adc r21, r7
	.endm

	sc_avr_func sc_dense_avr_small
	tst r16
	breq 50f
	tst r18
	brne 51f
50:
	ret
51:
	sc_avr_push r2, r3, r4, r5, r6, r7, r8, r9, r10, r11, r12, r13, r14, r15, r16, r17, r28, r29
	movw r2, r24
	movw r28, r14	/* Y = acc */
	mov r14, r18
	mov r15, r16
	clr r13	/* (1): flip = 0, T clear */
	clt
	movw r4, r20	/* in, for a second (2) */
	/* the list below the stack pointer */
	in r26, _SFR_IO_ADDR(SPL)
	in r27, _SFR_IO_ADDR(SPH)
	subi r26, SC_AVR_LIST_BYTES
	sbci r27, 0
	in r0, _SFR_IO_ADDR(SREG)
	cli
	out _SFR_IO_ADDR(SPH), r27
	out _SFR_IO_ADDR(SREG), r0
	out _SFR_IO_ADDR(SPL), r26
	adiw r26, 1
	/* (2) the list and corr; nnz = r6, gap = r19, the high bytes ORed = r12 */
38:
	movw r30, r4
	clr r8
	clr r9
	movw r10, r8
	clr r6
	clr r19
	clr r12
	mov r18, r14
1:
	ld r20, Z+
	ld r21, Z+
	or r12, r21
	eor r21, r13
	cp r20, r1
	cpc r21, r1
	brne 2f
	inc r19
	rjmp 3f
2:
	st X+, r19
	st X+, r20
	st X+, r21
	clr r19
	inc r6
	add r9, r20
	adc r10, r21
	adc r11, r1
3:
	dec r18
	brne 1b
	st X, r19
	brts 39f	/* (2) done with flip = 0x80 */
	sbrs r12, 7
	rjmp 39f	/* no input negative: flip = 0 */
	set	/* (2) again with flip = 0x80 */
	bld r13, 7
	in r26, _SFR_IO_ADDR(SPL)
	in r27, _SFR_IO_ADDR(SPH)
	adiw r26, 1
	rjmp 38b
39:
	lsr r11
	ror r10
	ror r9
	ror r8	/* corr = 128 sum a: cl = r8, floor(sum a / 2) = r9..r11 */
	clr r12	/* r9..r11 = -c = -floor(sum a / 2) - (sum a & 1) modulo 2^24 */
	clr r13
	mov r0, r8
	lsl r0	/* C = sum a & 1, r0 = 0 */
	sbc r0, r9
	sbc r12, r10
	sbc r13, r11
	mov r9, r0
	movw r10, r12
	mov r5, r6
	lsr r5
	lsr r5	/* groups of four entries; the nnz mod 4 others first */
	mov r18, r6
	add r18, r18
	add r6, r18	/* 3 nnz */
	sub r26, r6	/* X back to the list */
	sbc r27, r1
	inc r6	/* 3 nnz + 1 <= 97 */
	/* (3) the rows */
	movw r30, r24
	clr r7
22:
	mov r4, r8	/* L = cl, H = -c */
	clr r25
	clr r18
	mov r19, r9
	movw r20, r10
	mov r17, r5
	/* enter after 4 - (nnz mod 4) entries: 3 nnz + 1 modulo 4 is 1, 0, 3, 2 for nnz
	 * modulo 4 = 0, 1, 2, 3 */
	sbrc r6, 1
	rjmp 28f
	sbrc r6, 0
	rjmp 24f
	rjmp 27f
28:
	sbrc r6, 0
	rjmp 25f
	rjmp 26f
21:
	sc_dense_avr_entry
26:
	sc_dense_avr_entry
25:
	sc_dense_avr_entry
27:
	sc_dense_avr_entry
24:
	dec r17	/* groups <= 8: negative after the last */
	brpl 21b
	sc_dense_avr_gap	/* the gap to the row's end */
	/* v = b + L + (H << 8) modulo 2^32 (L < 2^24) in r4, r25, r18, r17;
	 * LPM leaves the flags alone, so the carry chain runs through the loads */
	movw r12, r30
	movw r30, r22
	lpm r24, Z+
	add r4, r24
	lpm r24, Z+
	adc r25, r24
	lpm r24, Z+
	adc r18, r24
	lpm r17, Z+
	adc r17, r7
	movw r22, r30
	add r25, r19
	adc r18, r20
	adc r17, r21
	st Y+, r4
	st Y+, r25
	st Y+, r18
	st Y+, r17
	movw r30, r12
	sub r26, r6	/* X back to the list */
	sbc r27, r7
	dec r16
	breq 23f
	rjmp 22b	/* beyond BRNE's reach */
23:
	clr r1
	/* the list freed */
	in r26, _SFR_IO_ADDR(SPL)
	in r27, _SFR_IO_ADDR(SPH)
	subi r26, lo8(-SC_AVR_LIST_BYTES)
	sbci r27, hi8(-SC_AVR_LIST_BYTES)
	in r0, _SFR_IO_ADDR(SREG)
	cli
	out _SFR_IO_ADDR(SPH), r27
	out _SFR_IO_ADDR(SREG), r0
	out _SFR_IO_ADDR(SPL), r26
	/* (4) the flip correction: Z = w, X = acc (Y - 4 n_out), rows = r15 */
	brtc 40f
	movw r30, r2
	mov r24, r15
	clr r25
	lsl r24
	rol r25
	lsl r24
	rol r25
	movw r26, r28
	sub r26, r24
	sbc r27, r25
41:
	clr r18	/* sw = r18:r19 */
	clr r19
	mov r17, r14
42:
	lpm r24, Z+
	add r18, r24
	adc r19, r1
	sbrc r24, 7
	dec r19
	dec r17
	brne 42b
	asr r19
	ror r18
	clr r24
	ror r24
	adiw r26, 1
	ld r17, X
	sub r17, r24
	st X+, r17
	ld r17, X
	sbc r17, r18
	st X+, r17
	ld r17, X
	sbc r17, r19
	st X+, r17
	dec r15
	brne 41b
40:
	sc_avr_pop r2, r3, r4, r5, r6, r7, r8, r9, r10, r11, r12, r13, r14, r15, r16, r17, r28, r29
	ret
	.size sc_dense_avr_small, . - sc_dense_avr_small
#endif /* __AVR__ */
#if defined(__ELF__) && defined(__linux__)
	.section .note.GNU-stack, "", %progbits /* a host build: no executable stack */
#endif

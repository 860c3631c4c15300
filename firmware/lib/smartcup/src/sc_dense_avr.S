/*
 * sc_dense_avr_small (AVR), the dense kernel selected by sc_kernels.h when every layer
 * has at most 32 inputs; C prototype there (sc_dense_fn); sc_dense_avr
 * (sc_kernels_avr.c) sends the other layers to sc_dense_ref. avr-gcc ABI: w in
 * r24:r25, b in r22:r23, in in r20:r21, n_in in r18:r19, n_out in r16:r17, acc in
 * r14:r15 (w and b in flash, in and acc in RAM); r2-r17 and r28-r29 saved, r1 zero on
 * return. Needs 1 <= n_in <= 32 and n_out <= 255 (n_in == 0 or n_out == 0 returns at
 * once); 101 bytes of stack for the frame below.
 *
 * The hidden layers' activations are non-negative (0..32767), the weights int8. With
 * w' = w + 128 (0..255, one SUBI) every product is unsigned, so the 8x8 MUL results
 * need no sign extension:
 *   sum_i w_i a_i = sum_i w'_i a_i - 128 * sum_i a_i,
 *   sum_i w'_i a_i = L + 256 H,  L = sum w'_i lo(a_i),  H = sum w'_i hi(a_i),
 * with L, H kept in 24-bit register accumulators (for n <= 32 inputs below 2^16:
 * L, H <= 32 * 255 * 255 < 2^24). corr = 128 * sum a is computed once per layer.
 * About half the hidden activations are 0 (ReLU), and a zero input adds nothing to L,
 * H or sum a: the nonzero inputs are listed once per layer, each entry (d, lo(a_i),
 * hi(a_i)) with d = i - (the index of the previous nonzero input), or i for the first.
 * Each row's sum b - corr + L + 256 H modulo 2^32 is the reference's int32 sum exactly
 * (the export proves it below 2^31 in magnitude), stored as its bits. corr is folded
 * into the accumulators' start: with cl = 128 (sum a & 1) and c = ceil(sum a / 2),
 * -corr = cl - 256 c (sum a even: cl = 0 and 256 c = corr; odd: cl = 128 and
 * 256 c = corr + 128), so L starts at cl (L stays below 128 + 32 * 255 * 255 < 2^24)
 * and H at -c modulo 2^24 (H sits in bytes 1..3 of the 32-bit sum, so H is needed
 * modulo 2^24 only).
 *
 * Rows go in pairs (r, r + 1), both over one walk of the list: each entry's list bytes
 * are read once for two rows. Z zig-zags between the two rows (weights row-major, row
 * r + 1 at n_in bytes past row r): an "even" entry moves Z by d within row r, reads
 * w_r (LPM), moves it n_in on into row r + 1 and reads w_r+1; an "odd" entry moves Z
 * by d within row r + 1, reads w_r+1, moves it n_in back into row r and reads w_r.
 * Entry k of the list is even for even k when the list is even in length (Z starts at
 * row r), and for odd k when it is odd (Z starts at row r + 1; the first entry is odd).
 * Per entry: LD d, ADD/ADC, 2 x LPM, ADD/ADC (or SUB/SBC) n_in, 2 x LD, 2 x SUBI,
 * 4 x (MUL + ADD/ADC/ADC), the loop runs over two entries: 38 cycles per entry, 19 per
 * multiply-accumulate. With n_out odd the last pair's second row is not stored (its
 * weights, read past the layer's table, are any flash bytes; nothing uses them).
 *
 * A layer with a negative activation (the input layer) takes a plain signed path
 * instead, every row over every input: with in_i = lo_i + 256 hi_i (lo unsigned, hi
 * signed), p = w lo (MULSU, -128 * 255 <= p <= 127 * 255) and q = w hi (MULS,
 * -128 * 127 <= q <= 128 * 128) are int16; p + 32768 and q + 32768 are their bits with
 * bit 15 flipped (EOR 0x80 of the high byte), unsigned 0..65535, so they add into a
 * 32-bit accumulator with zero extension (q at byte 1). The n_in offsets,
 * K = n_in * 32768 * (1 + 256), are subtracted once: the row starts at -K modulo 2^32
 * (K = 128 n_in * 256 * 257: bytes 0, lo, hi + lo, hi + carry of 128 n_in; n_in <= 32),
 * the bias added at the end. Per multiply-accumulate: LPM, 2 x LD, MULSU, EOR, 4 x
 * ADD/ADC, MULS, EOR, 3 x ADD/ADC, the loop: 23 cycles.
 *
 * The frame (101 bytes below the caller's stack, SP + 1 onward): the row start cl, -c
 * (3 bytes, little-endian), the list length nnz, then the list (3 bytes per entry, at
 * most 32 entries).
 *
 * Passes: (1) the list and sum a (summed into bytes 1..3, i.e. 256 * sum a, then
 * halved: sum a <= 32 * 65535 < 2^21, no bit is lost, byte 0 gets bit 0), the high
 * bytes ORed meanwhile: if any input is negative, (2) the signed path, else cl, -c and
 * nnz into the frame and (3) the row pairs: the accumulators from the frame, X over the
 * list, Z over the weights from the pair's row r (base, advanced by 2 n_in per pair),
 * the biases read with Z after the list, the sums stored through Y.
 *
 * Registers in (3): row r: L = r4..r6, H = r7..r9; row r + 1: L = r10..r12,
 * H = r13..r15; w'_r = r24, w'_r+1 = r25, d and lo = r3, hi = r16, zero = r2,
 * n_in = r17, entry pairs left = r18, rows left = r19, base = r20:r21, b = r22:r23,
 * list = X, acc = Y, weights = Z. In (2): the row's sum = r4..r7, -K = r8..r11,
 * in = r12:r13 (X walks it per row), 0x80 = r14, count = r15, w = r16, lo = r18,
 * hi = r19, rows left = r3, n_in = r17, b = r22:r23, Z kept in r24:r25 meanwhile.
 */

#if defined(__AVR__)
#include "sc_asm_avr.h" /* sc_avr_func, sc_avr_push, sc_avr_pop */
#include <avr/io.h>

#define SC_AVR_FRAME_BYTES 101 /* 5 + 3 * 32 */
#define SC_AVR_HEAD 1          /* SP + 1: cl, -c, nnz */
#define SC_AVR_LIST 6          /* SP + 6: the list */

/* The four multiply-accumulates of one entry, w'_r in r24, w'_r+1 in r25 (both still
 * w, offset here), lo/hi read from the list. */
	.macro sc_dense_avr_macs
	ld r3, X+
	ld r16, X+
	subi r24, 0x80
	subi r25, 0x80
	mul r24, r3
	add r4, r0
	adc r5, r1
	adc r6, r2
	mul r24, r16
	add r7, r0
	adc r8, r1
	adc r9, r2
	mul r25, r3
	add r10, r0
	adc r11, r1
	adc r12, r2
	mul r25, r16
	add r13, r0
	adc r14, r1
	adc r15, r2
	.endm

/* An even entry: Z in row r. */
	.macro sc_dense_avr_even
	ld r3, X+
	add r30, r3
	adc r31, r2
	lpm r24, Z
	add r30, r17
	adc r31, r2
	lpm r25, Z
	sc_dense_avr_macs
	.endm

/* An odd entry: Z in row r + 1. */
	.macro sc_dense_avr_odd
	ld r3, X+
	add r30, r3
	adc r31, r2
	lpm r25, Z
	sub r30, r17
	sbc r31, r2
	lpm r24, Z
	sc_dense_avr_macs
	.endm

/* v = b + L + 256 H modulo 2^32 (L < 2^24) of one row, b read at Z (advanced), stored
 * through Y; L = \l0..\l2, H = \h0..\h2, r24/r25 scratch. LPM leaves the flags alone,
 * so the carry chain runs through the loads. */
	.macro sc_dense_avr_store l0, l1, l2, h0, h1, h2
	lpm r24, Z+
	add \l0, r24
	lpm r24, Z+
	adc \l1, r24
	lpm r24, Z+
	adc \l2, r24
	lpm r25, Z+
	adc r25, r2
	add \l1, \h0
	adc \l2, \h1
	adc r25, \h2
	st Y+, \l0
	st Y+, \l1
	st Y+, \l2
	st Y+, r25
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
	movw r28, r14	/* Y = acc */
	movw r12, r20	/* in */
	mov r17, r18	/* n_in */
	mov r19, r16	/* rows */
	movw r20, r24	/* base = w */
	clr r2
	/* the frame below the stack pointer */
	in r26, _SFR_IO_ADDR(SPL)
	in r27, _SFR_IO_ADDR(SPH)
	subi r26, SC_AVR_FRAME_BYTES
	sbci r27, 0
	in r0, _SFR_IO_ADDR(SREG)
	cli
	out _SFR_IO_ADDR(SPH), r27
	out _SFR_IO_ADDR(SREG), r0
	out _SFR_IO_ADDR(SPL), r26
	/* (1) the list and sum a; nnz = r18, d = r16, the high bytes ORed = r3 */
	movw r30, r12
	adiw r26, SC_AVR_LIST
	clr r4
	clr r5
	movw r6, r4
	clr r18
	clr r16
	clr r3
	mov r15, r17
1:
	ld r24, Z+
	ld r25, Z+
	or r3, r25
	cp r24, r2
	cpc r25, r2
	brne 2f
	inc r16
	rjmp 3f
2:
	st X+, r16
	st X+, r24
	st X+, r25
	ldi r16, 1
	inc r18
	add r5, r24
	adc r6, r25
	adc r7, r2
3:
	dec r15
	brne 1b
	sbrc r3, 7
	rjmp 60f	/* an input is negative: (2) */
39:
	lsr r7
	ror r6
	ror r5
	ror r4	/* corr = 128 sum a: cl = r4, floor(sum a / 2) = r5..r7 */
	clr r24	/* r0, r24, r25 = -c = -floor(sum a / 2) - (sum a & 1) modulo 2^24 */
	clr r25
	mov r0, r4
	lsl r0	/* C = sum a & 1, r0 = 0 */
	sbc r0, r5
	sbc r24, r6
	sbc r25, r7
	in r26, _SFR_IO_ADDR(SPL)
	in r27, _SFR_IO_ADDR(SPH)
	adiw r26, SC_AVR_HEAD
	st X+, r4
	st X+, r0
	st X+, r24
	st X+, r25
	st X+, r18
	/* (3) the row pairs */
22:
	in r26, _SFR_IO_ADDR(SPL)
	in r27, _SFR_IO_ADDR(SPH)
	adiw r26, SC_AVR_HEAD
	ld r4, X+	/* L = cl, H = -c, both rows */
	clr r5
	clr r6
	ld r7, X+
	ld r8, X+
	ld r9, X+
	movw r10, r4
	movw r12, r6
	movw r14, r8
	ld r18, X+	/* nnz; X = the list */
	movw r30, r20
	lsr r18	/* entry pairs; C: nnz odd, the first entry odd, Z in row r + 1 */
	brcc 26f
	add r30, r17
	adc r31, r2
	rjmp 25f
24:
	sc_dense_avr_even
25:
	sc_dense_avr_odd
26:
	dec r18	/* <= 16 pairs: negative after the last */
	brpl 24b
	movw r30, r22
	sc_dense_avr_store r4, r5, r6, r7, r8, r9
	dec r19
	breq 29f	/* n_out odd: the pair's row r + 1 is not one */
	sc_dense_avr_store r10, r11, r12, r13, r14, r15
	movw r22, r30
	add r20, r17	/* base += 2 n_in */
	adc r21, r2
	add r20, r17
	adc r21, r2
	dec r19
	breq 29f
	rjmp 22b	/* beyond BRNE's reach */
29:
	clr r1
	/* the frame freed */
	in r26, _SFR_IO_ADDR(SPL)
	in r27, _SFR_IO_ADDR(SPH)
	subi r26, lo8(-SC_AVR_FRAME_BYTES)
	sbci r27, hi8(-SC_AVR_FRAME_BYTES)
	in r0, _SFR_IO_ADDR(SREG)
	cli
	out _SFR_IO_ADDR(SPH), r27
	out _SFR_IO_ADDR(SREG), r0
	out _SFR_IO_ADDR(SPL), r26
40:
	sc_avr_pop r2, r3, r4, r5, r6, r7, r8, r9, r10, r11, r12, r13, r14, r15, r16, r17, r28, r29
	ret
	/* (2) the signed path: -K, then each row */
60:
	ldi r16, 0x80
	mov r14, r16
	mul r17, r14	/* 128 n_in */
	clr r8
	mov r9, r0
	mov r10, r1
	add r10, r0
	mov r11, r1
	adc r11, r2
	clr r4	/* -K */
	clr r5
	movw r6, r4
	sub r4, r8
	sbc r5, r9
	sbc r6, r10
	sbc r7, r11
	movw r8, r4
	movw r10, r6
	mov r3, r19
	movw r30, r20
61:
	movw r4, r8
	movw r6, r10
	movw r26, r12
	mov r15, r17
62:
	lpm r16, Z+
	ld r18, X+
	ld r19, X+
	mulsu r16, r18
	eor r1, r14
	add r4, r0
	adc r5, r1
	adc r6, r2
	adc r7, r2
	muls r16, r19
	eor r1, r14
	add r5, r0
	adc r6, r1
	adc r7, r2
	dec r15
	brne 62b
	movw r24, r30	/* + b; LPM keeps the carry */
	movw r30, r22
	lpm r16, Z+
	add r4, r16
	lpm r16, Z+
	adc r5, r16
	lpm r16, Z+
	adc r6, r16
	lpm r16, Z+
	adc r7, r16
	movw r22, r30
	movw r30, r24
	st Y+, r4
	st Y+, r5
	st Y+, r6
	st Y+, r7
	dec r3
	brne 61b
	rjmp 29b
	.size sc_dense_avr_small, . - sc_dense_avr_small
#endif /* __AVR__ */
#if defined(__ELF__) && defined(__linux__)
	.section .note.GNU-stack, "", %progbits /* a host build: no executable stack */
#endif

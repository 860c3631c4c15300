/*
 * sc_layer_dsp (ARMv7E-M with the DSP extension: Cortex-M4/M7), the fused layer kernel
 * selected by sc_kernels.h; C prototype there (sc_layer_fn). The rows it leaves and
 * the exact requantisation fallback are C functions of sc_kernels_arm.c
 * (sc_layer_dsp_rest, sc_requant_dsp_exact).
 */
/* A whole layer (sc_layer_fn), its activations interleaved (SC_ACT_POS, sc_kernels.h):
 * the blocks of four output rows and the two rows of a head (n_out % 4 == 2 with
 * m == NULL) here; any other rows (1 or 3 left, hidden rows left, or every row unless
 * n_in is a nonzero multiple of 4 and n_out >= 2) by a tail call of sc_layer_dsp_rest
 * with the advanced pointers.
 *
 * Frame: r3-r11, lr at sp+0..36 (the r3 slot holds the end of the biases of the
 * blocks), then r0-r3 pushed below the stack arguments, so sp+40.. holds the nine
 * arguments w, b, in, n_in, n_out, acc, m, s, out in order (the stack arguments
 * belong to the callee under the AAPCS; n_out's slot becomes n_out % 4 and the
 * pointers advance, which makes it the argument list of the tail call).
 * Registers in the loop: s0-s3 = r0-r3, a = r4, w0 = r5, w2 = r6 (row 2), end of
 * the activations = r7, u = r8, v = r9, x02 = r10, x13 = r11, n = r12, b = lr.
 *
 * Dense: per group of four inputs 22 instructions for 16 MACs, two groups per pass
 * (one at -Os; an odd count enters the pass at its second group). The activations of
 * a group are one LDM (in must be word-aligned: sc_mlp.c's buffers are). Four int8 weights
 * w0..w3 of a row are one 32-bit load; SXTB16 gives the halfword pairs (w0, w2) and,
 * rotated by 8, (w1, w3); the interleaved activations of the group are the words
 * (a0, a2) and (a1, a3), shared by the four rows; SMLAD adds both products of a
 * pair. Exact: each product is at most 128 * 32768 = 2^22 and the export proves
 * every partial sum below 2^31, so the int32 sums never wrap (SMLAD only sets Q on
 * signed overflow, which cannot happen). The sums go to acc (STM). The head's two
 * rows take the same steps with two sums.
 *
 * Requantisation (m != NULL) of the four sums still in registers. Fast path: all
 * four shifts in 16..31 and all four multipliers in 0..2^15-1, checked at once: the
 * shift bytes S4 = s0 | s1 << 8 | s2 << 16 | s3 << 24 are all in 16..31 iff
 * (S4 & 0xF0F0F0F0) == 0x10101010, and m_i >> 15 == 0 for each (a negative int32
 * is >= 2^31 unsigned): one OR of the five terms is 0. Then k_i = 32 - s_i is in
 * 1..16 and 0x20202020 - S4 has no borrows between bytes, so its bytes are the k_i;
 * LSL by a register uses the register's bottom byte (shifted right by 8 for the
 * next one). M_i = m_i << k_i = m_i * 2^k_i < 2^31 and
 *   floor((acc * m + 2^(s-1)) / 2^s) == floor((acc * M + 2^31) / 2^32)
 * (numerator and denominator multiplied by 2^k): the high word of the exact signed
 * 64-bit acc * M + 2^31, which is SMMULR. USAT #15 gives ReLU and the clamp to
 * 32767; the outputs are stored interleaved, (q0, q2) then (q1, q3). Any other
 * block is requantised by sc_requant_dsp_exact (its sums are stored; it writes the
 * four outputs interleaved too). */

#include "sc_kernels.h" /* SC_ACT_INTERLEAVED: the activation layout */

#if defined(__arm__) && defined(__ARM_FEATURE_DSP)
#include "sc_asm_thumb.h" /* .syntax, .thumb, sc_thumb_func */

/* one group of four inputs for the block's four rows: rows 0 and 1 at r5 and r5 + r12,
 * rows 2 and 3 at r6 and r6 + r12 (r12 = n_in, the row stride; r5 and r6 advance by the
 * group's 4 bytes), activations (a0, a2) = r10, (a1, a3) = r11, scratch r8, r9 */
.macro SC_ROWS4
	ldr r8, [r5, r12]	/* row 1: w0..w3 */
	sc_dsp_mac4 r1, r8, r9, r9, r10, r11
	ldr r8, [r5], #4	/* row 0 */
	sc_dsp_mac4 r0, r8, r9, r9, r10, r11
	ldr r8, [r6, r12]	/* row 3 */
	sc_dsp_mac4 r3, r8, r9, r9, r10, r11
	ldr r8, [r6], #4	/* row 2 */
	sc_dsp_mac4 r2, r8, r9, r9, r10, r11
.endm

/* The exits (their order differs by layout): SC_EXIT_RET, label 9, restores the
 * registers, drops the pushed r0-r3 and returns; SC_EXIT_REST, label 10, hands the
 * rows left (w, b) to sc_layer_dsp_rest as a tail call, label 6 before any push. */
.macro SC_EXIT_RET
9:
	pop {r3, r4, r5, r6, r7, r8, r9, r10, r11, lr}
	add sp, sp, #16
	bx lr
.endm
.macro SC_EXIT_REST
10:
	str r5, [sp, #40]	/* w and b of the rows left: the tail call's arguments */
	str lr, [sp, #44]
	pop {r3, r4, r5, r6, r7, r8, r9, r10, r11, lr}
	pop {r0, r1, r2, r3}
6:
	b sc_layer_dsp_rest
.endm

	sc_thumb_func sc_layer_dsp
	uxth r3, r3
	tst r3, #3
	bne 6f	/* n_in % 4 != 0: every row by sc_layer_dsp_rest */
	cmp r3, #0
	beq 6f
	ldrh r12, [sp]	/* n_out */
#if SC_ACT_INTERLEAVED
	cmp r12, #2
#else
	cmp r12, #4
#endif
	blo 6f
	push {r0, r1, r2, r3}
	push {r3, r4, r5, r6, r7, r8, r9, r10, r11, lr}	/* 56 bytes: 8-aligned */
	and r4, r12, #3
	str r4, [sp, #56]	/* n_out % 4: the rows after the blocks */
	bic r12, r12, #3
	add r4, r1, r12, lsl #2
	str r4, [sp, #0]	/* end of the biases of the blocks */
	mov lr, r1
	mov r5, r0
	mov r12, r3
	add r7, r2, r3, lsl #1	/* end of the activations */
#if SC_ACT_INTERLEAVED
	cmp lr, r4
	beq 4f	/* no block of four rows (n_out 2 or 3) */
#endif
1:
	ldm lr!, {r0, r1, r2, r3}	/* the biases of the block */
	ldr r4, [sp, #48]	/* in */
	add r6, r5, r12, lsl #1	/* row 2 */
#if SC_ACT_INTERLEAVED /* two groups per pass; -Os: one */
	tst r12, #4
	bne 3f	/* an odd number of groups: the first one is the second half of a pass */
2:
	ldm r4!, {r10, r11}	/* (a0, a2), (a1, a3): the activations are interleaved */
	SC_ROWS4
#endif
3:
#if SC_ACT_INTERLEAVED
	ldm r4!, {r10, r11}	/* (a0, a2), (a1, a3): the activations are interleaved */
#else /* in order: (a0, a1), (a2, a3) repacked */
	ldm r4!, {r8, r11}
	pkhbt r10, r8, r11, lsl #16
	pkhtb r11, r11, r8, asr #16
#endif
	SC_ROWS4
	cmp r4, r7
#if SC_ACT_INTERLEAVED
	bne 2b
#else
	bne 3b
#endif
	add r5, r6, r12	/* r6 walked row 2 to row 3: w0 + 4n, the next block */
	ldrd r4, r6, [sp, #60]	/* acc, m */
	stm r4!, {r0, r1, r2, r3}
	cmp r6, #0
	beq 7f
	ldm r6!, {r8, r9, r10, r11}	/* m0..m3 */
	strd r4, r6, [sp, #60]
	ldr r4, [sp, #68]
	ldr r6, [r4], #4	/* S4 */
	str r4, [sp, #68]
	and r4, r6, #0xF0F0F0F0
	eor r4, r4, #0x10101010
	orr r4, r4, r8, lsr #15
	orr r4, r4, r9, lsr #15
	orr r4, r4, r10, lsr #15
	orrs r4, r4, r11, lsr #15
	bne 5f
	rsb r6, r6, #0x20202020	/* the k_i */
	lsl r8, r8, r6
	smmulr r0, r0, r8
	usat r0, #15, r0
	lsr r6, r6, #8
	lsl r9, r9, r6
	smmulr r1, r1, r9
	usat r1, #15, r1
	lsr r6, r6, #8
	lsl r10, r10, r6
	smmulr r2, r2, r10
	usat r2, #15, r2
	lsr r6, r6, #8
	lsl r11, r11, r6
	smmulr r3, r3, r11
	usat r3, #15, r3
#if SC_ACT_INTERLEAVED
	pkhbt r0, r0, r2, lsl #16	/* (q0, q2), (q1, q3): out interleaved */
	pkhbt r1, r1, r3, lsl #16
	ldr r4, [sp, #72]
	str r0, [r4], #4	/* STR may be unaligned on ARMv7-M (not STRD/STM) */
	str r1, [r4], #4
#else
	pkhbt r0, r0, r1, lsl #16	/* (q0, q1), (q2, q3) */
	pkhbt r2, r2, r3, lsl #16
	ldr r4, [sp, #72]
	str r0, [r4], #4
	str r2, [r4], #4
#endif
	str r4, [sp, #72]
8:
	ldr r4, [sp, #0]
	cmp lr, r4
	bne 1b
4:	/* the rows after the blocks: w = r5, b = lr */
	ldr r4, [sp, #56]
	cbz r4, 9f
#if SC_ACT_INTERLEAVED
	ldr r6, [sp, #64]	/* m */
	cmp r4, #2
	it eq
	cmpeq r6, #0
	bne 10f	/* not the two rows of a head (m == NULL): sc_layer_dsp_rest */
	ldm lr, {r0, r1}	/* two rows, as a block (rows 0, 1) */
	ldr r4, [sp, #48]
	add r6, r5, r12	/* row 1 */
11:
	ldm r4!, {r10, r11}
	ldr r8, [r5], #4
	sxtb16 r9, r8
	smlad r0, r9, r10, r0
	sxtb16 r9, r8, ror #8
	smlad r0, r9, r11, r0
	ldr r8, [r6], #4
	sxtb16 r9, r8
	smlad r1, r9, r10, r1
	sxtb16 r9, r8, ror #8
	smlad r1, r9, r11, r1
	cmp r4, r7
	bne 11b
	ldr r4, [sp, #60]
	stm r4, {r0, r1}
	SC_EXIT_RET
	SC_EXIT_REST
#else
	SC_EXIT_REST
	SC_EXIT_RET
#endif
7:	/* m == NULL: only acc advances */
	str r4, [sp, #60]
	b 8b
5:	/* the exact fallback; acc, m and s have advanced, out not */
	ldr r0, [sp, #60]
	subs r0, r0, #16
	ldr r1, [sp, #64]
	subs r1, r1, #16
	ldr r2, [sp, #68]
	subs r2, r2, #4
	ldr r4, [sp, #72]
	adds r3, r4, #8
	str r3, [sp, #72]
	movs r3, #4
	push {r4, r5, r12, lr}	/* out as the 5th argument at [sp]; 8-aligned */
	bl sc_requant_dsp_exact
	pop {r4, r5, r12, lr}
	b 8b
	.size sc_layer_dsp, .-sc_layer_dsp
#endif
#if defined(__ELF__) && defined(__linux__)
	.section .note.GNU-stack, "", %progbits /* a host build: no executable stack */
#endif

/*
 * sc_layer_dsp_blk and sc_head2_dsp_blk (ARMv7E-M with the DSP extension: Cortex-M4/M7):
 * the layers of sc_mlp_predict over the block stream of smartcup_model_dsp.h (its
 * layout there and in docs/fixed-point.md, "The DSP block stream"), selected by
 * sc_kernels.h (SC_DSP_BLOCKS); C prototypes there. Activations interleaved
 * (SC_ACT_POS) and word-aligned, in and out.
 *
 * sc_layer_dsp_blk(p, in, n_in, p_end, acc, out): a hidden layer, n_in a nonzero
 * multiple of 4, its blocks of four rows from p to p_end. Per block: its four biases
 * (one LDM), per group of four inputs the four rows' weight words (one LDM) and the
 * group's activation words (a0, a2), (a1, a3) (one LDM); SXTB16 makes the halfword
 * pairs (w0, w2) and, rotated by 8, (w1, w3) of a row, SMLAD adds both products of a
 * pair (18 instructions for 16 MACs; two groups per pass, an odd count enters the
 * pass at its second group). Exact as in sc_layer_dsp.S: each product is at most
 * 2^22 and the export proves every partial sum below 2^31. The four sums go to acc
 * (STM), then the block's four constants M_i = m_i * 2^(32 - s_i) (one LDM; the
 * exporter writes the stream only when every row has 0 <= m < 2^15 and
 * 16 <= s <= 31, so M_i < 2^31) requantise them: SMMULR gives
 * floor((acc * M + 2^31) / 2^32) = floor((acc * m + 2^(s-1)) / 2^s) (numerator and
 * denominator multiplied by 2^(32-s)), USAT #15 the ReLU and the clamp to 32767;
 * the outputs are stored interleaved, (q0, q2) then (q1, q3), by one STM.
 * Frame: in, n_in, p_end at sp+0..8 (the pushed r1-r3), r4-r11, lr; the stack
 * arguments acc, out at sp+48, sp+52 (they advance there).
 * Registers in the loop: sums r0-r3, a = r4, p = r5, the weight words r6-r9,
 * (a0, a2) = r10, (a1, a3) = r11, scratch r12, end of the activations = lr.
 *
 * sc_head2_dsp_blk(p, in, n_in, acc): the two rows of the sincos head, n_in a
 * nonzero multiple of 4: the two biases, then per group the two rows' weight words;
 * the same MACs; the two sums to acc.
 */

#include "sc_kernels.h" /* SC_DSP_BLOCKS */

#if defined(__arm__) && defined(__ARM_FEATURE_DSP) && SC_DSP_BLOCKS
#include "sc_asm_thumb.h" /* .syntax, .thumb, sc_thumb_func */

/* one group of four inputs for the four rows: weights of rows 0..3 in r6-r9 */
.macro SC_GROUP4
	ldm r5!, {r6, r7, r8, r9}
	ldm r4!, {r10, r11}
	sc_dsp_mac4 r0, r6, r12, r6, r10, r11
	sc_dsp_mac4 r1, r7, r12, r7, r10, r11
	sc_dsp_mac4 r2, r8, r12, r8, r10, r11
	sc_dsp_mac4 r3, r9, r12, r9, r10, r11
.endm

/* one group of four inputs for the two head rows: weights of rows 0, 1 in r6, r7 */
.macro SC_GROUP2
	ldm r0!, {r6, r7}
	ldm r1!, {r8, r9}
	sc_dsp_mac4 r4, r6, r2, r6, r8, r9
	sc_dsp_mac4 r5, r7, r2, r7, r8, r9
.endm

	sc_thumb_func sc_layer_dsp_blk, 2
	push {r1, r2, r3, r4, r5, r6, r7, r8, r9, r10, r11, lr}	/* 48 bytes: 8-aligned */
	mov r5, r0
	add lr, r1, r2, lsl #1	/* end of the activations */
1:
	ldm r5!, {r0, r1, r2, r3}	/* the block's biases */
	ldrd r4, r12, [sp]	/* in, n_in */
	tst r12, #4
	bne 3f	/* an odd number of groups: the first one is the second half of a pass */
2:
	SC_GROUP4
3:
	SC_GROUP4
	cmp r4, lr
	bne 2b
	ldrd r6, r7, [sp, #48]	/* acc, out */
	stm r6!, {r0, r1, r2, r3}
	ldm r5!, {r8, r9, r10, r11}	/* M0..M3 */
	smmulr r0, r0, r8
	usat r0, #15, r0
	smmulr r1, r1, r9
	usat r1, #15, r1
	smmulr r2, r2, r10
	usat r2, #15, r2
	smmulr r3, r3, r11
	usat r3, #15, r3
	pkhbt r0, r0, r2, lsl #16	/* (q0, q2), (q1, q3): out interleaved */
	pkhbt r1, r1, r3, lsl #16
	stm r7!, {r0, r1}
	strd r6, r7, [sp, #48]
	ldr r12, [sp, #8]	/* p_end */
	cmp r5, r12
	bne 1b
	pop {r1, r2, r3, r4, r5, r6, r7, r8, r9, r10, r11, pc}
	.size sc_layer_dsp_blk, .-sc_layer_dsp_blk

/* registers: p = r0, a = r1, scratch r2, acc = r3, sums r4, r5, weight words r6, r7,
 * (a0, a2) = r8, (a1, a3) = r9, end of the activations = lr */
	sc_thumb_func sc_head2_dsp_blk, 2
	push {r4, r5, r6, r7, r8, r9, r10, lr}	/* 32 bytes: 8-aligned */
	add lr, r1, r2, lsl #1
	ldm r0!, {r4, r5}	/* the two biases */
	tst r2, #4
	bne 3f
2:
	SC_GROUP2
3:
	SC_GROUP2
	cmp r1, lr
	bne 2b
	stm r3, {r4, r5}
	pop {r4, r5, r6, r7, r8, r9, r10, pc}
	.size sc_head2_dsp_blk, .-sc_head2_dsp_blk
#endif
#if defined(__ELF__) && defined(__linux__)
	.section .note.GNU-stack, "", %progbits /* a host build: no executable stack */
#endif

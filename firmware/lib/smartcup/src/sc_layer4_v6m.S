/*
 * sc_layer4_v6m (ARMv6-M: Cortex-M0/M0+): the blocks of four output rows of
 * sc_layer_v6m (sc_kernels_arm.c, which has the proofs); its argument block
 * sc_v6m_layer_t and the C prototype are in sc_kernels.h.
 */
/* The blocks of four output rows of a layer (sc_layer_v6m has the proofs).
 * Frame, from the top: r3-r7, lr, r8-r11 (40 bytes); the list of the nonzero inputs
 * (x, i), 8 bytes each, n_in + 1 entries reserved; 4 bytes of padding (8-byte
 * alignment at the call of sc_requant_ref); at sp the state: [sp, #0] = row 3 of
 * the last block (w - n before the first), #4 = b of the next block, #8 = n,
 * #12 = acc, #16 = m, #20 = out, #24 = b_end; so the list starts at sp + 32.
 * Block loop: row pointers r0-r3, x = r4, i = r5, product r6, list pointer r7,
 * list end r12, sums r8-r11, lr = s of the next block. */

#if defined(__arm__) && defined(__ARM_ARCH_6M__)
#include "sc_asm_thumb.h" /* .syntax, .thumb, sc_thumb_func */
/* One neuron of a block's requantisation: t (r1..r4) = sum, M = r5, S = r6 (the s
 * pointer is in lr, the m pointer in r0), r7 scratch; k = the neuron (0..3), mo = the
 * byte offset of its multiplier, slow = the label of the reference fallback. */
	.macro sc_v6m_rq t, k, mo, slow
	ldr r5, [r0, #\mo]
	lsrs r7, r5, #15
	bne \slow /* m < 0 or m >= 2^15 */
	cmp \t, #0
	ble .Lv6m_z\k /* ReLU */
	mov r6, lr
	ldrb r6, [r6, #\k]
	subs r6, #16
	bcc \slow /* s < 16 */
	uxth r7, \t
	muls r7, r5, r7 /* Q = tl * m */
	lsrs r7, r7, #15
	lsrs \t, \t, #16
	muls \t, r5, \t /* P = th * m */
	lsls \t, \t, #1
	adds \t, \t, r7 /* floor(t * m / 2^15) */
	lsrs \t, \t, r6 /* floor(t * m / 2^(s-1)) */
	adds \t, #1
	lsrs \t, \t, #1
	lsrs r7, \t, #15
	bne .Lv6m_sat\k
.Lv6m_b\k:
	.endm

/* One list entry (q, off) at r7 (advanced) for the block's four rows, row pointers
 * r0-r3, sums r8-r11: sum_i += w_i[off] * q; r4-r6 scratch. */
	.macro sc_v6m_mac1 row, sum
	ldrsb r6, [\row, r5]
	muls r6, r4, r6
	add \sum, r6
	.endm
	.macro sc_v6m_mac4
	ldm r7!, {r4, r5}
	sc_v6m_mac1 r0, r8
	sc_v6m_mac1 r1, r9
	sc_v6m_mac1 r2, r10
	sc_v6m_mac1 r3, r11
	.endm

/* The out-of-line ends of neuron k: 0 (ReLU) or 32767 (the clamp). */
	.macro sc_v6m_stubs t, k
.Lv6m_z\k:
	movs \t, #0
	b .Lv6m_b\k
.Lv6m_sat\k:
	movs \t, #128
	lsls \t, \t, #8
	subs \t, #1
	b .Lv6m_b\k
	.endm

	sc_thumb_func sc_layer4_v6m
	push {r3, r4, r5, r6, r7, lr}
	mov r4, r8
	mov r5, r9
	mov r6, r10
	mov r7, r11
	push {r4, r5, r6, r7}
	ldr r3, [r0, #8]
	adds r4, r3, #1	/* n + 1 entries: room for the padding */
	lsls r4, r4, #3
	mov r5, sp
	subs r5, r5, r4
	mov sp, r5
	ldm r0!, {r1, r2, r3, r4, r5, r6, r7}	/* w, b, n, acc, m, out, b_end */
	subs r1, r1, r3	/* w - n: "row 3 of the block before" */
	sub sp, #4
	push {r1, r2, r3, r4, r5, r6, r7}
	ldr r2, [r0, #0]	/* in */
	ldr r1, [r0, #4]	/* s */
	mov lr, r1
	add r7, sp, #32
	subs r6, r3, #1	/* i = n - 1 down to 0 */
	adds r2, r2, r6
.Lv6m_list: /* r2 = in + i, so [r2, r6] = in + 2i */
	ldrsh r4, [r2, r6]
	cmp r4, #0
	beq .Lv6m_skip
	stm r7!, {r4, r6}
.Lv6m_skip:
	subs r2, #1
	subs r6, #1
	bpl .Lv6m_list
	/* pad with (0, 0) (adds 0 to every sum) to an even count >= 2, for the loop
	* below taking two entries per pass with no test for an empty list */
	add r4, sp, #32
	subs r4, r7, r4	/* 8 * count */
	movs r5, #0
	movs r6, #0
	lsls r4, r4, #28	/* N: odd count; Z: even count */
	bpl .Lv6m_even
	stm r7!, {r5, r6}
.Lv6m_even:
	bne .Lv6m_padded
	add r4, sp, #32
	cmp r7, r4
	bne .Lv6m_padded
	stm r7!, {r5, r6}
	stm r7!, {r5, r6}
.Lv6m_padded:
	mov r12, r7
	b .Lv6m_block
.Lv6m_done:
	ldr r4, [sp, #8]
	adds r4, r4, #5	/* n + 1 entries and the 32 bytes of state and padding */
	lsls r4, r4, #3
	add sp, r4
	pop {r4, r5, r6, r7}
	mov r8, r4
	mov r9, r5
	mov r10, r6
	mov r11, r7
	pop {r3, r4, r5, r6, r7, pc}
	/* out of line, within the reach of the conditional branches of neurons 0, 1 */
	sc_v6m_stubs r1, 0
	sc_v6m_stubs r2, 1
.Lv6m_slow: /* the whole block by the reference; its sums are in acc */
	mov r4, r12
	mov r5, lr
	push {r4, r5}
	ldr r4, [sp, #28]	/* out */
	push {r4, r5}	/* out as the 5th argument at [sp]; 8-aligned */
	mov r1, r0
	mov r2, lr
	ldr r0, [sp, #28]	/* acc, past the block */
	subs r0, #16
	movs r3, #4
	bl sc_requant_ref
	add sp, #8
	pop {r4, r5}
	mov r12, r4
	mov lr, r5
	ldr r0, [sp, #16]
	ldr r6, [sp, #20]
	b .Lv6m_adv
.Lv6m_block:
	ldr r7, [sp, #4]
	ldr r0, [sp, #24]
	cmp r7, r0
	beq .Lv6m_done
	ldm r7!, {r3, r4, r5, r6}
	str r7, [sp, #4]
	mov r8, r3
	mov r9, r4
	mov r10, r5
	mov r11, r6
	ldr r4, [sp, #8]
	ldr r3, [sp, #0]
	adds r0, r3, r4
	adds r1, r0, r4
	adds r2, r1, r4
	adds r3, r2, r4
	add r7, sp, #32
.Lv6m_mac:
	sc_v6m_mac4
	sc_v6m_mac4
	cmp r7, r12
	bne .Lv6m_mac
	str r3, [sp, #0]	/* row 3 of this block */
	ldr r0, [sp, #12]
	mov r1, r8
	mov r2, r9
	mov r3, r10
	mov r4, r11
	stm r0!, {r1, r2, r3, r4}
	str r0, [sp, #12]
	ldr r0, [sp, #16]
	cmp r0, #0
	beq .Lv6m_block
	sc_v6m_rq r1, 0, 0, .Lv6m_slow
	sc_v6m_rq r2, 1, 4, .Lv6m_slow
	sc_v6m_rq r3, 2, 8, .Lv6m_slow2
	sc_v6m_rq r4, 3, 12, .Lv6m_slow2
	ldr r6, [sp, #20]
	strh r1, [r6, #0]
	strh r2, [r6, #2]
	strh r3, [r6, #4]
	strh r4, [r6, #6]
.Lv6m_adv:
	adds r6, #8
	str r6, [sp, #20]
	adds r0, #16
	str r0, [sp, #16]
	mov r6, lr
	adds r6, #4
	mov lr, r6
	b .Lv6m_block
	sc_v6m_stubs r3, 2
	sc_v6m_stubs r4, 3
.Lv6m_slow2:
	b .Lv6m_slow
	.size sc_layer4_v6m, .-sc_layer4_v6m
#endif
#if defined(__ELF__) && defined(__linux__)
	.section .note.GNU-stack, "", %progbits /* a host build: no executable stack */
#endif

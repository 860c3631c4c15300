/*
 * sc_dense2_v6m (ARMv6-M: Cortex-M0/M0+): the two rows of the sincos head for
 * sc_layer_v6m (sc_kernels_arm.c); C prototype in sc_kernels.h.
 */
/* Two output rows (weights at w0 and w0 + n) over n inputs (n >= 1), w0 = row 0's
 * weights, a = the activations, s[0..1] = the running sums: per input one LDRSH
 * shared by the two rows, each row LDRSB + MULS + ADD; 11 instructions per 2 MACs.
 * Plain AAPCS, r4-r11 saved. */

#if defined(__arm__) && defined(__ARM_ARCH_6M__)
#include "sc_asm_thumb.h" /* .syntax, .thumb, sc_thumb_func */
	sc_thumb_func sc_dense2_v6m
	push {r4, r5, r6, r7, lr}
	mov r4, r8
	mov r5, r9
	push {r4, r5}
	push {r3}
	ldr r4, [r3, #0]
	mov r8, r4
	ldr r4, [r3, #4]
	mov r9, r4
	lsls r3, r1, #1
	adds r3, r3, r2
	mov r12, r3	/* end of the activations */
	movs r5, #0
1:
	ldrsh r6, [r2, r5]
	adds r2, #2
	ldrsb r7, [r0, r5]
	muls r7, r6, r7
	add r8, r7
	ldrsb r7, [r0, r1]
	muls r7, r6, r7
	add r9, r7
	adds r0, #1
	cmp r2, r12
	bne 1b
	pop {r3}
	mov r4, r8
	str r4, [r3, #0]
	mov r4, r9
	str r4, [r3, #4]
	pop {r4, r5}
	mov r8, r4
	mov r9, r5
	pop {r4, r5, r6, r7, pc}
	.size sc_dense2_v6m, .-sc_dense2_v6m
#endif
#if defined(__ELF__) && defined(__linux__)
	.section .note.GNU-stack, "", %progbits /* a host build: no executable stack */
#endif

/*
 * sc_asm_thumb.h: the opening of the core's Thumb kernels (sc_layer_dsp.S,
 * sc_dsp_blocks.S, sc_layer4_v6m.S, sc_dense2_v6m.S), included inside each file's
 * target #if. Unified syntax, Thumb state; with the hard-float calling convention the
 * object is marked as taking VFP arguments so that it links with hard-float objects
 * (it passes no floating-point argument).
 *
 * sc_thumb_func NAME[, P2]: opens the function NAME, global, in its own section
 * .text.NAME (so that --gc-sections drops it when unused). Without P2 it is aligned as
 * GCC aligns a Thumb function: to 2 bytes, and at -O2 (not -Os) to 4 bytes when that
 * costs at most 3 bytes of padding; with P2 to 2^P2 bytes.
 */
	.syntax unified
	.thumb
#if defined(__ARM_PCS_VFP)
	.eabi_attribute 28, 1 /* Tag_ABI_VFP_args */
#endif

	.macro sc_thumb_func name, p2
	.section .text.\name, "ax", %progbits
	.ifb \p2
	.align 1
#if !defined(__OPTIMIZE_SIZE__)
	.p2align 2,,3
#endif
	.else
	.p2align \p2
	.endif
	.global \name
	.thumb_func
	.type \name, %function
\name:
	.endm

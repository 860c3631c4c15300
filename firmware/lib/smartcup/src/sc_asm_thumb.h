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

/*
 * sc_dsp_mac4 SUM, W, T0, T1, A02, A13 (ARMv7E-M DSP): SUM += w0 a0 + w1 a1 + w2 a2
 * + w3 a3 for one row's four int8 weights packed in W (w0 in the low byte) and four
 * activations as halfword pairs A02 = (a0, a2), A13 = (a1, a3): SXTB16 of W gives
 * (w0, w2), of W rotated by 8 (w1, w3), and SMLAD adds both products of a pair. T0 and
 * T1 take the unpacked weights (either may be W itself, which is then overwritten;
 * T0 may not be W).
 */
	.macro sc_dsp_mac4 sum, w, t0, t1, a02, a13
	sxtb16 \t0, \w
	smlad \sum, \t0, \a02, \sum
	sxtb16 \t1, \w, ror #8
	smlad \sum, \t1, \a13, \sum
	.endm

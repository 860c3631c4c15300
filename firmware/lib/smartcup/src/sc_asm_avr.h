/*
 * sc_asm_avr.h: macros of the core's AVR asm (sc_dense_avr.S, sc_requant_avr.S,
 * sc_atan2_avr.S, sc_eq1_avr.S),
 * included inside each file's __AVR__ #if.
 *
 * sc_avr_func NAME: opens the function NAME, global, in its own section .text.NAME
 * (so that --gc-sections drops it when unused).
 * sc_avr_push R...: one PUSH per register, in the order given.
 * sc_avr_pop R...: one POP per register, in the reverse of the order given, so that
 * the epilogue names the same list as its prologue.
 * sc_avr_neg32 B0, B1, B2, B3: the 32-bit value in B3:B2:B1:B0 (B0 the low byte, each
 * an upper register r16..r31 for SBCI) negated modulo 2^32 in place: the three high
 * bytes complemented, the low byte negated, its borrow carried up by SBCI 0xff (7
 * cycles, no scratch register).
 */
	.macro sc_avr_func name
	.section .text.\name, "ax", @progbits
	.global \name
	.type \name, @function
\name:
	.endm

	.macro sc_avr_push regs:vararg
	.irp r, \regs
	push \r
	.endr
	.endm

	.macro sc_avr_neg32 b0, b1, b2, b3
	com \b3
	com \b2
	com \b1
	neg \b0
	sbci \b1, 0xff
	sbci \b2, 0xff
	sbci \b3, 0xff
	.endm

	.macro sc_avr_pop r, rest:vararg
	.ifnb \rest
	sc_avr_pop \rest
	.endif
	pop \r
	.endm

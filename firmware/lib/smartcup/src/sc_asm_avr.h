/*
 * sc_asm_avr.h: macros of the core's AVR kernels (sc_dense_avr.S, sc_requant_avr.S),
 * included inside each file's __AVR__ #if.
 *
 * sc_avr_func NAME: opens the function NAME, global, in its own section .text.NAME
 * (so that --gc-sections drops it when unused).
 * sc_avr_push R...: one PUSH per register, in the order given.
 * sc_avr_pop R...: one POP per register, in the reverse of the order given, so that
 * the epilogue names the same list as its prologue.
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

	.macro sc_avr_pop r, rest:vararg
	.ifnb \rest
	sc_avr_pop \rest
	.endif
	pop \r
	.endm

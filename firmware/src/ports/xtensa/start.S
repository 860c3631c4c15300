/*
 * Bare-metal start-up of the Xtensa images under qemu-system-xtensa -M sim (docs/firmware.md,
 * "Xtensa builds"). One file for both ABIs:
 *   __XTENSA_CALL0_ABI__ (GCC for the LX106, -cpu lx106): call0, no register windows;
 *   otherwise the windowed ABI (LLVM, llc -mcpu=esp32, -cpu sample_controller), with the
 *   window overflow/underflow handlers in the vector table.
 * Written for both GNU as and LLVM's assembler: literals are placed by hand (.long before the
 * L32R that loads them: L32R only reaches backwards) and simcall is emitted as its bytes
 * (LLVM's assembler has no mnemonic for it).
 *
 * Memory (xtensa.ld): the reset vector at 0x50000000 (sysrom0) jumps to _start; code and
 * constants follow in sysrom0; data, bss and the stack are in sysram0 (0x60000000).
 * Any exception, interrupt or debug event ends the run with exit status SC_XT_EXIT_TRAP.
 */
#include "sc_xt_abi.h"

/* simcall (QEMU semihosting: a2 = call, a3..a5 = arguments; a2 = result) */
#define SIMCALL .byte 0x00, 0x51, 0x00

/* special registers, by number (both assemblers accept the numeric form) */
#define SR_WINDOWBASE 72
#define SR_WINDOWSTART 73
#define SR_PS 230
#define SR_VECBASE 231
#define SR_ICOUNT 236
#define SR_ICOUNTLEVEL 237

#if defined(__XTENSA_CALL0_ABI__)
#define FN_ENTRY
#define FN_RET ret
/* PS: INTLEVEL 0, EXCM 0, UM 1 */
#define PS_RUN 0x20
#else
#define FN_ENTRY entry a1, 16
#define FN_RET retw
/* PS: INTLEVEL 0, EXCM 0, UM 1, WOE 1 (window overflow exceptions enabled) */
#define PS_RUN 0x40020
#endif

/* ---- reset vector: jump to _start --------------------------------------------------- */
    .section .ResetVector.text, "ax"
    .global _ResetVector
_ResetVector:
    j 1f
    .balign 4
.Lstart_addr:
    .long _start
1:
    l32r a2, .Lstart_addr
    jx a2

/* ---- vector table (VECBASE): every vector ends the run; windowed: spill/fill ---------- */
#define TRAP_EXIT              \
    movi a2, SC_XT_SYS_EXIT;   \
    movi a3, SC_XT_EXIT_TRAP;  \
    SIMCALL

    .section .VectorTable.text, "ax"
    .balign 1024
    .global _sc_xt_vecbase
_sc_xt_vecbase:
#if defined(__XTENSA_CALL0_ABI__)
    /* LX106 vector offsets: debug 0x10, NMI 0x20, kernel 0x30, user 0x50, double 0x70 */
    .org 0x10
    TRAP_EXIT
    .org 0x20
    TRAP_EXIT
    .org 0x30
    TRAP_EXIT
    .org 0x50
    TRAP_EXIT
    .org 0x70
    TRAP_EXIT
    .org 0x80
#else
    /* The register-window handlers of the Xtensa ISA (window overflow/underflow for call4,
     * call8 and call12 frames) at their standard offsets, then the other vectors of the
     * sample_controller core (0x180 .. 0x3C0). */
    .org 0x00 /* WindowOverflow4: spill a0..a3 below the callee's sp (a5) */
    s32e a0, a5, -16
    s32e a1, a5, -12
    s32e a2, a5, -8
    s32e a3, a5, -4
    rfwo
    .org 0x40 /* WindowUnderflow4 */
    l32e a0, a5, -16
    l32e a1, a5, -12
    l32e a2, a5, -8
    l32e a3, a5, -4
    rfwu
    .org 0x80 /* WindowOverflow8: a0..a3 below the callee's sp (a9), a4..a7 below the
               * caller's sp of this frame (read at a1 - 12) */
    s32e a0, a9, -16
    l32e a0, a1, -12
    s32e a1, a9, -12
    s32e a2, a9, -8
    s32e a3, a9, -4
    s32e a4, a0, -32
    s32e a5, a0, -28
    s32e a6, a0, -24
    s32e a7, a0, -20
    rfwo
    .org 0xC0 /* WindowUnderflow8 */
    l32e a1, a9, -12
    l32e a0, a9, -16
    l32e a7, a1, -12
    l32e a2, a9, -8
    l32e a4, a7, -32
    l32e a3, a9, -4
    l32e a5, a7, -28
    l32e a6, a7, -24
    l32e a7, a7, -20
    rfwu
    .org 0x100 /* WindowOverflow12 */
    s32e a0, a13, -16
    l32e a0, a1, -12
    s32e a1, a13, -12
    s32e a2, a13, -8
    s32e a3, a13, -4
    s32e a4, a0, -48
    s32e a5, a0, -44
    s32e a6, a0, -40
    s32e a7, a0, -36
    s32e a8, a0, -32
    s32e a9, a0, -28
    s32e a10, a0, -24
    s32e a11, a0, -20
    rfwo
    .org 0x140 /* WindowUnderflow12 */
    l32e a1, a13, -12
    l32e a0, a13, -16
    l32e a11, a1, -12
    l32e a2, a13, -8
    l32e a4, a11, -48
    l32e a8, a11, -32
    l32e a3, a13, -4
    l32e a5, a11, -44
    l32e a6, a11, -40
    l32e a7, a11, -36
    l32e a9, a11, -28
    l32e a10, a11, -24
    l32e a11, a11, -20
    rfwu
    .org 0x180 /* level-2 .. level-6 (debug) interrupts, NMI, kernel, user, double */
    TRAP_EXIT
    .org 0x1C0
    TRAP_EXIT
    .org 0x200
    TRAP_EXIT
    .org 0x240
    TRAP_EXIT
    .org 0x280
    TRAP_EXIT
    .org 0x2C0
    TRAP_EXIT
    .org 0x300
    TRAP_EXIT
    .org 0x340
    TRAP_EXIT
    .org 0x3C0
    TRAP_EXIT
    .org 0x400
#endif

/* ---- _start: stack, vectors, PS; then exit(sc_xt_main()) ------------------------------ */
    .section .text.sc_xt_start, "ax"
    .balign 4
.Lstack_top:
    .long _sc_xt_stack_top
.Lvecbase:
    .long _sc_xt_vecbase
.Lmain:
    .long sc_xt_main
.Lps_run:
    .long PS_RUN
    .global _start
_start:
#if !defined(__XTENSA_CALL0_ABI__)
    movi a2, 0
    wsr a2, SR_WINDOWBASE
    rsync
    movi a2, 1
    wsr a2, SR_WINDOWSTART
    rsync
#endif
    l32r a1, .Lstack_top
    l32r a2, .Lvecbase
    wsr a2, SR_VECBASE
    l32r a2, .Lmain
    l32r a3, .Lps_run
    wsr a3, SR_PS
    rsync
#if defined(__XTENSA_CALL0_ABI__)
    callx0 a2
    mov a3, a2 /* status: sc_xt_main's return value */
#else
    callx4 a2
    mov a3, a6 /* the callee's a2 is our a6 after call4 */
#endif
    movi a2, SC_XT_SYS_EXIT
    SIMCALL
1:
    j 1b

/* ---- uint32_t sc_xt_simcall(uint32_t call, uint32_t a, uint32_t b, uint32_t c) -------- */
    .section .text.sc_xt_simcall, "ax"
    .balign 4
    .global sc_xt_simcall
    .type sc_xt_simcall, @function
sc_xt_simcall:
    FN_ENTRY
    SIMCALL
    FN_RET
    .size sc_xt_simcall, . - sc_xt_simcall

/* ---- instruction counter (the ICOUNT debug register) ---------------------------------
 * void sc_xt_icount_on(void): ICOUNT = 0, count the instructions issued at every level
 * (ICOUNTLEVEL 15: exception handlers included, so the window overflow/underflow handlers
 * a call triggers are counted with it);
 * uint32_t sc_xt_icount(void): the instructions counted since; void sc_xt_icount_off(void). */
    .section .text.sc_xt_icount, "ax"
    .balign 4
    .global sc_xt_icount_on
    .type sc_xt_icount_on, @function
sc_xt_icount_on:
    FN_ENTRY
    movi a2, 0
    wsr a2, SR_ICOUNT
    movi a2, 15
    wsr a2, SR_ICOUNTLEVEL
    isync
    FN_RET
    .size sc_xt_icount_on, . - sc_xt_icount_on

    .balign 4
    .global sc_xt_icount_off
    .type sc_xt_icount_off, @function
sc_xt_icount_off:
    FN_ENTRY
    movi a2, 0
    wsr a2, SR_ICOUNTLEVEL
    isync
    FN_RET
    .size sc_xt_icount_off, . - sc_xt_icount_off

    .balign 4
    .global sc_xt_icount
    .type sc_xt_icount, @function
sc_xt_icount:
    FN_ENTRY
    rsr a2, SR_ICOUNT
    FN_RET
    .size sc_xt_icount, . - sc_xt_icount

    .section .note.GNU-stack, "", @progbits

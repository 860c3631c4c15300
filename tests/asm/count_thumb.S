/* Counter test cases that assemble for ARMv6-M and ARMv7E-M alike; each
   function's issued instruction count is written beside it. */
    .syntax unified
    .thumb
    .text

/* Conditional branch: r0 == 0 -> 0 in 3 instructions (cmp, beq taken, bx);
   else 9 in 4 (cmp, beq not taken, movs, bx). */
    .global t_bcond
    .type t_bcond, %function
    .thumb_func
t_bcond:
    cmp     r0, #0
    beq     1f
    movs    r0, #9
1:  bx      lr
    .size t_bcond, .-t_bcond

/* Returns through LDM to PC (pop {r4-r6, pc}) after a call through BLX: 7
   instructions (push, movs, ldr, blx, [movs, bx in t_leaf7], pop); returns 7. */
    .global t_ldmpc
    .type t_ldmpc, %function
    .thumb_func
t_ldmpc:
    push    {r4, r5, r6, lr}
    movs    r4, #1
    ldr     r3, =t_leaf7
    blx     r3
    pop     {r4, r5, r6, pc}
    .size t_ldmpc, .-t_ldmpc

    .type t_leaf7, %function
    .thumb_func
t_leaf7:
    movs    r0, #7
    bx      lr
    .size t_leaf7, .-t_leaf7
    .ltorg

/* Calls libgcc's unsigned division (r0 / r1); the count includes the helper. */
    .global t_udiv
    .type t_udiv, %function
    .thumb_func
t_udiv:
    push    {r4, lr}
    bl      __aeabi_uidiv
    pop     {r4, pc}
    .size t_udiv, .-t_udiv

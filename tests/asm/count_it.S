/* Counter test cases for Thumb-2 IT blocks (Cortex-M4). Each function's issued
   instruction count is written beside it; the IT instruction counts 1 and each
   slot of its block counts 1 whether its condition passes or fails. */
    .syntax unified
    .thumb
    .text

/* r0 == 0 -> 3, else 4; always 8 instructions. */
    .global t_itte
    .type t_itte, %function
    .thumb_func
t_itte:
    movs    r1, #0
    cmp     r0, #0
    itte    eq
    addeq   r1, r1, #1
    addeq   r1, r1, #2
    addne.w r1, r1, #4          /* 32-bit slot */
    mov     r0, r1
    bx      lr
    .size t_itte, .-t_itte

/* Four 32-bit slots, all failing when r0 == 0 (then returns 0) and all passing
   otherwise (returns r0 + 10); always 7 instructions. */
    .global t_itttt
    .type t_itttt, %function
    .thumb_func
t_itttt:
    cmp     r0, #0
    itttt   ne
    addne.w r0, r0, #1
    addne.w r0, r0, #2
    addne.w r0, r0, #3
    addne.w r0, r0, #4
    bx      lr
    .size t_itttt, .-t_itttt

/* n >= 1 passes of an ITE in a loop: r0 = sum over k = n..1 of (k odd ? 1 : 2);
   2 + 6n + 2 instructions. */
    .global t_itloop
    .type t_itloop, %function
    .thumb_func
t_itloop:
    movs    r1, #0
    nop
1:  tst     r0, #1
    ite     ne
    addne   r1, r1, #1
    addeq   r1, r1, #2
    subs    r0, r0, #1
    bne     1b
    mov     r0, r1
    bx      lr
    .size t_itloop, .-t_itloop

/* A return in the last IT slot: r0 == 0 -> 0 in 3 instructions (cmp, it, bxeq);
   else 5 in 5 (the failing bxeq, movs, bx). */
    .global t_itret
    .type t_itret, %function
    .thumb_func
t_itret:
    cmp     r0, #0
    it      eq
    bxeq    lr
    movs    r0, #5
    bx      lr
    .size t_itret, .-t_itret

/* An ITE then a pop to PC: r0 == 0 -> 1, else 2; 6 instructions either way
   (push, cmp, ite, both slots, pop). */
    .global t_itpop
    .type t_itpop, %function
    .thumb_func
t_itpop:
    push    {r4, lr}
    cmp     r0, #0
    ite     eq
    moveq   r0, #1
    movne   r0, #2
    pop     {r4, pc}
    .size t_itpop, .-t_itpop

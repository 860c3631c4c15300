/* Numbers shared by the Xtensa port's start-up (start.S) and its C code (main.c): the
 * QEMU semihosting calls used and the image's exit statuses (docs/firmware.md). */
#ifndef SC_XT_ABI_H
#define SC_XT_ABI_H

/* simcall numbers (a2) of QEMU's Xtensa semihosting */
#define SC_XT_SYS_EXIT 1  /* a3 = status: QEMU exits with it */
#define SC_XT_SYS_READ 3  /* a3 = fd, a4 = buffer, a5 = length; a2 = bytes read, 0 at EOF */
#define SC_XT_SYS_WRITE 4 /* a3 = fd, a4 = buffer, a5 = length; a2 = bytes written */

/* exit statuses of the image */
#define SC_XT_EXIT_OK 0       /* every request served, self-test passed */
#define SC_XT_EXIT_SELFTEST 1 /* the header's self-test failed */
#define SC_XT_EXIT_BAD_INPUT 2 /* unknown request or truncated input */
#define SC_XT_EXIT_TRAP 3     /* an exception, interrupt or debug event */
#define SC_XT_EXIT_IO 4       /* a semihosting write failed */

#endif /* SC_XT_ABI_H */

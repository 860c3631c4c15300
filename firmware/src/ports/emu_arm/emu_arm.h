/* Internals shared by the files of the emu-arm port. */
#ifndef EMU_ARM_H
#define EMU_ARM_H

#include <stdint.h>

#include "cmsdk.h"

#define EMU_ARM_STACK_PAINT 0xC5C5C5C5u

uint32_t emu_arm_stack_unused(void);
/* Microseconds since reset (board.c), wraps at 2^32. */
uint32_t emu_arm_micros(void);
/* Marks bus traffic: keeps the 1 ms wake-up tick running (board.c). */
void emu_arm_activity(void);

#endif /* EMU_ARM_H */

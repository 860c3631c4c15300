/* Internals shared by the files of the emu-arm port. */
#ifndef EMU_ARM_H
#define EMU_ARM_H

#include <stdint.h>

#include "cmsdk.h"

#define EMU_ARM_STACK_PAINT 0xC5C5C5C5u

uint32_t emu_arm_stack_unused(void);

#endif /* EMU_ARM_H */

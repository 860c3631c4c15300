# emu-arm: bare-metal Cortex-M4 image for QEMU `-M mps2-an386`.
#
#   make -C firmware emu-arm [BUILD=dir] [MODEL_HEADER_DIR=dir]
#     -> $(BUILD)/emu-arm/smartcup.elf
#   qemu-system-arm -M mps2-an386 -nographic -monitor none \
#     -serial tcp:127.0.0.1:PORT,server=on,wait=on,nodelay=on -kernel smartcup.elf
#
# EMU_ARM_APP_SRCS / EMU_ARM_APP_INC replace the application core (bring-up
# test programs); by default it is src/app/*.c. EMU_ARM_CORE_SRCS likewise
# for the C core (default lib/smartcup/src/*.c and *.S).

EMU_ARM_DIR := src/ports/emu_arm
EMU_ARM_OUT := $(BUILD)/emu-arm
EMU_ARM_CC ?= arm-none-eabi-gcc
EMU_ARM_SIZE ?= arm-none-eabi-size
EMU_ARM_APP_SRCS ?= $(wildcard $(APP_DIR)/*.c)
EMU_ARM_APP_INC ?= $(APP_DIR)
EMU_ARM_CORE_SRCS ?= $(wildcard $(CORE_DIR)/*.c) $(wildcard $(CORE_DIR)/*.S)
EMU_ARM_SRCS := $(wildcard $(EMU_ARM_DIR)/*.c) $(SIM_SRCS) $(EMU_ARM_CORE_SRCS) $(EMU_ARM_APP_SRCS)
EMU_ARM_OBJS := $(addprefix $(EMU_ARM_OUT)/obj/,$(patsubst %.S,%.o,$(EMU_ARM_SRCS:.c=.o)))
EMU_ARM_CFLAGS := $(WARN) -mcpu=cortex-m4 -mthumb -mfloat-abi=soft -O2 -g \
	-ffunction-sections -fdata-sections -MMD -MP \
	-Isrc -I$(EMU_ARM_DIR) -I$(EMU_ARM_APP_INC) -I$(CORE_DIR) -I$(MODEL_HEADER_DIR) \
	-DSMARTCUP_BOARD_EMU_ARM=1
EMU_ARM_LDFLAGS := -T $(EMU_ARM_DIR)/mps2_an386.ld -nostartfiles --specs=nano.specs \
	-Wl,--gc-sections -Wl,-Map=$(EMU_ARM_OUT)/smartcup.map

ALL_TARGETS += emu-arm
.PHONY: emu-arm
emu-arm: $(EMU_ARM_OUT)/smartcup.elf

$(EMU_ARM_OUT)/smartcup.elf: $(EMU_ARM_OBJS) $(EMU_ARM_DIR)/mps2_an386.ld
	$(EMU_ARM_CC) $(EMU_ARM_CFLAGS) $(EMU_ARM_LDFLAGS) -o $@ $(EMU_ARM_OBJS)
	$(EMU_ARM_SIZE) $@

$(EMU_ARM_OUT)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(EMU_ARM_CC) $(EMU_ARM_CFLAGS) -c -o $@ $<

# the policy's translation unit: its own include path (POLICY_INC, Makefile)
$(EMU_ARM_OUT)/obj/$(POLICY_SRC:.c=.o): $(POLICY_SRC) $(POLICY_HDRS)
	@mkdir -p $(dir $@)
	$(EMU_ARM_CC) $(filter-out -I%,$(EMU_ARM_CFLAGS)) $(POLICY_INC) -c -o $@ $<

$(EMU_ARM_OUT)/obj/%.o: %.S
	@mkdir -p $(dir $@)
	$(EMU_ARM_CC) $(EMU_ARM_CFLAGS) -c -o $@ $<

-include $(EMU_ARM_OBJS:.o=.d)

help::
	@echo "  emu-arm     Cortex-M4 image for QEMU mps2-an386 -> $(EMU_ARM_OUT)/smartcup.elf"

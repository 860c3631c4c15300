# Arduino port for the ATmega328P (Uno, and the emulated Uno "emu-avr", which
# runs the very same .elf/.hex) built without PlatformIO: avr-gcc against
# Debian's Arduino AVR core (package arduino-core-avr), like [env:uno].
#
#   make -C firmware uno            -> $(BUILD)/uno/smartcup.elf, .hex, size report
#   make -C firmware simavr-runner  -> $(BUILD)/tools/simavr_runner
#
# Arduino core and Wire sources are compiled with their own lenient flags (as
# the Arduino IDE does, minus LTO); our C code (app, core library) with
# $(WARN) = -std=c99 -Wall -Wextra -Werror -pedantic, and the Arduino port's
# C++ with -Wall -Wextra -Werror.

ARDUINO_AVR ?= /usr/share/arduino/hardware/arduino/avr
AVR_CC ?= avr-gcc
AVR_CXX ?= avr-g++
AVR_OBJCOPY ?= avr-objcopy
AVR_SIZE ?= avr-size
AVR_APP_DIR ?= $(APP_DIR)
# Uno budget: 32 KiB flash minus the 0.5 KiB optiboot bootloader, 2 KiB SRAM.
UNO_FLASH_MAX := 32256
UNO_RAM_MAX := 2048
# HardwareSerial RX ring (the core's default is 64 bytes): requests arriving while a
# sensor cycle or a PREDICT batch keeps the loop busy must not overflow it.
UNO_SERIAL_RX ?= 128
# The TWI driver's three buffers (the core's default is 32 bytes each): the largest
# transaction of the sensor cycle is 4 bytes (an MPRLS read), so 8 leave 72 bytes of
# RAM to the stack.
UNO_TWI_BUFFER ?= 8

UNO_DIR := $(BUILD)/uno
ARD_CORE := $(ARDUINO_AVR)/cores/arduino
ARD_VARIANT := $(ARDUINO_AVR)/variants/standard
ARD_WIRE := $(ARDUINO_AVR)/libraries/Wire/src
PORT_DIR := src/ports/arduino

AVR_TARGET := -mmcu=atmega328p -DF_CPU=16000000L -DARDUINO=10807 -DARDUINO_AVR_UNO \
	-DSERIAL_RX_BUFFER_SIZE=$(UNO_SERIAL_RX) -DTWI_BUFFER_LENGTH=$(UNO_TWI_BUFFER) \
	-DARDUINO_ARCH_AVR
AVR_OPT := -Os -g -ffunction-sections -fdata-sections
AVR_ARD_INC := -I $(ARD_CORE) -I $(ARD_VARIANT) -I $(ARD_WIRE) \
	-I $(ARD_WIRE)/utility
AVR_OUR_INC := -I src -I $(AVR_APP_DIR) -I $(CORE_DIR) -I $(MODEL_HEADER_DIR) -I $(PORT_DIR)

ARD_C_FLAGS := $(AVR_TARGET) $(AVR_OPT) -std=gnu11 -w $(AVR_ARD_INC)
ARD_CXX_FLAGS := $(AVR_TARGET) $(AVR_OPT) -std=gnu++11 -w -fpermissive -fno-exceptions \
	-fno-threadsafe-statics -DDECIMAL_DIG=__DECIMAL_DIG__ $(AVR_ARD_INC)
ARD_S_FLAGS := $(AVR_TARGET) -x assembler-with-cpp $(AVR_ARD_INC)
OUR_C_FLAGS := $(AVR_TARGET) $(AVR_OPT) $(WARN) $(AVR_OUR_INC) $(AVR_ARD_INC)
OUR_CXX_FLAGS := $(AVR_TARGET) $(AVR_OPT) -std=gnu++11 -Wall -Wextra -Werror -fno-exceptions \
	-fno-threadsafe-statics $(AVR_OUR_INC) $(AVR_ARD_INC)

ARD_SRCS := $(wildcard $(ARD_CORE)/*.c $(ARD_CORE)/*.cpp $(ARD_CORE)/*.S) \
	$(ARD_WIRE)/Wire.cpp $(ARD_WIRE)/utility/twi.c
OUR_C_SRCS := $(wildcard $(AVR_APP_DIR)/*.c) $(wildcard $(CORE_DIR)/*.c) \
	$(wildcard $(PORT_DIR)/*.c)
OUR_S_SRCS := $(wildcard $(CORE_DIR)/*.S)
OUR_CXX_SRCS := $(wildcard $(PORT_DIR)/*.cpp)

ard_obj = $(UNO_DIR)/arduino/$(notdir $(1)).o
our_obj = $(UNO_DIR)/obj/$(subst /,_,$(subst $(abspath .)/,,$(abspath $(1)))).o
ARD_OBJS := $(foreach s,$(ARD_SRCS),$(call ard_obj,$(s)))
OUR_OBJS := $(foreach s,$(OUR_C_SRCS) $(OUR_S_SRCS) $(OUR_CXX_SRCS),$(call our_obj,$(s)))
UNO_DEPS := $(wildcard $(AVR_APP_DIR)/*.h $(CORE_DIR)/*.h $(MODEL_HEADER_DIR)/*.h \
	$(PORT_DIR)/*.h src/hal.h)

define ard_rule
$(call ard_obj,$(1)): $(1)
	@mkdir -p $$(dir $$@)
	$$(if $$(filter %.c,$(1)),$(AVR_CC) $(ARD_C_FLAGS),$$(if $$(filter %.S,$(1)),$(AVR_CC) $(ARD_S_FLAGS),$(AVR_CXX) $(ARD_CXX_FLAGS))) -c $$< -o $$@
endef
define our_rule
$(call our_obj,$(1)): $(1) $(UNO_DEPS)
	@mkdir -p $$(dir $$@)
	$$(if $$(filter %.c %.S,$(1)),$(AVR_CC) $(OUR_C_FLAGS),$(AVR_CXX) $(OUR_CXX_FLAGS)) -c $$< -o $$@
endef
$(foreach s,$(ARD_SRCS),$(eval $(call ard_rule,$(s))))
$(foreach s,$(filter-out $(POLICY_SRC),$(OUR_C_SRCS)) $(OUR_S_SRCS) $(OUR_CXX_SRCS),$(eval $(call our_rule,$(s))))
# the policy's translation unit: its own include path (POLICY_INC, Makefile)
$(call our_obj,$(POLICY_SRC)): $(POLICY_SRC) $(UNO_DEPS) $(POLICY_HDRS)
	@mkdir -p $(dir $@)
	$(AVR_CC) $(AVR_TARGET) $(AVR_OPT) $(WARN) $(POLICY_INC) -c $< -o $@

.PHONY: uno uno-size simavr-runner
uno: $(UNO_DIR)/smartcup.hex uno-size

$(UNO_DIR)/smartcup.elf: $(OUR_OBJS) $(ARD_OBJS)
	$(AVR_CXX) -mmcu=atmega328p -Os -Wl,--gc-sections -o $@ $(OUR_OBJS) $(ARD_OBJS) -lm

$(UNO_DIR)/smartcup.hex: $(UNO_DIR)/smartcup.elf
	$(AVR_OBJCOPY) -O ihex -R .eeprom $< $@

# Size report; fails when the image does not fit the Uno.
uno-size: $(UNO_DIR)/smartcup.elf
	@$(AVR_SIZE) -A $< | awk -v fmax=$(UNO_FLASH_MAX) -v rmax=$(UNO_RAM_MAX) \
	  '$$1==".text"{t=$$2} $$1==".data"{d=$$2} $$1==".bss"{b=$$2} $$1==".noinit"{n=$$2} \
	  END{f=t+d; r=d+b+n; \
	  printf "uno: flash %d of %d bytes (%d free), static RAM %d of %d bytes (%d free for stack)\n", \
	    f, fmax, fmax-f, r, rmax, rmax-r; if (f>fmax || r>rmax) exit 1}'

# ---- the simavr runner (host tool) ---------------------------------------------
RUNNER_DIR := tools/simavr_runner
RUNNER_BIN := $(BUILD)/tools/simavr_runner
simavr-runner: $(RUNNER_BIN)
$(RUNNER_BIN): $(RUNNER_DIR)/runner.c $(SIM_SRCS) $(SIM_HDRS) $(APP_DIR)/sc_proto.h
	@mkdir -p $(dir $@)
	$(CC) $(WARN) -O2 -Isrc -o $@ $(RUNNER_DIR)/runner.c $(SIM_SRCS) \
	  -lsimavrparts -lsimavr -lpthread -lutil

ALL_TARGETS += uno simavr-runner
help::
	@echo "  uno            Arduino port for the ATmega328P (Uno / emu-avr): $(UNO_DIR)/smartcup.hex"
	@echo "  simavr-runner  simavr runner with the emulated mux + one MPRLS per chamber (--chambers): $(RUNNER_BIN)"

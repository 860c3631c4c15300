# The portable C core (lib/smartcup/src) + model header: compile checks and sizes
# for the five targets (host gcc and clang, Cortex-M0+, Cortex-M4, ATmega328P).
#
#   make -C firmware core-sizes [MODEL_HEADER_DIR=dir]   build all, print flash/RAM
#   make -C firmware core-<target>                      one target (see CORE_TARGETS)
#
# Cross targets are linked without libc (-nostdlib ... -lgcc) with --gc-sections and
# the API functions as roots, so `size` counts exactly the core, the model tables and
# the libgcc helpers they pull in. flash = text + data, RAM = data + bss (stack not
# included: the MLP keeps its buffers on the stack).

CORE_SRCS := $(sort $(wildcard $(CORE_DIR)/*.c)) $(sort $(wildcard $(CORE_DIR)/*.S))
CORE_HDRS := $(wildcard $(CORE_DIR)/*.h) $(MODEL_HEADER_DIR)/smartcup_model.h \
             $(wildcard $(MODEL_HEADER_DIR)/smartcup_model_dsp.h)
CORE_OUT := $(BUILD)/core
CORE_CFLAGS := $(WARN) -ffunction-sections -fdata-sections -I$(CORE_DIR) -I$(MODEL_HEADER_DIR)
CORE_ROOTS := sc_atan2_cdeg sc_eq1_predict sc_mlp_predict sc_mlp_predict_ref sc_mlp_trace \
              sc_model_info sc_selftest
CORE_LDROOTS := -Wl,--gc-sections -Wl,-e,sc_mlp_predict $(foreach s,$(CORE_ROOTS),-Wl,-u,$(s))

CORE_TARGETS := host-gcc host-clang m0plus-Os m0plus-O2 m4-Os m4-O2 avr-Os

CORE_CC_host-gcc := gcc
CORE_FL_host-gcc := -O2
CORE_CC_host-clang := clang
CORE_FL_host-clang := -O2
CORE_CC_m0plus-Os := arm-none-eabi-gcc
CORE_FL_m0plus-Os := -mcpu=cortex-m0plus -mthumb -Os
CORE_CC_m0plus-O2 := arm-none-eabi-gcc
CORE_FL_m0plus-O2 := -mcpu=cortex-m0plus -mthumb -O2
CORE_CC_m4-Os := arm-none-eabi-gcc
CORE_FL_m4-Os := -mcpu=cortex-m4 -mthumb -Os
CORE_CC_m4-O2 := arm-none-eabi-gcc
CORE_FL_m4-O2 := -mcpu=cortex-m4 -mthumb -O2
CORE_CC_avr-Os := avr-gcc
CORE_FL_avr-Os := -mmcu=atmega328p -Os
CORE_SIZE_avr-Os := avr-size

# host targets: objects only (a compile check; host sizes are of the objects)
define core_host_rule
$(CORE_OUT)/$(1)/core.o: $(CORE_SRCS) $(CORE_HDRS)
	@mkdir -p $$(@D)
	$$(CORE_CC_$(1)) $$(CORE_CFLAGS) $$(CORE_FL_$(1)) -r -nostdlib $(CORE_SRCS) -o $$@
core-$(1): $(CORE_OUT)/$(1)/core.o
endef

define core_cross_rule
$(CORE_OUT)/$(1)/core.elf: $(CORE_SRCS) $(CORE_HDRS)
	@mkdir -p $$(@D)
	$$(CORE_CC_$(1)) $$(CORE_CFLAGS) $$(CORE_FL_$(1)) -nostdlib $(CORE_LDROOTS) $(CORE_SRCS) -lgcc -o $$@
core-$(1): $(CORE_OUT)/$(1)/core.elf
endef

$(foreach t,host-gcc host-clang,$(eval $(call core_host_rule,$(t))))
$(foreach t,m0plus-Os m0plus-O2 m4-Os m4-O2 avr-Os,$(eval $(call core_cross_rule,$(t))))

CORE_FILE_host-gcc := core.o
CORE_FILE_host-clang := core.o

.PHONY: core-all core-sizes $(addprefix core-,$(CORE_TARGETS))
core-all: $(addprefix core-,$(CORE_TARGETS))

# One line per target: "<target> flash=<text+data> ram=<data+bss> text= data= bss=", from
# `size -A`: text = .text* + .rodata*, data = .data*, bss = .bss* (linker padding sections
# such as ARM's .persistent are not counted: they hold no core variable).
core-sizes: core-all
	@for t in $(CORE_TARGETS); do \
	  f=$(CORE_OUT)/$$t/core.elf; [ -f $$f ] || f=$(CORE_OUT)/$$t/core.o; \
	  sz=size; case $$t in avr-*) sz=avr-size;; m*) sz=arm-none-eabi-size;; esac; \
	  $$sz -A $$f | awk -v t=$$t ' \
	    $$1 ~ /^\.(text|rodata|progmem)/ {tx += $$2} \
	    $$1 ~ /^\.data/ {dt += $$2} \
	    $$1 ~ /^\.bss/ {bs += $$2} \
	    END {printf "%-12s flash=%d ram=%d text=%d data=%d bss=%d\n", t, tx+dt, dt+bs, tx, dt, bs}'; \
	done

ALL_TARGETS += core-all
help::
	@echo "  core-all / core-sizes   C core + model header for host gcc/clang, Cortex-M0+/M4 (-Os/-O2), ATmega328P"

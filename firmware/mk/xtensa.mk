# Xtensa builds of the C core + model header (docs/firmware.md, "Xtensa builds"), run
# under qemu-system-xtensa -M sim. Two compilers, two ABIs:
#   gcc   xtensa-lx106-elf-gcc (GCC 12, the LX106 core, call0 ABI)       -cpu lx106
#   llvm  clang-22 -> LLVM IR -> llc-22 -mcpu=esp32 -mattr=-mul32high (windowed ABI, the
#         ESP32 family's) -> llvm-mc-22, linked by xtensa-lx106-elf-ld   -cpu sample_controller
# (clang's own object emission fails on the core: "fixup value must be 4-byte aligned";
# the IR -> llc -> assembler route does not.) The image is the port src/ports/xtensa
# (start-up, semihosting requests, the integer helpers libgcc lacks) + the core's C files.
#
#   make -C firmware xtensa            both images: $(BUILD)/xtensa/<cc>/sc_xtensa.elf
#   make -C firmware xtensa-check      both, then run each under QEMU: self-test, exit 0
#   make -C firmware xtensa-core-<cc>  the core alone ($(BUILD)/xtensa/<cc>/core.elf, roots
#                                      XT_CORE_ROOTS, default every API function) for sizes
#   make -C firmware xtensa-sizes      code (.text + .literal), tables (.rodata), RAM
#
# XT_OPT: the optimisation flag (default -O2; the bench also builds -Os). A build with
# another XT_OPT, TEST_MUTANTS or XT_CORE_ROOTS needs its own BUILD directory (make tracks
# files, not flags); smartcup.hil.xtensa keeps one per configuration in its cache.

XT_GCC ?= xtensa-lx106-elf-gcc
XT_LD ?= xtensa-lx106-elf-ld
XT_SIZE ?= xtensa-lx106-elf-size
XT_CLANG ?= clang-22
XT_LLC ?= llc-22
XT_MC ?= llvm-mc-22
XT_QEMU ?= qemu-system-xtensa
XT_OPT ?= -O2
XT_OUT := $(BUILD)/xtensa
XT_PORT := src/ports/xtensa
XT_LDS := $(XT_PORT)/xtensa.ld
# the core's C files (its .S files hold ARM kernels only)
XT_CORE_C := $(sort $(wildcard $(CORE_DIR)/*.c))
XT_PORT_C := $(XT_PORT)/main.c $(XT_PORT)/sc_xt_libgcc.c
XT_HDRS := $(wildcard $(CORE_DIR)/*.h $(XT_PORT)/*.h) $(MODEL_HEADER_DIR)/smartcup_model.h
XT_CORE_ROOTS ?= $(CORE_ROOTS)
XT_CFLAGS := $(WARN) $(XT_OPT) -ffreestanding -ffunction-sections -fdata-sections \
	-I$(CORE_DIR) -I$(MODEL_HEADER_DIR) -I$(XT_PORT)
XT_LLC_FLAGS := -mtriple=xtensa -mcpu=esp32 -mattr=-mul32high -O2 -function-sections \
	-data-sections
XT_QEMU_gcc := $(XT_QEMU) -M sim -cpu lx106
XT_QEMU_llvm := $(XT_QEMU) -M sim -cpu sample_controller
XT_QEMU_FLAGS := -display none -serial none -monitor none -semihosting
XT_CORE_LD := -Wl,--gc-sections -Wl,-z,noexecstack -Wl,-e,sc_mlp_predict $(foreach s,$(XT_CORE_ROOTS),-Wl,-u,$(s))

# ---- GCC (call0) ----------------------------------------------------------------------
$(XT_OUT)/gcc/sc_xtensa.elf: $(XT_PORT)/start.S $(XT_PORT_C) $(XT_CORE_C) $(XT_HDRS) $(XT_LDS)
	@mkdir -p $(@D)
	$(XT_GCC) $(XT_CFLAGS) -nostdlib -T $(XT_LDS) -Wl,--gc-sections -Wl,-z,noexecstack $(XT_PORT)/start.S \
	  $(XT_PORT_C) $(XT_CORE_C) -lgcc -o $@

$(XT_OUT)/gcc/core.elf: $(XT_CORE_C) $(XT_PORT)/sc_xt_libgcc.c $(XT_HDRS) $(XT_LDS)
	@mkdir -p $(@D)
	$(XT_GCC) $(XT_CFLAGS) -nostdlib -T $(XT_LDS) $(XT_CORE_LD) $(XT_CORE_C) \
	  $(XT_PORT)/sc_xt_libgcc.c -lgcc -o $@

# ---- LLVM (windowed): each C file through IR, llc and the assembler ------------------
xt_llvm_obj = $(XT_OUT)/llvm/obj/$(basename $(notdir $(1))).o
define xt_llvm_rule
$(call xt_llvm_obj,$(1)): $(1) $(XT_HDRS)
	@mkdir -p $$(@D)
	$(XT_CLANG) --target=xtensa $(XT_CFLAGS) -emit-llvm -S $$< -o $$(@:.o=.ll)
	$(XT_LLC) $(XT_LLC_FLAGS) $$(@:.o=.ll) -o $$(@:.o=.s)
	$(XT_MC) -triple=xtensa -mcpu=esp32 -filetype=obj $$(@:.o=.s) -o $$@
endef
$(foreach s,$(XT_PORT_C) $(XT_CORE_C),$(eval $(call xt_llvm_rule,$(s))))

$(XT_OUT)/llvm/obj/start.o: $(XT_PORT)/start.S $(XT_PORT)/sc_xt_abi.h
	@mkdir -p $(@D)
	$(XT_CLANG) --target=xtensa -E -P -I$(XT_PORT) $< -o $(@:.o=.s)
	$(XT_MC) -triple=xtensa -mcpu=esp32 -filetype=obj $(@:.o=.s) -o $@

XT_LLVM_CORE_OBJS := $(foreach s,$(XT_CORE_C),$(call xt_llvm_obj,$(s)))
XT_LLVM_OBJS := $(XT_OUT)/llvm/obj/start.o \
	$(foreach s,$(XT_PORT_C),$(call xt_llvm_obj,$(s))) $(XT_LLVM_CORE_OBJS)

$(XT_OUT)/llvm/sc_xtensa.elf: $(XT_LLVM_OBJS) $(XT_LDS)
	$(XT_LD) -T $(XT_LDS) --gc-sections $(XT_LLVM_OBJS) -o $@

$(XT_OUT)/llvm/core.elf: $(XT_LLVM_CORE_OBJS) $(call xt_llvm_obj,$(XT_PORT)/sc_xt_libgcc.c) $(XT_LDS)
	$(XT_LD) -T $(XT_LDS) --gc-sections -e sc_mlp_predict $(addprefix -u ,$(XT_CORE_ROOTS)) \
	  $(XT_LLVM_CORE_OBJS) $(call xt_llvm_obj,$(XT_PORT)/sc_xt_libgcc.c) -o $@

# ---- targets --------------------------------------------------------------------------
.PHONY: xtensa xtensa-gcc xtensa-llvm xtensa-check xtensa-core-gcc xtensa-core-llvm xtensa-sizes
xtensa-gcc: $(XT_OUT)/gcc/sc_xtensa.elf
xtensa-llvm: $(XT_OUT)/llvm/sc_xtensa.elf
xtensa: xtensa-gcc xtensa-llvm
xtensa-core-gcc: $(XT_OUT)/gcc/core.elf
xtensa-core-llvm: $(XT_OUT)/llvm/core.elf

# empty input: the image runs the self-test, prints its line and exits 0 when it passed
xtensa-check: xtensa
	@for cc in gcc llvm; do \
	  q="$(XT_QEMU_gcc)"; [ $$cc = llvm ] && q="$(XT_QEMU_llvm)"; \
	  timeout 60 $$q $(XT_QEMU_FLAGS) -kernel $(XT_OUT)/$$cc/sc_xtensa.elf </dev/null \
	    || { echo "xtensa-$$cc: exit status $$?"; exit 1; }; \
	done

# One line per compiler: code = .text + .literal (instructions and their literal pools),
# tables = .rodata (model tables, self-test vectors, constants), ram = .data + .bss.
xtensa-sizes: xtensa-core-gcc xtensa-core-llvm
	@for cc in gcc llvm; do \
	  $(XT_SIZE) -A $(XT_OUT)/$$cc/core.elf | awk -v t=xtensa-$$cc ' \
	    $$1 ~ /^\.(text|literal)/ {c += $$2} $$1 ~ /^\.rodata/ {r += $$2} \
	    $$1 ~ /^\.(data|bss)/ {d += $$2} \
	    END {printf "%-12s code=%d tables=%d ram=%d\n", t, c, r, d}'; \
	done

ALL_TARGETS += xtensa
help::
	@echo "  xtensa / xtensa-check   C core for Xtensa (GCC lx106 call0, LLVM esp32 windowed); run the self-test under QEMU"
	@echo "  xtensa-sizes            Xtensa code/table/RAM bytes of the core + model"

# libFuzzer targets on the host port (firmware/fuzz/): the frame receiver and
# the command dispatcher, with ASan + UBSan, on the host port's simulated
# I2C bus and a virtual clock (fuzz/fuzz_hal.c). Needs clang and
# libclang-rt-14-dev.
#
#   make -C firmware fuzz              -> $(BUILD)/fuzz/fuzz_frame, fuzz_dispatch
#   make -C firmware fuzz-run FUZZ_TARGET=fuzz_frame FUZZ_SECONDS=60
#                                      runs one target on a scratch copy of its
#                                      seed corpus (fuzz/corpus/<target>/)
#   make -C firmware fuzz-cov          coverage build + llvm-cov report of the
#                                      corpus in FUZZ_COV_CORPUS (default: seeds)
# MODEL_HEADER_DIR=dir builds the targets for the image of dir's model header (any
# chamber count 3..8; give it its own BUILD).

FUZZ_CC ?= clang
FUZZ_DIR := fuzz
FUZZ_OUT := $(BUILD)/fuzz
FUZZ_TARGETS := fuzz_frame fuzz_dispatch
FUZZ_SAN := -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
	-fno-omit-frame-pointer
FUZZ_INC := -Isrc -I$(APP_DIR) -Isrc/ports/host -I$(CORE_DIR) -I$(MODEL_HEADER_DIR) -I$(FUZZ_DIR)
FUZZ_CFLAGS := $(WARN) -g -O1 $(FUZZ_INC)
# The checker, the fuzz HAL and the C core (its arithmetic is verified against
# the Python reference elsewhere; SELFTEST would otherwise eat most of the time)
# carry ASan + UBSan but no coverage instrumentation; the app core and the
# simulated bus carry both.
FUZZ_CORE_SRCS := $(sort $(wildcard $(CORE_DIR)/*.c))
FUZZ_CHECK := $(FUZZ_DIR)/fuzz_hal.c $(FUZZ_DIR)/fuzz_common.c
FUZZ_COMMON := $(SIM_BUS_SRCS)
FUZZ_APP_ALL := $(sort $(wildcard $(APP_DIR)/*.c))
FUZZ_APP_fuzz_frame := $(FUZZ_APP_ALL)
FUZZ_APP_fuzz_dispatch := $(FUZZ_APP_ALL)
FUZZ_DEPS := $(wildcard $(FUZZ_DIR)/*.h src/*.h $(APP_DIR)/*.h $(APP_DIR)/*.c src/ports/host/*.h \
	$(SIM_HDRS) \
	$(CORE_DIR)/*.h) $(MODEL_HEADER_DIR)/smartcup_model.h $(FUZZ_COMMON) $(FUZZ_CHECK) $(FUZZ_CORE_SRCS) mk/fuzz.mk
FUZZ_NOCOV := -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer

FUZZ_CORE_OBJS := $(patsubst $(CORE_DIR)/%.c,$(FUZZ_OUT)/core/%.o,$(FUZZ_CORE_SRCS))
FUZZ_CHECK_OBJS := $(FUZZ_OUT)/fuzz_hal.o $(FUZZ_OUT)/fuzz_common.o $(FUZZ_CORE_OBJS)
FUZZ_CHECK_COV := $(FUZZ_OUT)/cov/fuzz_hal.o $(FUZZ_OUT)/cov/fuzz_common.o \
	$(patsubst $(CORE_DIR)/%.c,$(FUZZ_OUT)/cov/core/%.o,$(FUZZ_CORE_SRCS))
$(FUZZ_OUT)/core/%.o: $(CORE_DIR)/%.c $(FUZZ_DEPS)
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_CFLAGS) $(FUZZ_NOCOV) -c $< -o $@
$(FUZZ_OUT)/cov/core/%.o: $(CORE_DIR)/%.c $(FUZZ_DEPS)
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_CFLAGS) -c $< -o $@
$(FUZZ_OUT)/%.o: $(FUZZ_DIR)/%.c $(FUZZ_DEPS)
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_CFLAGS) $(FUZZ_NOCOV) -c $< -o $@
$(FUZZ_OUT)/cov/%.o: $(FUZZ_DIR)/%.c $(FUZZ_DEPS)
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_CFLAGS) -c $< -o $@

define fuzz_rule
$(FUZZ_OUT)/$(1): $(FUZZ_DIR)/$(1).c $(FUZZ_DEPS) $(FUZZ_CHECK_OBJS)
	@mkdir -p $$(@D)
	$(FUZZ_CC) $(FUZZ_CFLAGS) $(FUZZ_SAN) $(FUZZ_DIR)/$(1).c $(FUZZ_APP_$(1)) $(FUZZ_COMMON) \
	  $(FUZZ_CHECK_OBJS) -o $$@
$(FUZZ_OUT)/cov/$(1): $(FUZZ_DIR)/$(1).c $(FUZZ_DEPS) $(FUZZ_CHECK_COV)
	@mkdir -p $$(@D)
	$(FUZZ_CC) $(FUZZ_CFLAGS) -fsanitize=fuzzer -fprofile-instr-generate -fcoverage-mapping \
	  $(FUZZ_DIR)/$(1).c $(FUZZ_APP_$(1)) $(FUZZ_COMMON) $(FUZZ_CHECK_COV) -o $$@
endef
$(foreach t,$(FUZZ_TARGETS),$(eval $(call fuzz_rule,$(t))))

FUZZ_TARGET ?= fuzz_frame
FUZZ_SECONDS ?= 60
FUZZ_COV_CORPUS ?= $(FUZZ_DIR)/corpus
LLVM_PROFDATA ?= llvm-profdata
LLVM_COV ?= llvm-cov

.PHONY: fuzz fuzz-run fuzz-cov
fuzz: $(addprefix $(FUZZ_OUT)/,$(FUZZ_TARGETS))

fuzz-run: $(FUZZ_OUT)/$(FUZZ_TARGET)
	@rm -rf $(FUZZ_OUT)/work/$(FUZZ_TARGET) && mkdir -p $(FUZZ_OUT)/work/$(FUZZ_TARGET)
	cp $(FUZZ_DIR)/corpus/$(FUZZ_TARGET)/* $(FUZZ_OUT)/work/$(FUZZ_TARGET)/
	$(FUZZ_OUT)/$(FUZZ_TARGET) -max_total_time=$(FUZZ_SECONDS) -jobs=1 -workers=1 \
	  -artifact_prefix=$(FUZZ_OUT)/ -print_final_stats=1 $(FUZZ_OUT)/work/$(FUZZ_TARGET)

# Line/region coverage of the app core over a corpus (seeds, or the output
# corpus of a long run: FUZZ_COV_CORPUS=dir holding one subdirectory per target).
fuzz-cov: $(addprefix $(FUZZ_OUT)/cov/,$(FUZZ_TARGETS))
	@for t in $(FUZZ_TARGETS); do \
	  LLVM_PROFILE_FILE=$(FUZZ_OUT)/cov/$$t.profraw $(FUZZ_OUT)/cov/$$t -runs=0 \
	    $(FUZZ_COV_CORPUS)/$$t >/dev/null 2>&1 || exit 1; \
	  $(LLVM_PROFDATA) merge -sparse $(FUZZ_OUT)/cov/$$t.profraw -o $(FUZZ_OUT)/cov/$$t.profdata; \
	  echo "== $$t"; \
	  $(LLVM_COV) report $(FUZZ_OUT)/cov/$$t -instr-profile=$(FUZZ_OUT)/cov/$$t.profdata \
	    $(FUZZ_DIR)/$$t.c $(APP_DIR) $(SIM_BUS_SRCS); \
	done

help::
	@echo "  fuzz / fuzz-run / fuzz-cov  libFuzzer targets (receiver, dispatcher) under ASan+UBSan"

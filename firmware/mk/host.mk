# Host (POSIX) port: the application core + simulated I2C bus, and C unit tests.
#
#   make -C firmware host          -> $(BUILD)/host/smartcup_host
#   make -C firmware host-asan     -> $(BUILD)/host-asan/smartcup_host (ASan + UBSan)
#   make -C firmware host-tests    builds and runs the C unit tests (firmware/tests/)
#                                  under -fsanitize=undefined,address; with
#                                  MODEL_HEADER_DIR=dir for the image of dir's model
#                                  header (any chamber count 3..8; use its own BUILD)
#
# HOST_CORE_SRCS / HOST_CORE_INC: the C core sources and include flags (default: the
# real core in lib/smartcup/src and MODEL_HEADER_DIR).

HOST_CC ?= cc
HOST_APP_SRCS = $(sort $(wildcard $(APP_DIR)/*.c))
HOST_PORT_SRCS = src/ports/host/hal_host.c $(SIM_BUS_SRCS) src/ports/host/main.c
HOST_CORE_SRCS ?= $(sort $(wildcard $(CORE_DIR)/*.c)) $(sort $(wildcard $(CORE_DIR)/*.S))
HOST_CORE_INC ?= -I$(CORE_DIR) -I$(MODEL_HEADER_DIR)
HOST_INC = -Isrc -I$(APP_DIR) -Isrc/ports/host $(HOST_CORE_INC)
HOST_HDRS = $(wildcard src/*.h $(APP_DIR)/*.h src/ports/host/*.h $(CORE_DIR)/*.h) $(SIM_HDRS) \
            $(wildcard $(MODEL_HEADER_DIR)/smartcup_model.h)
HOST_CFLAGS ?= -O2 -g
HOST_SAN := -fsanitize=undefined,address -fno-sanitize-recover=all -fno-omit-frame-pointer
HOST_TEST_SRCS = $(sort $(wildcard tests/*.c))

# the host images: the policy's translation unit compiled on its own (POLICY_INC)
HOST_IMG_APP_SRCS = $(filter-out $(POLICY_SRC),$(HOST_APP_SRCS))
HOST_POLICY_DEPS = $(POLICY_SRC) $(APP_DIR)/sc_policy.h $(wildcard $(CORE_DIR)/*.c $(CORE_DIR)/*.h) \
                   $(POLICY_HDRS)

$(BUILD)/host/sc_policy.o: $(HOST_POLICY_DEPS)
	@mkdir -p $(@D)
	$(HOST_CC) $(WARN) $(HOST_CFLAGS) $(POLICY_INC) -c $(POLICY_SRC) -o $@

$(BUILD)/host-asan/sc_policy.o: $(HOST_POLICY_DEPS)
	@mkdir -p $(@D)
	$(HOST_CC) $(WARN) -O1 -g $(HOST_SAN) $(POLICY_INC) -c $(POLICY_SRC) -o $@

$(BUILD)/host/smartcup_host: $(HOST_APP_SRCS) $(HOST_PORT_SRCS) $(HOST_CORE_SRCS) $(HOST_HDRS) \
                             $(BUILD)/host/sc_policy.o
	@mkdir -p $(@D)
	$(HOST_CC) $(WARN) $(HOST_CFLAGS) $(HOST_INC) $(HOST_IMG_APP_SRCS) $(HOST_PORT_SRCS) \
	  $(HOST_CORE_SRCS) $(BUILD)/host/sc_policy.o -o $@

$(BUILD)/host-asan/smartcup_host: $(HOST_APP_SRCS) $(HOST_PORT_SRCS) $(HOST_CORE_SRCS) \
                                  $(HOST_HDRS) $(BUILD)/host-asan/sc_policy.o
	@mkdir -p $(@D)
	$(HOST_CC) $(WARN) -O1 -g $(HOST_SAN) $(HOST_INC) $(HOST_IMG_APP_SRCS) $(HOST_PORT_SRCS) \
	  $(HOST_CORE_SRCS) $(BUILD)/host-asan/sc_policy.o -o $@

$(BUILD)/host-tests/run_tests: $(HOST_APP_SRCS) $(SIM_BUS_SRCS) $(HOST_CORE_SRCS) \
                               $(HOST_TEST_SRCS) $(wildcard tests/*.h) $(HOST_HDRS)
	@mkdir -p $(@D)
	$(HOST_CC) $(WARN) -O1 -g $(HOST_SAN) $(HOST_INC) -Itests $(HOST_APP_SRCS) \
	  $(SIM_BUS_SRCS) $(HOST_CORE_SRCS) $(HOST_TEST_SRCS) -o $@

.PHONY: host host-asan host-tests
host: $(BUILD)/host/smartcup_host
host-asan: $(BUILD)/host-asan/smartcup_host
host-tests: $(BUILD)/host-tests/run_tests
	ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=halt_on_error=1 $<

ALL_TARGETS += host
help::
	@echo "  host / host-asan        host port: build/host/smartcup_host (stdio, --pty, --tcp PORT)"
	@echo "  host-tests              C unit tests (COBS, CRC, receiver, dispatcher, drivers) under ASan+UBSan"

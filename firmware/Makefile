# Builds the firmware without PlatformIO, with the host compiler and Debian's
# cross-compilers. One fragment per port/target in mk/*.mk; each adds its
# targets to ALL_TARGETS and documents them in a `help` line.
#
#   make -C firmware <target> [BUILD=dir] [MODEL_HEADER_DIR=dir]
#
# MODEL_HEADER_DIR: directory holding smartcup_model.h (default: include/, the
# committed header of the default model).
# POLICY_HEADER_DIR: directory holding the search policy's smartcup_model.h (default:
# include/policy/, the committed policy's header, rendered by
# `python -m smartcup.codegen.render_policy`); empty: an image without a policy. The
# host, emu-arm and uno/emu-avr images carry it; the other builds (C unit tests,
# fuzzers, xtensa) compile src/app/sc_policy.c without one.

BUILD ?= build
MODEL_HEADER_DIR ?= include
POLICY_HEADER_DIR ?= include/policy
CORE_DIR := lib/smartcup/src
APP_DIR := src/app
# The simulated sensor chips shared by the host port, emu-arm and the simavr runner.
SIM_DIR := src/sim
SIM_SRCS := $(SIM_DIR)/sim_chips.c
SIM_HDRS := $(SIM_DIR)/sim_chips.h
# the simulated chips on their bus, and the HAL functions over them, of every host build
# (the host port, the fuzzers, the C unit tests)
SIM_BUS_SRCS := src/ports/host/sim_bus.c src/ports/host/hal_sim_bus.c $(SIM_SRCS)
# TEST_MUTANTS: names of test-only compile switches (e.g. SC_TEST_STALE_BUSY), each a
# deliberate bug the test suite must catch; empty for every real build.
TEST_MUTANTS ?=
# The policy's translation unit (src/app/sc_policy.h) and the flags that select its
# header: the policy's directory and the core's, never the model's or the app's.
POLICY_SRC := $(APP_DIR)/sc_policy.c
POLICY_INC := $(if $(strip $(POLICY_HEADER_DIR)),-DSC_HAVE_POLICY=1 -I$(CORE_DIR) \
              -I$(POLICY_HEADER_DIR))
POLICY_HDRS := $(if $(strip $(POLICY_HEADER_DIR)),$(wildcard $(POLICY_HEADER_DIR)/smartcup_model.h))
WARN := -std=c99 -Wall -Wextra -Werror -pedantic $(addprefix -D,$(TEST_MUTANTS))
ALL_TARGETS :=

.PHONY: all help clean
all: real-all

include $(sort $(wildcard mk/*.mk))

real-all: $(ALL_TARGETS)

clean:
	rm -rf $(BUILD)

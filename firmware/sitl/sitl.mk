# SPDX-License-Identifier: GPL-3.0-or-later
# cf-sitl: the SITL Crazyflie (firmware/sitl/*.c) on UDP, its C unit tests (plain and under
# ASan+UBSan), the CRTP fuzz target, and a Cortex-M4F compile of its portable parts.
#
#   build/fw/sitl/cf-sitl             the server (FW_BUILD_TARGETS; the cflib tests build it too)
#   build/fw/sitl/test_*, san/test_*  unit tests, run by `make test` (target sitl-test)
#   build/fw/sitl/fuzz_crtp           libFuzzer: CRTP dispatcher, link frames, log/param, drone
#
# firmware/sitl/uwb/uwb.mk is included after this file (sorted include order), so its source
# list is taken here by wildcard; the core comes from firmware/core/core.mk (FC_CORE_*), the
# link frames from firmware/link/link.mk (FW_LINK_*; its own tests, fuzzer and ARM build are there),
# Bitcraze's estimator and TDoA engine from firmware/sitl/bitcraze/bitcraze.mk (BCZ_*: the glue
# sources, and Bitcraze's objects compiled from the pinned firmware tree as libraries).

SITL_DIR    := firmware/sitl
SITL_OUT    := $(FW_BUILD)/sitl
SITL_TESTS  := $(basename $(notdir $(wildcard $(SITL_DIR)/test_*.c)))
SITL_LIB_SRCS := $(filter-out $(SITL_DIR)/main.c $(addprefix $(SITL_DIR)/,$(addsuffix .c,$(SITL_TESTS))), \
                   $(wildcard $(SITL_DIR)/*.c))
SITL_HDRS   := $(wildcard $(SITL_DIR)/*.h)
SITL_UWB_DIR  := $(SITL_DIR)/uwb
SITL_UWB_SRCS := $(wildcard $(SITL_UWB_DIR)/*.c)
SITL_UWB_HDRS := $(wildcard $(SITL_UWB_DIR)/*.h)
SITL_INC    := -I$(SITL_DIR) -I$(SITL_UWB_DIR) $(FW_LINK_INC) $(FC_CORE_INC) $(BCZ_INC)
# The lockstep test builds its formation with the core's own test encoder.
SITL_TEST_SUPPORT := $(FC_CORE_DIR)/tests/fc_test_tables.c
SITL_TEST_INC := -I$(FC_CORE_DIR)/src -I$(FC_CORE_DIR)/tests $(FW_LINK_TEST_INC)
SITL_SRCS   := $(SITL_LIB_SRCS) $(SITL_UWB_SRCS) $(BCZ_SRCS) $(BCZ_HOST_SRCS) $(FW_LINK_SRCS)
SITL_DEPS   := $(SITL_SRCS) $(SITL_HDRS) $(SITL_UWB_HDRS) $(BCZ_HDRS) $(FW_LINK_HDRS) $(FC_CORE_HDRS)
SITL_FUZZ_RUNS ?= 20000
SITL_ARM_OBJS := $(patsubst $(SITL_DIR)/%.c,$(SITL_OUT)/arm/%.o,$(SITL_LIB_SRCS))

FW_BUILD_TARGETS += $(SITL_OUT)/cf-sitl
FW_TEST_TARGETS  += sitl-test
FW_BENCH_TARGETS += $(SITL_OUT)/cf-sitl
FW_LINT_TARGETS  += sitl-lint
FW_FUZZ_TARGETS  += $(SITL_OUT)/fuzz_crtp

.PHONY: sitl-test sitl-lint

sitl-test: $(addprefix $(SITL_OUT)/,$(SITL_TESTS)) $(addprefix $(SITL_OUT)/san/,$(SITL_TESTS)) \
           $(SITL_OUT)/fuzz_crtp $(FW_LINK_SEEDS_STAMP) $(SITL_OUT)/cf-sitl
	@set -e; for t in $(addprefix $(SITL_OUT)/,$(SITL_TESTS)) $(addprefix $(SITL_OUT)/san/,$(SITL_TESTS)); do $$t; done
	@rm -rf $(SITL_OUT)/fuzz-corpus && mkdir -p $(SITL_OUT)/fuzz-corpus
	@$(SITL_OUT)/fuzz_crtp -runs=$(SITL_FUZZ_RUNS) -seed=1 $(SITL_OUT)/fuzz-corpus $(FW_LINK_SEEDS) \
	  > $(SITL_OUT)/fuzz.log 2>&1 || { cat $(SITL_OUT)/fuzz.log; exit 1; }
	@echo "sitl fuzz: $(SITL_FUZZ_RUNS) runs, no crash"

sitl-lint: $(SITL_OUT)/cf-sitl $(addprefix $(SITL_OUT)/,$(SITL_TESTS)) $(SITL_ARM_OBJS)

$(SITL_OUT)/cf-sitl: $(SITL_DIR)/main.c $(SITL_DEPS) $(FC_CORE_HOST_LIB) $(BCZ_HOST_LIB) | $(BCZ_TREE)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) $(SITL_INC) -o $@ $< $(SITL_SRCS) $(FC_CORE_HOST_LIB) $(BCZ_HOST_LIB) -lm

$(addprefix $(SITL_OUT)/,$(SITL_TESTS)): $(SITL_OUT)/%: $(SITL_DIR)/%.c $(SITL_DEPS) $(SITL_TEST_SUPPORT) $(FC_CORE_HOST_LIB) $(BCZ_HOST_LIB) | $(BCZ_TREE)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) $(SITL_INC) $(SITL_TEST_INC) -o $@ $< $(SITL_SRCS) \
	  $(SITL_TEST_SUPPORT) $(FC_CORE_HOST_LIB) $(BCZ_HOST_LIB) -lm

$(addprefix $(SITL_OUT)/san/,$(SITL_TESTS)): $(SITL_OUT)/san/%: $(SITL_DIR)/%.c $(SITL_DEPS) $(SITL_TEST_SUPPORT) $(FC_CORE_SAN_LIB) $(BCZ_SAN_LIB) | $(BCZ_TREE)
	@mkdir -p $(@D)
	$(HOST_CC) $(SAN_CFLAGS) $(SITL_INC) $(SITL_TEST_INC) -o $@ $< $(SITL_SRCS) \
	  $(SITL_TEST_SUPPORT) $(FC_CORE_SAN_LIB) $(BCZ_SAN_LIB) -lm

$(SITL_OUT)/fuzz_crtp: $(SITL_DIR)/fuzz/fuzz_crtp.c $(SITL_DEPS) $(FC_CORE_FUZZ_LIB) $(BCZ_FUZZ_LIB) | $(BCZ_TREE)
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_CFLAGS) $(SITL_INC) -o $@ $< $(SITL_SRCS) $(FC_CORE_FUZZ_LIB) $(BCZ_FUZZ_LIB) -lm

# The portable modules (everything but main.c) compile for the Cortex-M4F: no OS dependency.
$(SITL_ARM_OBJS): $(SITL_OUT)/arm/%.o: $(SITL_DIR)/%.c $(SITL_HDRS) $(SITL_UWB_HDRS) $(BCZ_HDRS) $(FW_LINK_HDRS) $(FC_CORE_HDRS) \
                 | $(BCZ_TREE)
	@mkdir -p $(@D)
	$(ARM_CC) $(ARM_CFLAGS) $(SITL_INC) -c -o $@ $<

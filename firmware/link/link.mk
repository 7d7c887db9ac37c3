# SPDX-License-Identifier: GPL-3.0-or-later
# firmware/link: the DUT side of the link frames (firmware/LINK_FRAMES.md), portable C shared by
# cf-sitl and the Crazyflie app. Included after firmware/common.mk and, in sorted order, before
# firmware/sitl/sitl.mk, which builds these sources into cf-sitl with the variables below.
#
#   FW_LINK_SRCS / FW_LINK_HDRS / FW_LINK_INC   the library (no main) and its include flags
#   FW_LINK_TEST_INC                            include flags of link_test.h (cf-sitl's tests use it too)
#   FW_LINK_SEEDS                               fuzz seed directory (fuzz/make_seeds.py), shared with
#                                               cf-sitl's fuzz_crtp; FW_LINK_SEEDS_STAMP builds it
#   build/fw/link/test_*, san/test_*            unit tests, plain and under ASan+UBSan (link-test)
#   build/fw/link/link_rebuild                  the receiver as a stdin/stdout filter (tests/hil/test_link_compact.py)
#   build/fw/link/fuzz_link                     libFuzzer: the reassembler, decoders and UWB encoder
#   build/fw/link/arm/*.o                       the library for the Cortex-M4F, warnings as errors and
#                                               no writable globals (link-lint)

FW_LINK_DIR   := firmware/link
FW_LINK_SRCS  := $(wildcard $(FW_LINK_DIR)/*.c)
FW_LINK_HDRS  := $(wildcard $(FW_LINK_DIR)/*.h)
FW_LINK_INC   := -I$(FW_LINK_DIR)
FW_LINK_TEST_INC := -I$(FW_LINK_DIR)/tests
FW_LINK_OUT   := $(FW_BUILD)/link
FW_LINK_TESTS := $(basename $(notdir $(wildcard $(FW_LINK_DIR)/tests/test_*.c)))
FW_LINK_TEST_BINS := $(addprefix $(FW_LINK_OUT)/,$(FW_LINK_TESTS)) $(addprefix $(FW_LINK_OUT)/san/,$(FW_LINK_TESTS))
FW_LINK_TEST_DEPS := $(FW_LINK_SRCS) $(FW_LINK_HDRS) $(wildcard $(FW_LINK_DIR)/tests/*.h)
FW_LINK_ARM_OBJS  := $(patsubst $(FW_LINK_DIR)/%.c,$(FW_LINK_OUT)/arm/%.o,$(FW_LINK_SRCS))
FW_LINK_FUZZ_RUNS ?= 20000
# Fuzz seeds are generated from the bench's encoder, not committed.
FW_LINK_SEEDS       := $(FW_LINK_OUT)/fuzz-seeds
FW_LINK_SEEDS_STAMP := $(FW_LINK_SEEDS)/.stamp

FW_TEST_TARGETS += link-test
FW_LINT_TARGETS += link-lint
FW_FUZZ_TARGETS += $(FW_LINK_OUT)/fuzz_link $(FW_LINK_SEEDS_STAMP)

.PHONY: link-test link-lint

# The fuzz run starts from a fresh corpus directory plus the seeds: the same fixed run every time.
link-test: $(FW_LINK_TEST_BINS) $(FW_LINK_OUT)/link_rebuild $(FW_LINK_OUT)/fuzz_link $(FW_LINK_SEEDS_STAMP)
	@set -e; for t in $(FW_LINK_TEST_BINS); do $$t; done
	@rm -rf $(FW_LINK_OUT)/fuzz-corpus && mkdir -p $(FW_LINK_OUT)/fuzz-corpus
	@$(FW_LINK_OUT)/fuzz_link -runs=$(FW_LINK_FUZZ_RUNS) -seed=1 -artifact_prefix=$(FW_LINK_OUT)/ \
	  $(FW_LINK_OUT)/fuzz-corpus $(FW_LINK_SEEDS) > $(FW_LINK_OUT)/fuzz.log 2>&1 || \
	  { cat $(FW_LINK_OUT)/fuzz.log; exit 1; }
	@echo "link fuzz: $(FW_LINK_FUZZ_RUNS) runs (-seed=1), no finding; log in $(FW_LINK_OUT)/fuzz.log"

link-lint: $(FW_LINK_OUT)/arm/no-globals.stamp $(FW_LINK_TEST_BINS)

$(FW_LINK_SEEDS_STAMP): $(FW_LINK_DIR)/fuzz/make_seeds.py hil/link/frames.py emulator/codecs/mac.py | $(VENV_STAMP)
	@rm -rf $(@D)
	@$(PY) $< $(@D)
	@touch $@

$(addprefix $(FW_LINK_OUT)/,$(FW_LINK_TESTS)): $(FW_LINK_OUT)/%: $(FW_LINK_DIR)/tests/%.c $(FW_LINK_TEST_DEPS)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) $(FW_LINK_INC) $(FW_LINK_TEST_INC) -o $@ $< $(FW_LINK_SRCS)

$(addprefix $(FW_LINK_OUT)/san/,$(FW_LINK_TESTS)): $(FW_LINK_OUT)/san/%: $(FW_LINK_DIR)/tests/%.c $(FW_LINK_TEST_DEPS)
	@mkdir -p $(@D)
	$(HOST_CC) $(SAN_CFLAGS) $(FW_LINK_INC) $(FW_LINK_TEST_INC) -o $@ $< $(FW_LINK_SRCS)

$(FW_LINK_OUT)/link_rebuild: $(FW_LINK_DIR)/tools/link_rebuild.c $(FW_LINK_SRCS) $(FW_LINK_HDRS)
	@mkdir -p $(@D)
	$(HOST_CC) $(SAN_CFLAGS) $(FW_LINK_INC) -o $@ $< $(FW_LINK_SRCS)

$(FW_LINK_OUT)/fuzz_link: $(FW_LINK_DIR)/fuzz/fuzz_link.c $(FW_LINK_SRCS) $(FW_LINK_HDRS)
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_CFLAGS) $(FW_LINK_INC) -o $@ $< $(FW_LINK_SRCS)

# Portable: it compiles for the Cortex-M4F against nothing but the C library's headers.
$(FW_LINK_ARM_OBJS): $(FW_LINK_OUT)/arm/%.o: $(FW_LINK_DIR)/%.c $(FW_LINK_HDRS)
	@mkdir -p $(@D)
	$(ARM_CC) $(ARM_CFLAGS) $(FW_LINK_INC) -c -o $@ $<

# No hidden globals: all state lives in the caller's structs, so no object has .data or .bss.
$(FW_LINK_OUT)/arm/no-globals.stamp: $(FW_LINK_ARM_OBJS)
	@$(ARM_SIZE) $^ | awk 'NR > 1 && $$2 + $$3 > 0 { print "link: " $$6 " has writable data (" $$2 \
	  " B data, " $$3 " B bss)"; bad = 1 } END { exit bad }'
	@touch $@

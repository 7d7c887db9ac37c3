# SPDX-License-Identifier: GPL-3.0-or-later
# firmware/crazyflie/dw1000: the fake DW1000 under the Loco deck driver (fake_dw1000.h), portable
# C for the Crazyflie app and the host builds of Bitcraze's Loco path.
#
#   FW_DW_SRCS / FW_DW_HDRS / FW_DW_INC   the model (no main) and its include flags
#   FW_DW_LIBDW_SRCS / FW_DW_LIBDW_INC    Bitcraze's libdw1000 in the pinned firmware tree
#                                         (deferred: they name $(CF_FIRMWARE_DIR))
#   FW_DW_BITCRAZE_CFLAGS                 the flags Bitcraze's files build with on the host: those
#                                         of libdw1000's own Makefile, minus the target
#   build/fw/crazyflie/dw1000/test_fake_dw1000, san/…   the model under Bitcraze's libdw1000,
#                                         plain and under ASan+UBSan (dw1000-test)
#   build/fw/crazyflie/dw1000/fuzz_fake_dw1000          libFuzzer over the SPI and bench sides
#   build/fw/crazyflie/dw1000/arm/fake_dw1000.o         Cortex-M4F, warnings as errors, no
#                                         writable globals (dw1000-lint)
#
# This file sorts before firmware/crazyflie_firmware.mk (`/` < `_`), so CF_FIRMWARE_DIR and its
# stamps are not defined yet when it is read: prerequisites that name them are written `$$(…)`
# and expanded in make's second phase, once every makefile is read.
.SECONDEXPANSION:

FW_DW_DIR   := firmware/crazyflie/dw1000
FW_DW_SRCS  := $(FW_DW_DIR)/fake_dw1000.c
FW_DW_HDRS  := $(FW_DW_DIR)/fake_dw1000.h
FW_DW_INC   := -I$(FW_DW_DIR)
FW_DW_OUT   := $(FW_BUILD)/crazyflie/dw1000
FW_DW_LIBDW_DIR   = $(CF_FIRMWARE_DIR)/vendor/libdw1000
FW_DW_LIBDW_SRCS  = $(FW_DW_LIBDW_DIR)/src/libdw1000.c $(FW_DW_LIBDW_DIR)/src/libdw1000Spi.c
FW_DW_LIBDW_HDRS  = $(wildcard $(FW_DW_LIBDW_DIR)/inc/*.h)
FW_DW_LIBDW_INC   = -I$(FW_DW_LIBDW_DIR)/inc
FW_DW_BITCRAZE_CFLAGS := -std=gnu11 -O2 -g -Wall -Wno-pointer-sign
FW_DW_TEST_BINS := $(FW_DW_OUT)/test_fake_dw1000 $(FW_DW_OUT)/san/test_fake_dw1000
FW_DW_FUZZ      := $(FW_DW_OUT)/fuzz_fake_dw1000
FW_DW_FUZZ_RUNS ?= 20000
FW_DW_SEEDS       := $(FW_DW_OUT)/fuzz-seeds
FW_DW_SEEDS_STAMP := $(FW_DW_SEEDS)/.stamp

FW_TEST_TARGETS += dw1000-test
FW_LINT_TARGETS += dw1000-lint
FW_FUZZ_TARGETS += $(FW_DW_FUZZ) $(FW_DW_SEEDS_STAMP)

.PHONY: dw1000-test dw1000-lint

dw1000-test: $(FW_DW_TEST_BINS) $(FW_DW_FUZZ) $(FW_DW_SEEDS_STAMP)
	@set -e; for t in $(FW_DW_TEST_BINS); do $$t; done
	@rm -rf $(FW_DW_OUT)/fuzz-corpus && mkdir -p $(FW_DW_OUT)/fuzz-corpus
	@$(FW_DW_FUZZ) -runs=$(FW_DW_FUZZ_RUNS) -seed=1 -artifact_prefix=$(FW_DW_OUT)/ \
	  $(FW_DW_OUT)/fuzz-corpus $(FW_DW_SEEDS) > $(FW_DW_OUT)/fuzz.log 2>&1 || \
	  { cat $(FW_DW_OUT)/fuzz.log; exit 1; }
	@echo "dw1000 fuzz: $(FW_DW_FUZZ_RUNS) runs (-seed=1), no finding; log in $(FW_DW_OUT)/fuzz.log"

dw1000-lint: $(FW_DW_OUT)/arm/no-globals.stamp $(FW_DW_TEST_BINS)

# Which firmware tree the objects below come from: rewritten (so they are rebuilt) when
# CRAZYFLIE_BASE names another one.
FW_DW_TREE := $(FW_DW_OUT)/bitcraze/tree
.PHONY: dw1000-other-tree
dw1000-other-tree:
$(FW_DW_TREE): $$(if $$(filter $$(CF_FIRMWARE_DIR),$$(if $$(wildcard $$@),$$(file < $$@))),,dw1000-other-tree)
	@mkdir -p $(@D) && echo '$(CF_FIRMWARE_DIR)' > $@

# Bitcraze's libdw1000, with its own flags (plain, and with the sanitizers added). The
# prerequisites are the tree's stamps, not its files: on a fresh clone those do not exist yet when
# make chooses these rules (it would find no rule); the stamps change with the tree.
$(FW_DW_OUT)/bitcraze/%.o: $$(CF_FIRMWARE_STAMP) $(FW_DW_TREE) | $$(CF_FIRMWARE_CHECK)
	@mkdir -p $(@D)
	$(HOST_CC) $(FW_DW_BITCRAZE_CFLAGS) $(FW_DW_LIBDW_INC) -c -o $@ $(FW_DW_LIBDW_DIR)/src/$*.c

$(FW_DW_OUT)/bitcraze/san/%.o: $$(CF_FIRMWARE_STAMP) $(FW_DW_TREE) | $$(CF_FIRMWARE_CHECK)
	@mkdir -p $(@D)
	$(HOST_CC) $(FW_DW_BITCRAZE_CFLAGS) -O1 -fno-omit-frame-pointer -fsanitize=address,undefined \
	  -fno-sanitize-recover=all $(FW_DW_LIBDW_INC) -c -o $@ $(FW_DW_LIBDW_DIR)/src/$*.c

FW_DW_LIBDW_OBJS     := $(FW_DW_OUT)/bitcraze/libdw1000.o $(FW_DW_OUT)/bitcraze/libdw1000Spi.o
FW_DW_LIBDW_SAN_OBJS := $(FW_DW_OUT)/bitcraze/san/libdw1000.o $(FW_DW_OUT)/bitcraze/san/libdw1000Spi.o

# The project's files with warnings as errors; libdw1000's headers are included as system
# headers (its code is not this project's to fix). -lm: libdw1000 uses log10f.
$(FW_DW_OUT)/test_fake_dw1000: $(FW_DW_DIR)/tests/test_fake_dw1000.c $(FW_DW_SRCS) $(FW_DW_HDRS) \
                               $(FW_DW_LIBDW_OBJS)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) $(FW_DW_INC) $(subst -I,-isystem ,$(FW_DW_LIBDW_INC)) -o $@ \
	  $< $(FW_DW_SRCS) $(FW_DW_LIBDW_OBJS) -lm

$(FW_DW_OUT)/san/test_fake_dw1000: $(FW_DW_DIR)/tests/test_fake_dw1000.c $(FW_DW_SRCS) $(FW_DW_HDRS) \
                                   $(FW_DW_LIBDW_SAN_OBJS)
	@mkdir -p $(@D)
	$(HOST_CC) $(SAN_CFLAGS) $(FW_DW_INC) $(subst -I,-isystem ,$(FW_DW_LIBDW_INC)) -o $@ \
	  $< $(FW_DW_SRCS) $(FW_DW_LIBDW_SAN_OBJS) -lm

$(FW_DW_FUZZ): $(FW_DW_DIR)/fuzz/fuzz_fake_dw1000.c $(FW_DW_SRCS) $(FW_DW_HDRS)
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_CFLAGS) $(FW_DW_INC) -o $@ $< $(FW_DW_SRCS)

# Seeds in the fuzz input's record format ([op][n][n bytes], fuzz_fake_dw1000.c): the receiver
# on (SYS_CTRL RXENAB), a frame injected, SYS_STATUS read and cleared; a frame into TX_BUFFER,
# TX_FCTRL and a delayed TXSTRT, then taken; a transaction split over three exchanges.
$(FW_DW_SEEDS_STAMP): $(FW_DW_DIR)/dw1000.mk
	@rm -rf $(@D) && mkdir -p $(@D)
	@printf '\x00\x03\xcd\x01\x01\x02\x00\x04\x06\x01\x02\x03\x04\x05\x06\x02\x00\x00\x06\x0f\x00\x00\x00\x00\x00\x02\x00\x00\x05\x8f\xff\xff\xff\xff\x02\x00' > $(@D)/rx
	@printf '\x05\x05\x00\x10\x00\x00\x01\x00\x05\x89\x01\x02\x03\x04\x02\x00\x00\x03\x88\x06\x00\x02\x00\x00\x06\x8a\x00\x02\x20\x00\x00\x02\x00\x00\x02\x8d\x06\x02\x00\x06\x7f' > $(@D)/tx
	@printf '\x03\x00\x01\x01\xc1\x01\x01\x02\x01\x04\x01\x05\x09\x07\x02\x00' > $(@D)/split
	@touch $@

# Portable: it compiles for the Cortex-M4F against nothing but the C library's headers.
$(FW_DW_OUT)/arm/fake_dw1000.o: $(FW_DW_SRCS) $(FW_DW_HDRS)
	@mkdir -p $(@D)
	$(ARM_CC) $(ARM_CFLAGS) $(FW_DW_INC) -c -o $@ $<

# No hidden globals: all state lives in the caller's fake_dw1000_t, so no .data or .bss.
$(FW_DW_OUT)/arm/no-globals.stamp: $(FW_DW_OUT)/arm/fake_dw1000.o
	@$(ARM_SIZE) $^ | awk 'NR > 1 && $$2 + $$3 > 0 { print "dw1000: " $$6 " has writable data (" $$2 \
	  " B data, " $$3 " B bss)"; bad = 1 } END { exit bad }'
	@touch $@

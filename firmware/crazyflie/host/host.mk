# SPDX-License-Identifier: GPL-3.0-or-later
# firmware/crazyflie/host: Bitcraze's Loco receive path built for the host, the seed of a host
# DUT kind (the verified throwaway build of docs/crazyflie.md §9, made a test). From the pinned
# firmware tree, unmodified: locodeck.c and the three algorithms it lists (lpsTdoa3Tag.c,
# lpsTdoa2Tag.c, lpsTwrTag.c), the TDoA engine, libdw1000, the three CMSIS statistics functions
# lpsTwrTag.c calls, and the FreeRTOS kernel with its POSIX port; from here: the fake DW1000
# (firmware/crazyflie/dw1000) under a deck shim (host_deck.c), shim headers (shim/: the STM32
# types locodeck.c names, a host FreeRTOSConfig.h), the test harness (tests/test_loco_host.c,
# tests/host_stubs.c for the platform functions of the modules it leaves out) and its checker (loco_host_check.py, against emulator/tdoa_engine.py).
#
#   build/fw/crazyflie/host/plain/test_loco_host, san/…   the harness (input: frames; output:
#                                            records), plain and under ASan+UBSan (all of it)
#   crazyflie-host-test                      both on lps_static, 3 s of 0x26's frames, paced in
#                                            real time by FreeRTOS's POSIX tick: about 10 s
#                                            (docs/crazyflie.md §9.4)
#
# The tree's autoconf.h is `make cf2_defconfig silentoldconfig`'s, generated in a shadow of the tree (links to
# its entries, its own build/), so nothing is written into the tree. TDoA3 is forced
# (CONFIG_DECK_LOCO_ALGORITHM_TDOA3, a Kconfig choice of the tree) so every packet goes to the
# TDoA3 tag from the start; the automatic mode would spend its first second trying TDoA2
# (docs/lps_tdoa3.md §7, docs/crazyflie.md §9.3).
# Bitcraze's and FreeRTOS's files build with -w: on the host they warn about host-port artefacts
# only (config.h's run-time-stats macros redefined by the POSIX port, its 64-bit portMAX_DELAY
# cast to uint32_t, unused variables in port.c, a pointer cast in cf_math.h). This project's
# files build with warnings as errors.
# Prerequisites naming CF_FIRMWARE_DIR are written `$$(…)`: see firmware/crazyflie/dw1000/dw1000.mk.

FW_CFH_DIR  := firmware/crazyflie/host
FW_CFH_OUT  := $(FW_BUILD)/crazyflie/host
FW_CFH_BINS := $(FW_CFH_OUT)/plain/test_loco_host $(FW_CFH_OUT)/san/test_loco_host
FW_CFH_TREE := $(FW_CFH_OUT)/tree
FW_CFH_AUTOCONF_STAMP := $(FW_CFH_OUT)/autoconf.stamp
FW_CFH_OWN_SRCS := $(FW_CFH_DIR)/host_deck.c $(FW_CFH_DIR)/tests/test_loco_host.c $(FW_CFH_DIR)/tests/host_stubs.c \
                   $(FW_DW_SRCS)
FW_CFH_OWN_HDRS := $(FW_CFH_DIR)/host_deck.h $(wildcard $(FW_CFH_DIR)/shim/*.h) $(FW_DW_HDRS)

FW_CFH_SRC_DIR = $(CF_FIRMWARE_DIR)/src
FW_CFH_RTOS    = $(CF_FIRMWARE_DIR)/vendor/FreeRTOS
FW_CFH_POSIX   = $(FW_CFH_RTOS)/portable/ThirdParty/GCC/Posix
FW_CFH_CMSIS   = $(CF_FIRMWARE_DIR)/vendor/CMSIS/CMSIS
FW_CFH_BITCRAZE_SRCS = \
  $(addprefix $(FW_CFH_SRC_DIR)/,deck/drivers/src/locodeck.c deck/drivers/src/lpsTdoa3Tag.c \
    deck/drivers/src/lpsTdoa2Tag.c deck/drivers/src/lpsTwrTag.c utils/src/tdoa/tdoaEngine.c \
    utils/src/tdoa/tdoaStorage.c utils/src/tdoa/tdoaStats.c modules/src/tdoaEngineInstance.c \
    utils/src/clockCorrectionEngine.c utils/src/statsCnt.c) \
  $(FW_DW_LIBDW_SRCS) \
  $(addprefix $(FW_CFH_CMSIS)/DSP/Source/StatisticsFunctions/,arm_mean_f32.c arm_std_f32.c arm_var_f32.c) \
  $(addprefix $(FW_CFH_RTOS)/,tasks.c queue.c list.c timers.c portable/MemMang/heap_3.c) \
  $(FW_CFH_POSIX)/port.c $(FW_CFH_POSIX)/utils/wait_for_event.c
# The shim first: its stm32fxxx.h and FreeRTOSConfig.h take the place of the tree's.
FW_CFH_TREE_INC = $(FW_CFH_TREE)/build/include/generated \
  $(addprefix $(FW_CFH_SRC_DIR)/,config deck/interface deck/drivers/interface modules/interface \
    modules/interface/estimator modules/interface/kalman_core modules/interface/outlierfilter \
    utils/interface utils/interface/tdoa utils/interface/lighthouse hal/interface drivers/interface \
    platform/interface) \
  $(FW_CFH_RTOS)/include $(FW_CFH_POSIX) $(FW_CFH_POSIX)/utils $(FW_DW_LIBDW_DIR)/inc \
  $(FW_CFH_CMSIS)/DSP/Include $(FW_CFH_CMSIS)/Core/Include
# -D__TRACE_H__: the tree's trace.h (found next to config.h before any shim) writes ARM debug
# registers (docs/crazyflie.md §9.2). ARM_MATH_CM4 and __FPU_PRESENT as the tree's Makefile sets
# them; __fp16 is ARM's.
FW_CFH_DEFS := -D__TRACE_H__ -D__fp16=_Float16 -DCONFIG_DECK_LOCO_ALGORITHM_TDOA3 -DARM_MATH_CM4 \
               -D__FPU_PRESENT=1
FW_CFH_SAN := -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all
FW_CFH_BITCRAZE_CFLAGS_plain := -std=gnu11 -O2 -g -w -fno-math-errno
FW_CFH_BITCRAZE_CFLAGS_san   := -std=gnu11 -O1 -g -w -fno-math-errno $(FW_CFH_SAN)
FW_CFH_OWN_CFLAGS_plain := $(filter-out -std=c11,$(HOST_CFLAGS)) -std=gnu11
FW_CFH_OWN_CFLAGS_san   := $(filter-out -std=c11,$(SAN_CFLAGS)) -std=gnu11

FW_TEST_TARGETS += crazyflie-host-test

.PHONY: crazyflie-host-test

crazyflie-host-test: $(FW_CFH_BINS) $(FW_CFH_DIR)/loco_host_check.py | $(VENV_STAMP) $(FW_PLANT_LIB)
	@set -e; for bin in $(FW_CFH_BINS); do \
	  $(PY) $(FW_CFH_DIR)/loco_host_check.py --binary $$bin --work $$(dirname $$bin)/run; done

# `make cf2_defconfig` in a shadow of the tree, run as the tree's own make (no MAKEFLAGS).
$(FW_CFH_AUTOCONF_STAMP): $(FW_DW_TREE) $$(CF_FIRMWARE_STAMP) | $$(CF_FIRMWARE_CHECK)
	@set -e; rm -rf '$(FW_CFH_TREE)'; mkdir -p '$(FW_CFH_TREE)/build'; \
	for entry in '$(CF_FIRMWARE_DIR)'/*; do \
	  [ "$$(basename "$$entry")" = build ] || ln -s "$$entry" '$(FW_CFH_TREE)/'; done
	@{ env -u MAKEFLAGS -u MFLAGS make -C '$(FW_CFH_TREE)' cf2_defconfig && \
	   env -u MAKEFLAGS -u MFLAGS make -C '$(FW_CFH_TREE)' silentoldconfig; } > '$(FW_CFH_OUT)/defconfig.log' 2>&1 || \
	  { cat '$(FW_CFH_OUT)/defconfig.log' >&2; exit 1; }
	@test -f '$(FW_CFH_TREE)/build/include/generated/autoconf.h'
	@touch $@

# Kept: pattern-rule intermediates that make would delete otherwise.
.SECONDARY: $(FW_CFH_OUT)/plain/bitcraze.a $(FW_CFH_OUT)/san/bitcraze.a

# Bitcraze's and FreeRTOS's objects, one archive per build (the sources are the pinned tree's: they
# change only with the tree, and then all of them do). The prerequisite is the tree's stamp, not its
# files: on a fresh clone those do not exist when make chooses this rule (it would find no rule),
# and the stamp changes with the tree (a new clone, or another CRAZYFLIE_BASE: FW_DW_TREE).
$(FW_CFH_OUT)/%/bitcraze.a: $(FW_CFH_AUTOCONF_STAMP) $(wildcard $(FW_CFH_DIR)/shim/*.h)
	@rm -rf $(@D)/bitcraze && mkdir -p $(@D)/bitcraze
	@echo "crazyflie host ($*): compiling $(words $(FW_CFH_BITCRAZE_SRCS)) files of $(CF_FIRMWARE_DIR)"
	@set -e; for src in $(FW_CFH_BITCRAZE_SRCS); do \
	  $(HOST_CC) $(FW_CFH_BITCRAZE_CFLAGS_$*) $(FW_CFH_DEFS) -I$(FW_CFH_DIR)/shim \
	    $(addprefix -I,$(FW_CFH_TREE_INC)) -c -o $(@D)/bitcraze/$$(basename $$src .c).o $$src; done
	@rm -f $@ && ar rcs $@ $(@D)/bitcraze/*.o

# The project's files with warnings as errors, the tree's headers as system headers. gnu11: the
# FreeRTOS POSIX port's headers need the POSIX declarations.
$(FW_CFH_OUT)/%/test_loco_host: $(FW_CFH_OWN_SRCS) $(FW_CFH_OWN_HDRS) $(FW_CFH_OUT)/%/bitcraze.a
	$(HOST_CC) $(FW_CFH_OWN_CFLAGS_$*) $(FW_CFH_DEFS) -I$(FW_CFH_DIR) -I$(FW_CFH_DIR)/shim $(FW_DW_INC) \
	  $(addprefix -isystem ,$(FW_CFH_TREE_INC)) -o $@ $(FW_CFH_OWN_SRCS) $(@D)/bitcraze.a \
	  -Wl,--wrap=tdoaEngineProcessPacketFiltered -lpthread -lm

# SPDX-License-Identifier: GPL-3.0-or-later
# firmware/imu: the BMI088 synthesised from the bench's body states (imu_synth.h), portable C shared
# by cf-sitl and the Crazyflie app. Included before firmware/sitl/sitl.mk (sorted order), which
# builds these sources into cf-sitl with the variables below.
#
#   FW_IMU_SRCS / FW_IMU_HDRS / FW_IMU_INC   the library and its include flags
#   build/fw/imu/test_*, san/test_*          unit tests, plain and under ASan+UBSan (imu-test)
#   build/fw/imu/arm/*.o                     the library for the Cortex-M4F, warnings as errors and
#                                            no writable globals (imu-lint)

FW_IMU_DIR   := firmware/imu
FW_IMU_SRCS  := $(wildcard $(FW_IMU_DIR)/*.c)
FW_IMU_HDRS  := $(wildcard $(FW_IMU_DIR)/*.h)
FW_IMU_INC   := -I$(FW_IMU_DIR)
FW_IMU_OUT   := $(FW_BUILD)/imu
# The tests use firmware/link's assertion helper (link.mk comes after this file).
FW_IMU_TEST_H := firmware/link/tests/link_test.h
FW_IMU_TESTS := $(basename $(notdir $(wildcard $(FW_IMU_DIR)/tests/test_*.c)))
FW_IMU_TEST_BINS := $(addprefix $(FW_IMU_OUT)/,$(FW_IMU_TESTS)) $(addprefix $(FW_IMU_OUT)/san/,$(FW_IMU_TESTS))
FW_IMU_ARM_OBJS  := $(patsubst $(FW_IMU_DIR)/%.c,$(FW_IMU_OUT)/arm/%.o,$(FW_IMU_SRCS))

FW_TEST_TARGETS += imu-test
FW_LINT_TARGETS += imu-lint

.PHONY: imu-test imu-lint

imu-test: $(FW_IMU_TEST_BINS)
	@set -e; for t in $(FW_IMU_TEST_BINS); do $$t; done

imu-lint: $(FW_IMU_OUT)/arm/no-globals.stamp $(FW_IMU_TEST_BINS)

$(addprefix $(FW_IMU_OUT)/,$(FW_IMU_TESTS)): $(FW_IMU_OUT)/%: $(FW_IMU_DIR)/tests/%.c $(FW_IMU_SRCS) $(FW_IMU_HDRS) $(FW_IMU_TEST_H)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) $(FW_IMU_INC) -I$(dir $(FW_IMU_TEST_H)) -o $@ $< $(FW_IMU_SRCS) -lm

$(addprefix $(FW_IMU_OUT)/san/,$(FW_IMU_TESTS)): $(FW_IMU_OUT)/san/%: $(FW_IMU_DIR)/tests/%.c $(FW_IMU_SRCS) $(FW_IMU_HDRS) $(FW_IMU_TEST_H)
	@mkdir -p $(@D)
	$(HOST_CC) $(SAN_CFLAGS) $(FW_IMU_INC) -I$(dir $(FW_IMU_TEST_H)) -o $@ $< $(FW_IMU_SRCS) -lm

$(FW_IMU_ARM_OBJS): $(FW_IMU_OUT)/arm/%.o: $(FW_IMU_DIR)/%.c $(FW_IMU_HDRS)
	@mkdir -p $(@D)
	$(ARM_CC) $(ARM_CFLAGS) $(FW_IMU_INC) -c -o $@ $<

# No hidden globals: all state lives in the caller's struct.
$(FW_IMU_OUT)/arm/no-globals.stamp: $(FW_IMU_ARM_OBJS)
	@$(ARM_SIZE) $^ | awk 'NR > 1 && $$2 + $$3 > 0 { print "imu: " $$6 " has writable data (" $$2 \
	  " B data, " $$3 " B bss)"; bad = 1 } END { exit bad }'
	@touch $@

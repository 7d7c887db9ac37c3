# SPDX-License-Identifier: GPL-3.0-or-later
# firmware/crazyflie/app: the app's portable files tested on the host. Today imu_plant.c (the IMU
# from the plant, src/imu_plant.h) with firmware/imu's synthesiser and firmware/link's reassembler,
# as the Crazyflie builds them (make cf-app, firmware/crazyflie/crazyflie.mk).
#
#   build/fw/crazyflie/app/test_imu_plant, san/…   unit tests, plain and under ASan+UBSan
#                                                   (cf-app-unit-test: about 10 s to build here,
#                                                   0.1 s to run)
#
# This file sorts before firmware/imu/imu.mk and firmware/link/link.mk, so the prerequisites that
# name their variables are written `$$(…)` (second expansion, once every makefile is read).
.SECONDEXPANSION:

FW_CFAPP_DIR  := firmware/crazyflie/app
FW_CFAPP_OUT  := $(FW_BUILD)/crazyflie/app
FW_CFAPP_SRCS := $(FW_CFAPP_DIR)/src/imu_plant.c
FW_CFAPP_HDRS := $(FW_CFAPP_DIR)/src/imu_plant.h
FW_CFAPP_TESTS := $(basename $(notdir $(wildcard $(FW_CFAPP_DIR)/tests/test_*.c)))
FW_CFAPP_TEST_BINS := $(addprefix $(FW_CFAPP_OUT)/,$(FW_CFAPP_TESTS)) $(addprefix $(FW_CFAPP_OUT)/san/,$(FW_CFAPP_TESTS))
FW_CFAPP_DEPS = $(FW_CFAPP_SRCS) $(FW_CFAPP_HDRS) $(FW_IMU_SRCS) $(FW_IMU_HDRS) $(FW_LINK_SRCS) $(FW_LINK_HDRS)
FW_CFAPP_INC  = -I$(FW_CFAPP_DIR)/src $(FW_IMU_INC) $(FW_LINK_INC) $(FW_LINK_TEST_INC)

FW_TEST_TARGETS += cf-app-unit-test

.PHONY: cf-app-unit-test

cf-app-unit-test: $(FW_CFAPP_TEST_BINS)
	@set -e; for t in $(FW_CFAPP_TEST_BINS); do $$t; done

$(addprefix $(FW_CFAPP_OUT)/,$(FW_CFAPP_TESTS)): $(FW_CFAPP_OUT)/%: $(FW_CFAPP_DIR)/tests/%.c $$(FW_CFAPP_DEPS)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) $(FW_CFAPP_INC) -o $@ $< $(FW_CFAPP_SRCS) $(FW_IMU_SRCS) $(FW_LINK_SRCS) -lm

$(addprefix $(FW_CFAPP_OUT)/san/,$(FW_CFAPP_TESTS)): $(FW_CFAPP_OUT)/san/%: $(FW_CFAPP_DIR)/tests/%.c $$(FW_CFAPP_DEPS)
	@mkdir -p $(@D)
	$(HOST_CC) $(SAN_CFLAGS) $(FW_CFAPP_INC) -o $@ $< $(FW_CFAPP_SRCS) $(FW_IMU_SRCS) $(FW_LINK_SRCS) -lm

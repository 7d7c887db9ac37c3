# SPDX-License-Identifier: GPL-3.0-or-later
# Bitcraze's positioning code for cf-sitl, compiled from the pinned crazyflie-firmware tree
# (CF_FIRMWARE_DIR, firmware/crazyflie_firmware.mk) and never copied into this repository: the
# TDoA engine with its storage, statistics and clock correction, kalman_core with mm_tdoa, the
# TDoA outlier filter, the estimator's IMU sub-sampler and state supervisor, the IMU low-pass
# filter, and the few CMSIS-DSP functions kalman_core calls (from the tree's vendor/CMSIS). The
# sources and include paths are those of the tree's own host build, bindings/setup.py (plus
# src/modules/interface/estimator for measurement_t), which also gives the flags
# (-DUNIT_TEST_MODE: log and param entries compile to nothing).
#
# Bitcraze's files are not written for this project's warning set: they compile with BCZ_CFLAGS
# (the bindings' flags, warnings shown but not errors). The project's files that call them
# (firmware/sitl/bitcraze/*.c, firmware/sitl/uwb/*.c, drone.c) keep -Werror and see Bitcraze's
# headers as system headers (BCZ_INC: the shims of firmware/sitl/bitcraze/shim first).
#
# For other parts: BCZ_INC, BCZ_HDRS (the project's glue headers), BCZ_SRCS (the project's glue
# sources, portable, with firmware/imu's), BCZ_HOST_SRCS (host-only: cfassert.c), the libraries of Bitcraze's
# objects BCZ_HOST_LIB, BCZ_SAN_LIB, BCZ_FUZZ_LIB, and BCZ_TREE: the order-only prerequisite of
# every rule compiling with BCZ_INC (the tree's headers), so that a fresh clone of this repository
# clones (or checks) the firmware tree first.

BCZ_DIR  := firmware/sitl/bitcraze
BCZ_OUT  := $(FW_BUILD)/bitcraze
BCZ_CF_SRCS := \
  src/utils/src/tdoa/tdoaEngine.c src/utils/src/tdoa/tdoaStorage.c src/utils/src/tdoa/tdoaStats.c \
  src/utils/src/clockCorrectionEngine.c src/utils/src/statsCnt.c src/utils/src/filter.c \
  src/modules/src/kalman_core/kalman_core.c src/modules/src/kalman_core/mm_tdoa.c \
  src/modules/src/outlierfilter/outlierFilterTdoa.c src/modules/src/axis3fSubSampler.c \
  src/modules/src/kalman_supervisor.c \
  vendor/CMSIS/CMSIS/DSP/Source/CommonTables/arm_common_tables.c \
  vendor/CMSIS/CMSIS/DSP/Source/FastMathFunctions/arm_cos_f32.c \
  vendor/CMSIS/CMSIS/DSP/Source/FastMathFunctions/arm_sin_f32.c \
  vendor/CMSIS/CMSIS/DSP/Source/MatrixFunctions/arm_mat_mult_f32.c \
  vendor/CMSIS/CMSIS/DSP/Source/MatrixFunctions/arm_mat_scale_f32.c \
  vendor/CMSIS/CMSIS/DSP/Source/MatrixFunctions/arm_mat_trans_f32.c
BCZ_CF_INC_DIRS := src/modules/interface src/modules/interface/kalman_core \
  src/modules/interface/outlierfilter src/modules/interface/estimator src/hal/interface src/utils/interface/lighthouse \
  src/utils/interface src/utils/interface/tdoa src/config src/drivers/interface \
  src/platform/interface vendor/CMSIS/CMSIS/DSP/Include vendor/CMSIS/CMSIS/Core/Include
# The formation core links CMSIS-DSP 1.10.3's arm_mat_mult_f32 and arm_mat_trans_f32
# (firmware/cmsis.mk); Bitcraze's code keeps the CMSIS of its own tree under other names.
BCZ_DEFS := -DUNIT_TEST_MODE -Darm_mat_mult_f32=bcz_arm_mat_mult_f32 -Darm_mat_trans_f32=bcz_arm_mat_trans_f32
# The IMU glue (imu.c) wraps the portable synthesiser of firmware/imu (FW_IMU_*, imu.mk), which
# therefore comes with the glue.
BCZ_INC  := -I$(BCZ_DIR) $(FW_IMU_INC) -I$(BCZ_DIR)/shim $(addprefix -isystem $(CF_FIRMWARE_DIR)/,$(BCZ_CF_INC_DIRS)) $(BCZ_DEFS)
BCZ_HDRS := $(wildcard $(BCZ_DIR)/*.h $(BCZ_DIR)/shim/*.h) $(FW_IMU_HDRS)
BCZ_HOST_SRCS := $(BCZ_DIR)/cfassert.c
BCZ_SRCS := $(filter-out $(BCZ_HOST_SRCS),$(wildcard $(BCZ_DIR)/*.c)) $(FW_IMU_SRCS)
# -Wno-pointer-to-int-cast: cf_math.h checks matrix alignment through a 32-bit address cast.
BCZ_CFLAGS := -std=gnu11 -g -fno-strict-aliasing -Wno-address-of-packed-member -Wno-pointer-to-int-cast
BCZ_NAMES := $(basename $(notdir $(BCZ_CF_SRCS)))

BCZ_CF_FILES := $(addprefix $(CF_FIRMWARE_DIR)/,$(BCZ_CF_SRCS))
BCZ_TREE := $(CF_FIRMWARE_STAMP) $(CF_FIRMWARE_CHECK)
# A fresh clone (CF_FIRMWARE_STAMP) brings the sources.
$(BCZ_CF_FILES): | $(BCZ_TREE) ;

# $(call BCZ_OBJECT,<variant dir>,<compiler and flags>,<source relative to the tree>)
define BCZ_OBJECT
$(BCZ_OUT)/$(1)/$(basename $(notdir $(3))).o: $(CF_FIRMWARE_DIR)/$(3) $(BCZ_HDRS) $(BCZ_DIR)/bitcraze.mk
	@mkdir -p $$(@D)
	$(2) $(BCZ_CFLAGS) -I$(BCZ_DIR)/shim $(addprefix -I$(CF_FIRMWARE_DIR)/,$(BCZ_CF_INC_DIRS)) \
	  $(BCZ_DEFS) -MMD -MP -c $$< -o $$@
endef

# $(1) variable suffix, $(2) build sub-directory, $(3) compiler and flags
define BCZ_VARIANT
BCZ_$(1)_LIB  := $(BCZ_OUT)/$(2)/libbitcraze.a
BCZ_$(1)_OBJS := $(addprefix $(BCZ_OUT)/$(2)/,$(addsuffix .o,$(BCZ_NAMES)))
$$(foreach src,$(BCZ_CF_SRCS),$$(eval $$(call BCZ_OBJECT,$(2),$(3),$$(src))))
$$(BCZ_$(1)_LIB): $$(BCZ_$(1)_OBJS)
	@rm -f $$@
	ar rcs $$@ $$^
$$(BCZ_$(1)_OBJS:.o=.d): ;
-include $$(BCZ_$(1)_OBJS:.o=.d)
endef

BCZ_HOST_CC := $(HOST_CC) -O2
BCZ_SAN_CC  := $(HOST_CC) -O1 -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all
BCZ_FUZZ_CC := $(FUZZ_CC) -O1 -fsanitize=fuzzer-no-link,address,undefined
$(eval $(call BCZ_VARIANT,HOST,host,$$(BCZ_HOST_CC)))
$(eval $(call BCZ_VARIANT,SAN,san,$$(BCZ_SAN_CC)))
$(eval $(call BCZ_VARIANT,FUZZ,fuzz,$$(BCZ_FUZZ_CC)))

# SPDX-License-Identifier: GPL-3.0-or-later
# Shared C settings for every firmware part. Included by the top-level Makefile before the
# per-part makefiles (sorted include order: firmware/common.mk comes before firmware/*/).
APT_PACKAGES += gcc make clang libclang-rt-14-dev gcc-arm-none-eabi libnewlib-arm-none-eabi

FW_BUILD := $(BUILD)/fw
# The flying plant's library (firmware/plant/plant.mk): every rule that runs the emulated world
# needs it (its drones fly), so it is named here, before the per-part makefiles read their rules.
FW_PLANT_LIB := $(FW_BUILD)/plant/libcfplant.so
HOST_CC  ?= gcc
FUZZ_CC  ?= clang
ARM_CC   ?= arm-none-eabi-gcc
ARM_SIZE ?= arm-none-eabi-size
ARM_AR   ?= arm-none-eabi-ar

# Warnings are errors everywhere.
C_WARN   := -std=c11 -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -Wmissing-prototypes \
            -Wdouble-promotion -Wformat=2 -Wundef
HOST_CFLAGS := $(C_WARN) -O2 -g
SAN_CFLAGS  := $(C_WARN) -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined \
               -fno-sanitize-recover=all
FUZZ_CFLAGS := $(C_WARN) -O1 -g -fsanitize=fuzzer,address,undefined
ARM_CFLAGS  := $(C_WARN) -Os -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard \
               -ffunction-sections -fdata-sections

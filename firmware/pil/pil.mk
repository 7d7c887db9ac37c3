# SPDX-License-Identifier: GPL-3.0-or-later
# firmware/pil: the firmware core (CMSIS-DSP, Cortex-M4F hard-float) in a bare-metal harness for
# QEMU's netduinoplus2 (STM32F405, the Crazyflie's MCU), timed per call under -icount. The host side
# is the package hil/pil: `python -m hil.pil.inputs` generates the harness's inputs, `python -m
# hil.pil.run` runs it and reports against the budgets (hil/pil/budgets.py).
#
#   make pil        build, run under QEMU, print the cost table and the core's flash/RAM vs budget
#   pil-test        (make test) the same run with the budgets enforced; tests/firmware/test_pil.py
#                   then runs `make pil` twice and asserts the budgets and identical counts
#
# PIL_ICOUNT_SHIFT is compiled into the harness and passed to QEMU: the harness checks its
# SysTick calibration against it, so the two cannot disagree silently.
APT_PACKAGES += qemu-system-arm

PIL_DIR          := firmware/pil
PIL_OUT          := $(FW_BUILD)/pil
PIL_ELF          := $(PIL_OUT)/pil.elf
PIL_INPUTS       := $(PIL_OUT)/pil_inputs.c
PIL_BUDGETS      := fixtures/budgets/pil/pil.toml
PIL_ICOUNT_SHIFT ?= 7
PIL_QEMU         ?= qemu-system-arm
PIL_TIMEOUT_S    ?= 60

PIL_SRCS    := $(wildcard $(PIL_DIR)/*.c) $(PIL_INPUTS) $(FC_CORE_DIR)/tests/fc_test_tables.c \
               firmware/sitl/uwb/tdoa3_decode.c
PIL_HDRS    := $(wildcard $(PIL_DIR)/*.h) $(FC_CORE_HDRS) $(FC_CORE_DIR)/tests/fc_test_tables.h \
               firmware/sitl/uwb/tdoa3_decode.h
PIL_CFLAGS  := $(ARM_CFLAGS) -DPIL_ICOUNT_SHIFT=$(PIL_ICOUNT_SHIFT) -I$(PIL_DIR) $(FC_CORE_INC) \
               -I$(FC_CORE_DIR)/src -I$(FC_CORE_DIR)/tests -Ifirmware/sitl/uwb
PIL_LDFLAGS := -nostartfiles -T $(PIL_DIR)/stm32f405.ld -Wl,--gc-sections -Wl,-Map,$(PIL_OUT)/pil.map
PIL_GEN_DEPS := hil/pil/inputs.py fixtures/formations/seven.toml fixtures/scenarios/lps_static.toml \
                $(wildcard emulator/*.py emulator/codecs/*.py fixtures/anchors/*.toml)
PIL_RUN     := $(PY) -m hil.pil.run --elf $(PIL_ELF) --shift $(PIL_ICOUNT_SHIFT) --qemu $(PIL_QEMU) \
               --timeout $(PIL_TIMEOUT_S) --budgets $(PIL_BUDGETS) --core-lib $(FC_CORE_ARM_LIB) \
               --core-state $(FC_CORE_ARM_STATE) --size $(ARM_SIZE)

$(PIL_INPUTS): $(PIL_GEN_DEPS) | $(VENV_STAMP) $(FW_PLANT_LIB)
	@mkdir -p $(@D)
	$(PY) -m hil.pil.inputs $@

# One compile and link: the sources are few and the harness is rebuilt only when one changes.
$(PIL_ELF): $(PIL_SRCS) $(PIL_HDRS) $(PIL_DIR)/stm32f405.ld $(FC_CORE_ARM_LIB) $(PIL_DIR)/pil.mk
	@mkdir -p $(@D)
	$(ARM_CC) $(PIL_CFLAGS) $(PIL_LDFLAGS) $(PIL_SRCS) $(FC_CORE_ARM_LIB) -lm -o $@

.PHONY: pil pil-test pil-build

pil-build: $(PIL_ELF) $(FC_CORE_ARM_STATE) $(FC_CORE_ARM_LIB)

pil: $(APT_STAMP) $(VENV_STAMP) pil-build
	@$(PIL_RUN)

pil-test: $(APT_STAMP) $(VENV_STAMP) pil-build
	@$(PIL_RUN) --check

FW_TEST_TARGETS += pil-test
FW_LINT_TARGETS += $(PIL_ELF)

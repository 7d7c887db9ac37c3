# SPDX-License-Identifier: GPL-3.0-or-later
# firmware/crazyflie: the bench's on-board app, an out-of-tree app for crazyflie-firmware
# (CF_FIRMWARE_DIR, firmware/crazyflie_firmware.mk), built two ways; no Bitcraze file is changed.
#
#   make cf-app        build/crazyflie/core/cf2.{bin,elf,map}: the app with the project's
#                      firmware/core (AFC, RAL, P2P), firmware/link and the fake DW1000;
#                      build/crazyflie/fork/cf2.*: the app as a fork would use it (CRAZYFLIE_BASE is
#                      the fork; the unmodified pinned tree stands in for one): only the fake DW1000,
#                      the link and setpoint capture
#   make cf-app-size   both ELFs against fixtures/budgets/crazyflie/size.toml (flash, static RAM,
#                      CCM; the stock image leaves 552 B of CCM and about 36 KB of RAM,
#                      docs/crazyflie.md §1.1)
#   make cf-app-stack  the static worst-case stack of the app task and of the sensors and Loco deck
#                      tasks the app's wrappers run on (the deepest path in the .su/.ci call graph of
#                      every object, plus the task-switch context) against the [stack] section of
#                      the same file (hil/crazyflie/stack.py, docs/crazyflie.md §12)
#   make cf-flash DUT=radio://…   flashes the core build with cflib's bootloader
#                      (hil/crazyflie/flash.py, docs/crazyflie.md §1.6)
#
# Each way builds in a shadow of firmware/crazyflie/app under build/crazyflie/<way>/app: oot.mk
# builds next to its Makefile (OOT ?= $(PWD), so make runs from that folder; docs/crazyflie.md
# §1.3), and the shadow's src/link, src/dw1000 and (core) src/core are symlinks to the project's
# sources with a generated Kbuild. Bitcraze's make is a foreign build, run without this make's
# MAKEFLAGS. The app's own files (and the project's sources it builds) get CF_APP_WARN through their
# directories' ccflags-y; Bitcraze's files keep their flags. The linker's --wrap list goes in
# LDFLAGS (the firmware has no hook for extra linker flags, docs/crazyflie.md §1.3), which also
# reaches every partial link (ld -r) of the Kbuild tree; the app's Kbuilds drop it from theirs
# (app/Kbuild says why, docs/crazyflie.md §1.4). The wraps: the fake DW1000 under the Loco driver
# (spiExchange, digitalRead, digitalWrite; docs/crazyflie.md §4.1), setpoint capture
# (commanderSetSetpoint), the motors kept off (motorsSetRatio, motorsBeep, motorsTest,
# motorsStop; app/src/motors_off.c) and the IMU from the plant (bmi088_get_gyro_data,
# bmi088_get_accel_data; app/src/imu_wrap.c, docs/crazyflie.md §11). The shadow's src/imu links
# to firmware/imu (the synthesiser).
# The core way uses the firmware's own CMSIS-DSP (it already builds arm_mat_*), not firmware/cmsis.mk.

CF_APP_SRC        := firmware/crazyflie/app
CF_APP_DW1000_DIR ?= firmware/crazyflie/dw1000
CF_APP_OUT        := $(BUILD)/crazyflie
CF_APP_WAYS       := core fork
CF_APP_JOBS       ?= 2
CF_APP_BUDGET     := fixtures/budgets/crazyflie/size.toml
CF_APP_WRAPS      := spiExchange digitalRead digitalWrite commanderSetSetpoint \
                     motorsSetRatio motorsBeep motorsTest motorsStop \
                     bmi088_get_gyro_data bmi088_get_accel_data
cf_app_comma := ,
cf_app_space := $(subst ,, )
CF_APP_LDFLAGS := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 \
                  -Wl,$(subst $(cf_app_space),$(cf_app_comma),$(addprefix --wrap=,$(CF_APP_WRAPS)))
CF_APP_WARN    := -Wall -Wextra -Werror -Wshadow -Wdouble-promotion -Wformat=2 -Wundef -Wmissing-prototypes
CF_APP_INC_fork := -I$(abspath firmware/link) -I$(abspath $(CF_APP_DW1000_DIR)) -I$(abspath firmware/imu)
CF_APP_INC_core := $(CF_APP_INC_fork) -I$(abspath firmware/core/include)
# Every object of the build (Bitcraze's, FreeRTOS's and the app's) writes its frame sizes (.su) and
# call graph (.ci) next to its .o, through Bitcraze's EXTRA_CFLAGS (scripts/Makefile.lib adds it to
# every directory's ccflags-y). Neither flag changes the code; the stack budget reads them.
CF_APP_STACK_CFLAGS := -fstack-usage -fcallgraph-info=su

CF_APP_BINS := $(foreach w,$(CF_APP_WAYS),$(CF_APP_OUT)/$(w)/cf2.bin)
CF_APP_ELFS := $(CF_APP_BINS:.bin=.elf)

# cf_app_subdir <shadow dir> <source files>: symlinks and a Kbuild building every .c among them.
define cf_app_subdir
mkdir -p $(1) && rm -f $(1)/* && ln -s $(abspath $(2)) $(1)/ && \
{ echo 'ccflags-y += $$(CF_APP_WARN) $$(CF_APP_INC)'; \
  echo 'override LDFLAGS := $$(filter-out -Wl$$(comma)--wrap=%,$$(LDFLAGS))'; \
  echo 'obj-y += $(patsubst %.c,%.o,$(notdir $(filter %.c,$(2))))'; } > $(1)/Kbuild
endef

.PHONY: cf-app cf-app-size cf-app-stack cf-flash cf-app-force

cf-app: $(CF_APP_BINS)
	@for w in $(CF_APP_WAYS); do echo "cf-app $$w: $(CF_APP_OUT)/$$w/cf2.bin" \
	  "($$(stat -c %s $(CF_APP_OUT)/$$w/cf2.bin) B; log $(CF_APP_OUT)/$$w/build.log)"; done

# Always run: Bitcraze's make decides what is out of date (the first build of a way takes about a
# minute on 2 cores, docs/crazyflie.md §1.1; a rebuild of an app change a few seconds). The tree
# must be a git checkout: the firmware's version step runs git rev-parse HEAD (docs/crazyflie.md
# §1.2). The saved command of the final link (build/.firmware.cmd) is removed first: Kbuild would
# otherwise reuse the first build's link line, and its --wrap list, for ever (docs/crazyflie.md §1.4).
.SECONDEXPANSION:
$(CF_APP_BINS): $(CF_APP_OUT)/%/cf2.bin: cf-app-force $$(CF_FIRMWARE_STAMP) | $$(CF_FIRMWARE_CHECK) $(APT_STAMP)
	@test -f $(CF_APP_DW1000_DIR)/fake_dw1000.c || { echo "cf-app: $(CF_APP_DW1000_DIR)/fake_dw1000.c" \
	  "(the fake DW1000 register model) is missing" >&2; exit 1; }
	@test -e '$(CF_FIRMWARE_DIR)/.git' || { echo "cf-app: $(CF_FIRMWARE_DIR) is not a git checkout: the" \
	  "firmware's version step runs git rev-parse HEAD in it (a plain copy cannot build)" >&2; exit 1; }
	@set -e; d='$(CF_APP_OUT)/$*/app'; mkdir -p "$$d/src"; \
	for f in Makefile Kbuild app-config; do ln -sfn '$(abspath $(CF_APP_SRC))'/$$f "$$d/$$f"; done; \
	find "$$d/src" -maxdepth 1 -type l -delete; \
	rm -f "$$d/build/.firmware.cmd"; \
	for f in '$(abspath $(CF_APP_SRC))'/src/*; do ln -sfn "$$f" "$$d/src/"; done; \
	$(call cf_app_subdir,$$d/src/link,$(wildcard firmware/link/*.c firmware/link/*.h)); \
	$(call cf_app_subdir,$$d/src/dw1000,$(wildcard $(CF_APP_DW1000_DIR)/fake_dw1000.c $(CF_APP_DW1000_DIR)/fake_dw1000.h)); \
	$(call cf_app_subdir,$$d/src/imu,$(wildcard firmware/imu/*.c firmware/imu/*.h)); \
	if [ '$*' = core ]; then \
	  $(call cf_app_subdir,$$d/src/core,$(wildcard firmware/core/src/*.c firmware/core/src/*.h)); \
	else rm -rf "$$d/src/core"; fi
	@echo "cf-app $*: building cf2 with the app against $(CF_FIRMWARE_DIR) (log: $(CF_APP_OUT)/$*/build.log)"
	@cd '$(CF_APP_OUT)/$*/app' && env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL make -j$(CF_APP_JOBS) \
	  CRAZYFLIE_BASE='$(CF_FIRMWARE_DIR)' CF_APP_WAY=$* CF_APP_WARN='$(CF_APP_WARN)' \
	  CF_APP_INC='$(CF_APP_INC_$*)' EXTRA_CFLAGS='$(CF_APP_STACK_CFLAGS)' LDFLAGS='$(CF_APP_LDFLAGS)' > '$(abspath $(CF_APP_OUT))/$*/build.log' 2>&1 || \
	  { grep -B2 -A6 -m5 -E 'error|warning' '$(abspath $(CF_APP_OUT))/$*/build.log' >&2 || tail -n 40 '$(abspath $(CF_APP_OUT))/$*/build.log' >&2; echo "cf-app $*: the firmware build failed" \
	    "(log: $(CF_APP_OUT)/$*/build.log)" >&2; exit 1; }
	@cp '$(CF_APP_OUT)/$*/app/build/cf2.bin' '$(CF_APP_OUT)/$*/app/build/cf2.elf' \
	  '$(CF_APP_OUT)/$*/app/build/cf2.map' '$(CF_APP_OUT)/$*/'

cf-app-force:

$(CF_APP_ELFS): %.elf: %.bin ;

cf-app-size: $(CF_APP_BINS) | $(VENV_STAMP)
	@$(PY) -m hil.crazyflie.size $(CF_APP_BUDGET) $(foreach w,$(CF_APP_WAYS),$(w)=$(CF_APP_OUT)/$(w)/cf2.elf)

cf-app-stack: $(CF_APP_BINS) | $(VENV_STAMP)
	@$(PY) -m hil.crazyflie.stack $(CF_APP_BUDGET) $(foreach w,$(CF_APP_WAYS),$(w)=$(CF_APP_OUT)/$(w)) \
	  $(addprefix --wrap ,$(CF_APP_WRAPS))

cf-flash: $(CF_APP_OUT)/core/cf2.bin | $(VENV_STAMP)
	@$(PY) -m hil.crazyflie.flash '$(DUT)' $<

# Two cf2 builds (about a minute each on 2 cores from scratch, seconds when up to date) and the checks
# (the stack check about 1 s).
FW_TEST_TARGETS += cf-app cf-app-size cf-app-stack

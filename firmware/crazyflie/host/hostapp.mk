# SPDX-License-Identifier: GPL-3.0-or-later
# cf-hostapp: the Crazyflie app (firmware/crazyflie/app/src) on the host, with the Bitcraze code it
# runs with on a Crazyflie, in real time on FreeRTOS's POSIX port. The DUT kind `cfhost`
# (hil/dut/cfhost.py) starts it and talks to it with cflib over udp://, as to a Crazyflie.
#
#   build/fw/crazyflie/host/plain/cf-hostapp, san/…   plain and under ASan+UBSan (all of it)
#   crazyflie-hostapp-test                            tests/firmware/test_cf_hostapp.py alone (both
#                                                     builds, a short live run on the sanitizer
#                                                     build, a burst: about 20 s). make test builds
#                                                     both binaries and its pytest run collects it.
#
# What runs (docs/crazyflie.md §13):
#  - the app, unmodified: link_task.c, glue_core.c (the core way), setpoint_capture.c,
#    dw1000_bus.c, imu_plant.c (the IMU from the plant), with firmware/link, firmware/core,
#    firmware/imu and the fake DW1000; motors_off.c and imu_wrap.c are left out (the host has no
#    motors and no BMI088 driver to wrap);
#  - from the pinned tree, unmodified (CF_FIRMWARE_DIR): the Loco path of host.mk (locodeck.c, the
#    three algorithms, the TDoA engine, libdw1000), the estimator (estimator.c with the Kalman and
#    complementary estimators, kalman_core and every mm_*, the outlier filters, the supervisor and
#    sub-sampler), the CRTP stack (crtp.c, crtpservice.c, platformservice.c, app_channel.c, mem.c,
#    crtp_mem.c, log.c, param_logic.c, param_task.c, worker.c), the commander (commander.c,
#    crtp_commander*.c with the high-level commander's planner), their CMSIS-DSP and the FreeRTOS
#    kernel with its POSIX port;
#  - host shims (this directory): host_deck.c (deck SPI, pins, EXTI), host_link.c (a
#    crtpLinkOperations on UDP, one CRTP packet per datagram as cflib's udp:// driver speaks),
#    host_platform.c (usecTimestamp, configblock, system start, storage, the platform's strings),
#    host_stabilizer.c (a 1 kHz stabilizer: the sensors task's sample, the counts of imu_plant.c's
#    sensor side, then stateEstimator() as stabilizer.c calls it; the stateEstimate log group),
#    host_app.c (main: system start as system.c and comm.c order it) and host_sections.ld (the log,
#    param, deck and event-trigger tables the tree's linker script gathers, INSERTed into the
#    host's default script).
# Bitcraze's and FreeRTOS's files build with -w (host.mk says why); the project's with warnings
# as errors, the tree's headers as system headers. firmware/imu is named here, not through imu.mk's
# variables: imu.mk is included after this file. The tree's stamps are the prerequisites, never
# its files (host.mk's comment).

FW_CFHA_OUT  := $(FW_CFH_OUT)
FW_CFHA_BINS := $(FW_CFHA_OUT)/plain/cf-hostapp $(FW_CFHA_OUT)/san/cf-hostapp
FW_CFHA_APP  := firmware/crazyflie/app/src
FW_CFHA_SHIM_SRCS := $(addprefix $(FW_CFH_DIR)/,host_deck.c host_link.c host_platform.c host_stabilizer.c host_app.c)
FW_CFHA_OWN_SRCS := $(FW_CFHA_SHIM_SRCS) \
  $(addprefix $(FW_CFHA_APP)/,link_task.c glue_core.c setpoint_capture.c dw1000_bus.c imu_plant.c) \
  $(wildcard firmware/link/*.c) $(wildcard firmware/core/src/*.c) $(FW_DW_SRCS) \
  $(wildcard firmware/imu/*.c)
FW_CFHA_OWN_HDRS := $(wildcard $(FW_CFH_DIR)/*.h $(FW_CFH_DIR)/shim/*.h $(FW_CFHA_APP)/*.h firmware/link/*.h \
  firmware/core/include/*.h firmware/core/src/*.h) $(FW_DW_HDRS) \
  $(wildcard firmware/imu/*.h)
FW_CFHA_LDSCRIPT := $(FW_CFH_DIR)/host_sections.ld
FW_CFHA_OWN_INC := -I$(FW_CFH_DIR) -I$(FW_CFH_DIR)/shim -I$(FW_CFHA_APP) -Ifirmware/link -Ifirmware/core/include \
  -Ifirmware/core/src $(FW_DW_INC) -Ifirmware/imu
# The linker's --wrap of Bitcraze's functions as the Crazyflie build wraps them
# (firmware/crazyflie/crazyflie.mk: CF_APP_WRAPS), but for the motors' and the BMI088 driver's,
# which the host does not build (host_stabilizer.c calls the app's imu_plant.c in their place).
FW_CFHA_WRAPS := spiExchange digitalRead digitalWrite commanderSetSetpoint
fw_cfha_comma := ,
# -no-pie: param_logic.c and platformservice.c hold addresses in uint32_t, which a non-PIE image's
# static data and code fit (cf2 is a 32-bit target).
FW_CFHA_LDFLAGS = -no-pie -Wl,-T,$(FW_CFHA_LDSCRIPT) $(addprefix -Wl$(fw_cfha_comma)--wrap=,$(FW_CFHA_WRAPS)) -lpthread -lm

FW_CFHA_SRC_DIR = $(CF_FIRMWARE_DIR)/src
FW_CFHA_TREE_INC = $(FW_CFH_TREE_INC) $(FW_CFHA_SRC_DIR)/modules/interface/controller
FW_CFHA_BITCRAZE_SRCS = \
  $(filter-out %/tdoaEngineInstance.c %/statsCnt.c %/clockCorrectionEngine.c,$(FW_CFH_BITCRAZE_SRCS)) \
  $(addprefix $(FW_CFHA_SRC_DIR)/modules/src/,tdoaEngineInstance.c crtp.c crtpservice.c platformservice.c \
    app_channel.c mem.c crtp_mem.c log.c param_logic.c param_task.c worker.c commander.c crtp_commander.c \
    crtp_commander_generic.c crtp_commander_rpyt.c crtp_commander_high_level.c planner.c pptraj.c \
    pptraj_compressed.c estimator/estimator.c estimator/estimator_kalman.c \
    estimator/estimator_complementary.c estimator/position_estimator_altitude.c sensfusion6.c \
    axis3fSubSampler.c kalman_supervisor.c eventtrigger.c outlierfilter/outlierFilterTdoa.c \
    outlierfilter/outlierFilterLighthouse.c) \
  $(wildcard $(FW_CFHA_SRC_DIR)/modules/src/kalman_core/*.c) \
  $(addprefix $(FW_CFHA_SRC_DIR)/utils/src/,statsCnt.c clockCorrectionEngine.c filter.c crc32.c num.c \
    rateSupervisor.c) \
  $(addprefix $(FW_CFH_CMSIS)/DSP/Source/,CommonTables/arm_common_tables.c FastMathFunctions/arm_cos_f32.c \
    FastMathFunctions/arm_sin_f32.c MatrixFunctions/arm_mat_mult_f32.c \
    MatrixFunctions/arm_mat_inverse_f32.c     MatrixFunctions/arm_mat_scale_f32.c MatrixFunctions/arm_mat_trans_f32.c)

FW_TEST_TARGETS += $(FW_CFHA_BINS)

.PHONY: crazyflie-hostapp-test cf-hostapp

cf-hostapp: $(FW_CFHA_OUT)/plain/cf-hostapp

crazyflie-hostapp-test: $(FW_CFHA_BINS) | $(VENV_STAMP) $(FW_PLANT_LIB)
	$(PY) -m pytest -q -p no:cacheprovider tests/firmware/test_cf_hostapp.py

.SECONDARY: $(FW_CFHA_OUT)/plain/bitcraze_app.a $(FW_CFHA_OUT)/san/bitcraze_app.a

# The firmware's version.c, made from the tree's template as its build makes it
# (tools/make/versionTemplate.py), with the pinned commit's revision: the firmware.* params.
FW_CFHA_VERSION_SED = -e 's/{local_revision}/0/' -e 's/{revision}/$(CF_FIRMWARE_COMMIT)/' \
  -e 's/{tag}/$(CF_FIRMWARE_REF) host/' -e 's/{branch}//' -e 's/{modified}/false/' \
  -e 's/{productionRelease}/false/' -e 's/{irevision0}/0x$(shell printf %.8s $(CF_FIRMWARE_COMMIT))/' \
  -e 's/{irevision1}/0x$(shell printf %.4s $(patsubst $(shell printf %.8s $(CF_FIRMWARE_COMMIT))%,%,$(CF_FIRMWARE_COMMIT)))/'

# The idle task sleeps (host_platform.c): every file, FreeRTOS's tasks.c included, sees the hook on.
FW_CFHA_DEFS := $(FW_CFH_DEFS) -DconfigUSE_IDLE_HOOK=1
# Bitcraze's files store words through byte pointers into packed CRTP packets (platformservice.c's
# protocol version, log.c, param_logic.c): the Cortex-M4 allows unaligned word access, so UBSan's
# alignment check is off for them (it stays on for the project's files).
FW_CFHA_BITCRAZE_CFLAGS_plain := $(FW_CFH_BITCRAZE_CFLAGS_plain)
FW_CFHA_BITCRAZE_CFLAGS_san   := $(FW_CFH_BITCRAZE_CFLAGS_san) -fno-sanitize=alignment

$(FW_CFHA_OUT)/%/bitcraze_app.a: $(FW_CFH_AUTOCONF_STAMP) $(wildcard $(FW_CFH_DIR)/shim/*.h) $(FW_CFH_DIR)/hostapp.mk
	@rm -rf $(@D)/bitcraze_app && mkdir -p $(@D)/bitcraze_app
	@sed $(FW_CFHA_VERSION_SED) '$(FW_CFHA_SRC_DIR)/utils/src/version.vtpl' > $(@D)/bitcraze_app/version.c
	@echo "crazyflie host app ($*): compiling $(words $(FW_CFHA_BITCRAZE_SRCS)) files of $(CF_FIRMWARE_DIR)"
	@set -e; for src in $(FW_CFHA_BITCRAZE_SRCS); do \
	  $(HOST_CC) $(FW_CFHA_BITCRAZE_CFLAGS_$*) $(FW_CFHA_DEFS) -I$(FW_CFH_DIR)/shim \
	    $(addprefix -I,$(FW_CFHA_TREE_INC)) -c -o $(@D)/bitcraze_app/$$(basename $$src .c).o $$src; \
	  done
	@$(HOST_CC) $(FW_CFHA_BITCRAZE_CFLAGS_$*) $(addprefix -I,$(FW_CFHA_TREE_INC)) -c -o $(@D)/bitcraze_app/version.o \
	  $(@D)/bitcraze_app/version.c
	@rm -f $@ && ar rcs $@ $(@D)/bitcraze_app/*.o

$(FW_CFHA_OUT)/%/cf-hostapp: $(FW_CFHA_OWN_SRCS) $(FW_CFHA_OWN_HDRS) $(FW_CFHA_LDSCRIPT) $(FW_CFHA_OUT)/%/bitcraze_app.a
	$(HOST_CC) $(FW_CFH_OWN_CFLAGS_$*) $(FW_CFHA_DEFS) $(FW_CFHA_OWN_INC) \
	  $(addprefix -isystem ,$(FW_CFHA_TREE_INC)) -o $@ $(FW_CFHA_OWN_SRCS) \
	  -Wl,--whole-archive $(@D)/bitcraze_app.a -Wl,--no-whole-archive $(FW_CFHA_LDFLAGS)

# `make hil DUT=cfhost` (or cfhost-san) builds its binary before the run (the DUT kind would
# build it too, hil/dut/cfhost.py).
FW_BUILD_TARGETS += $(if $(filter cfhost,$(DUT)),$(FW_CFHA_OUT)/plain/cf-hostapp) \
                    $(if $(filter cfhost-san,$(DUT)),$(FW_CFHA_OUT)/san/cf-hostapp)

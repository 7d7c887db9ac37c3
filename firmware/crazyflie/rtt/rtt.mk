# SPDX-License-Identifier: GPL-3.0-or-later
# The debug link: the bench's link frames over SWD (SEGGER RTT, firmware/LINK_FRAMES.md §10).
# The DUT side is firmware/link/rtt.{h,c} (portable, in every build of firmware/link, the Crazyflie
# app's included); the app's control block is the symbol _SEGGER_RTT of cf2.elf.
#
#   build/fw/rtt/rtt_echo, build/fw/rtt/san/rtt_echo
#                 the DUT side on the host, its control block in a shared file mapping
#                 (rtt_echo.c); tests/hil/test_rtt_link.py builds the ASan+UBSan one through this
#                 rule and drives it through a stand-in for OpenOCD and the bench's RttLink
#   make rtt-server [RTT_PORT=9090] [RTT_ELF=build/crazyflie/core/cf2.elf]
#                 starts OpenOCD on an ST-Link attached to a running Crazyflie (not run here: it
#                 needs the probe): the control block's address and size from the ELF's symbols,
#                 RTT polled every millisecond (OpenOCD's default is 100 ms), channel 0 served on
#                 TCP RTT_PORT for hil's rtt:// DUT kind (hil/dut/rtt_dut.py). Start it once the
#                 Crazyflie has booted: `rtt start` searches once (OpenOCD 0.12 does not retry), and
#                 the app writes the block's id when its task starts

RTT_DIR   := firmware/crazyflie/rtt
RTT_OUT   := $(FW_BUILD)/rtt
RTT_SRCS  := $(RTT_DIR)/rtt_echo.c $(wildcard firmware/link/*.c)
RTT_DEPS  := $(RTT_SRCS) $(wildcard firmware/link/*.h)
RTT_PORT  ?= 9090
RTT_ELF   ?= $(BUILD)/crazyflie/core/cf2.elf
RTT_OPENOCD ?= openocd
ARM_NM    ?= arm-none-eabi-nm

.PHONY: rtt-server

$(RTT_OUT)/rtt_echo: $(RTT_DEPS)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) -Ifirmware/link -o $@ $(RTT_SRCS)

$(RTT_OUT)/san/rtt_echo: $(RTT_DEPS)
	@mkdir -p $(@D)
	$(HOST_CC) $(SAN_CFLAGS) -Ifirmware/link -o $@ $(RTT_SRCS)

# `nm -S` gives the symbol's address and size; OpenOCD searches that range for the "SEGGER RTT" id.
# OpenOCD comes from Debian: the target installs it the way the setup installs its packages (as root,
# only when missing); nothing in make test needs it.
# RTT_ELF must be the image the Crazyflie runs (make cf-flash flashes the core build's cf2.bin), so it
# is not rebuilt here.
rtt-server:
	@test -f '$(RTT_ELF)' || { echo "rtt-server: no $(RTT_ELF); make cf-app and cf-flash first" >&2; exit 1; }
	@command -v $(RTT_OPENOCD) >/dev/null || dpkg-query -W -f='$${Status}' openocd 2>/dev/null | grep -q "install ok installed" || { \
	  echo "rtt-server: installing Debian package openocd"; \
	  if [ "$$(id -u)" != 0 ]; then echo "rtt-server: need root (or sudo apt-get install openocd)" >&2; exit 1; fi; \
	  apt-get install -y -qq --no-install-recommends openocd >/dev/null 2>&1 || \
	  { apt-get update -qq >/dev/null && apt-get install -y -qq --no-install-recommends openocd >/dev/null; }; }
	@command -v $(RTT_OPENOCD) >/dev/null || { echo "rtt-server: no $(RTT_OPENOCD) after installing openocd" >&2; exit 1; }
	@set -e; read addr size <<< "$$($(ARM_NM) -S '$(RTT_ELF)' | awk '$$4 == "_SEGGER_RTT" { print $$1, $$2 }')"; \
	test -n "$$addr" || { echo "rtt-server: $(RTT_ELF) has no _SEGGER_RTT symbol" >&2; exit 1; }; \
	echo "rtt-server: control block at 0x$$addr (0x$$size B), channel 0 on port $(RTT_PORT)"; \
	exec $(RTT_OPENOCD) -f interface/stlink.cfg -f target/stm32f4x.cfg \
	  -c init -c "rtt setup 0x$$addr 0x$$size \"SEGGER RTT\"" -c "rtt polling_interval 1" \
	  -c "rtt start" -c "rtt server start $(RTT_PORT) 0"

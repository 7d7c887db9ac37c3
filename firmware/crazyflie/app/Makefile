# SPDX-License-Identifier: GPL-3.0-or-later
# The bench's Crazyflie app, an out-of-tree (OOT) app for crazyflie-firmware built by Bitcraze's
# tools/make/oot.mk. Build it with the project's `make cf-app` (firmware/crazyflie/crazyflie.mk):
# that runs make in a shadow of this folder under build/crazyflie/<way>/app (oot.mk uses
# OOT ?= $(PWD) and writes its build/ next to the Makefile), passing CRAZYFLIE_BASE, CF_APP_WAY,
# CF_APP_WARN, CF_APP_INC and the linker's --wrap list in LDFLAGS (docs/crazyflie.md §1.3).
CRAZYFLIE_BASE ?= $(error CRAZYFLIE_BASE is not set: build with the project's `make cf-app`)
OOT_CONFIG := $(PWD)/app-config

include $(CRAZYFLIE_BASE)/tools/make/oot.mk

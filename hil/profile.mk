# SPDX-License-Identifier: GPL-3.0-or-later
# The control-rate profile (included by the top Makefile; issue 5, thesis §3.6.2 / Fig. 3.10): the
# package hil/profile/ behind `hil profile`.
#
#   make profile     sweep fixtures/scenarios/profile.toml on the SITL drone in lockstep (drones x
#                    DUT mode x anchors x P2P TX policy, 2 worker processes), then write
#                    $(PROFILE_OUT)/rates.csv, rates.md, cpu_load.md (rates x PIL costs) and
#                    fig_3_10.png; the runs are recorded to $(PROFILE_OUT)/recordings.
#                    PROFILE_ARGS passes options to `hil profile`, e.g. PROFILE_ARGS="--drones 4 --mode p2p".

PROFILE_OUT  ?= out/profile
PROFILE_ARGS ?=

.PHONY: profile

profile: setup $(FW_BUILD_TARGETS)
	@$(VENV)/bin/hil profile --out $(PROFILE_OUT) --pil-shift $(PIL_ICOUNT_SHIFT) $(PROFILE_ARGS)

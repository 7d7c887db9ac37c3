# SPDX-License-Identifier: GPL-3.0-or-later
# The bench's make targets (included by the top Makefile).
#
#   make record      run every scenario on the SITL drone and write the trimmed CI recordings
#                    (recordings/*.mcap, <= 1 MB each, provenance dut = sitl; full ones in
#                    out/recordings/full)
#
# `make hil TEST=<name> [DUT=<spec>]` (top Makefile) runs the scenario tests of tests/scenarios for
# scenario <name> (fixtures/scenarios/<name>.toml) against that DUT through the pytest plugin
# (hil/pytest_plugin.py, --scenario): each variant a budget judges is recorded to its own file
# under $(HIL_RECORD_DIR), its committed recording re-judged, and a budget table printed per run.

HIL_RECORD_DIR ?= out/recordings

.PHONY: record

record: setup $(FW_BUILD_TARGETS)
	@$(VENV)/bin/hil record --out recordings --work $(HIL_RECORD_DIR)/full

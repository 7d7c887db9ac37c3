# SPDX-License-Identifier: GPL-3.0-or-later
# The statistics over seeds (included by the top Makefile; issue 8 item 5): the package hil/sweep/
# behind `hil sweep`. Long (tens of seeded closed-loop runs); not part of `make test`.
#
#   make sweep       the thesis experiments' statistical budgets (fixtures/budgets, over_seeds): ral_drift
#                    with RAL (RMSE after the drift, p95 over 20 seeds) and afc_converge (convergence
#                    time, p95 over 20 seeds), on every local core; the worst seeds' recordings and
#                    <run>_sweep.json in $(SWEEP_OUT). SWEEP_ARGS passes options to `hil sweep`, e.g.
#                    SWEEP_ARGS="--ray local" or SWEEP_ARGS="--ray <address> --keep-worst 3".
#                    Exits non-zero when any of them did not pass, after running both.
#   make thesis-table  the README's table "The thesis's experiments on the bench": every run of
#                    fixtures/thesis/experiments.toml over $(THESIS_SEEDS) seeds (hil thesis-table --run),
#                    the summaries kept in recordings/sweeps/ (commit them with the README). THESIS_ARGS
#                    passes options, e.g. THESIS_ARGS="--ray local". Long (about 140 runs).

SWEEP_OUT  ?= out/sweep
SWEEP_ARGS ?=
SWEEPS     := 'ral_drift --variant with_ral' 'afc_converge'

THESIS_SEEDS ?= 20
THESIS_ARGS  ?=

.PHONY: sweep thesis-table

sweep: setup $(FW_BUILD_TARGETS)
	@rc=0; for run in $(SWEEPS); do \
	  $(VENV)/bin/hil sweep $$run --record-dir $(SWEEP_OUT) $(SWEEP_ARGS) || rc=1; \
	done; exit $$rc

thesis-table: setup $(FW_BUILD_TARGETS)
	$(VENV)/bin/hil thesis-table --run --seeds $(THESIS_SEEDS) --sweep-dir recordings/sweeps --write README.md \
	  $(THESIS_ARGS)

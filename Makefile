# SPDX-License-Identifier: GPL-3.0-or-later
# The commands a user types. Every target does its own set-up: a .venv with the pinned Python
# dependencies, the Debian packages the build needs (installed with apt-get when missing), and
# whatever must be compiled. A second run reuses what is there.
SHELL := /bin/bash
.DEFAULT_GOAL := help
.DELETE_ON_ERROR:
export DEBIAN_FRONTEND := noninteractive

PYTHON_BOOT ?= python3
VENV        := .venv
PY          := $(VENV)/bin/python
BUILD       := build
TEST        ?= ral_drift
DUT         ?= sitl
PYTEST_ARGS ?=

# Parts of the tree append to these (firmware/*.mk, firmware/*/*.mk):
#   APT_PACKAGES      Debian packages the build needs
#   FW_BUILD_TARGETS  what `make hil` needs built
#   FW_TEST_TARGETS   C tests run by `make test` before pytest
#   FW_BENCH_TARGETS  firmware benchmarks run by `make bench`
#   FW_LINT_TARGETS   C builds with warnings as errors run by `make lint`
#   FW_FUZZ_TARGETS   libFuzzer builds run by `make fuzz`
APT_PACKAGES :=
FW_BUILD_TARGETS :=
FW_TEST_TARGETS :=
FW_BENCH_TARGETS :=
FW_LINT_TARGETS :=
FW_FUZZ_TARGETS :=

APT_STAMP  := $(BUILD)/.apt-stamp
VENV_STAMP := $(VENV)/.installed

include $(sort $(wildcard firmware/*.mk firmware/*/*.mk firmware/*/*/*.mk)) $(wildcard emulator/*.mk hil/*.mk)

.PHONY: help setup test hil lint bench fuzz clean pil

help:
	@echo "make test                    all tests (unit, firmware, sanitizers, scenarios)"
	@echo "make hil TEST=<scenario>     run one scenario (default DUT: the SITL drone)"
	@echo "make lint                    ruff + mypy + C builds with warnings as errors"
	@echo "make bench                   throughput and real-time-factor benchmarks"
	@echo "make fuzz                    build the libFuzzer targets"
	@echo "make record [DUT=…]          re-make recordings/ (trimmed runs of every judged scenario)"
	@echo "make pil                     firmware core on an emulated STM32F405 (QEMU): cost per call, flash/RAM vs budget"
	@echo "make profile                 control/UWB rate sweep on SITL (thesis Fig. 3.10) + CPU load: out/profile/"
	@echo "make sweep                   thesis experiments over 20 seeds each (hil sweep): median, p95, worst; long"
	@echo "make fuzz-long               each firmware decoder's fuzzer for 10^6 executions (ASan/UBSan); minutes"
	@echo "make soak                    an hour of real-time cf-sitl under hostile local traffic (SOAK_SECONDS=)"
	@echo "make clean                   remove build/ and out/ (keeps .venv and caches)"

$(APT_STAMP): Makefile $(wildcard firmware/*.mk firmware/*/*.mk firmware/*/*/*.mk)
	@mkdir -p $(BUILD)
	@missing=""; for p in $(sort $(APT_PACKAGES)); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "setup: installing Debian packages:$$missing"; \
	  if [ "$$(id -u)" != 0 ]; then echo "setup: need root (or sudo apt-get install$$missing)" >&2; exit 1; fi; \
	  apt-get install -y -qq --no-install-recommends $$missing >/dev/null 2>&1 || \
	  { apt-get update -qq >/dev/null && apt-get install -y -qq --no-install-recommends $$missing >/dev/null; }; \
	fi
	@touch $@

$(VENV_STAMP): pyproject.toml requirements.lock | $(APT_STAMP)
	@echo "setup: Python environment in $(VENV)"
	@test -x $(PY) || $(PYTHON_BOOT) -m venv $(VENV)
	@$(PY) -m pip install -q --disable-pip-version-check -c requirements.lock -e '.[dev]'
	@touch $@

setup: $(APT_STAMP) $(VENV_STAMP) $(EMULATOR_NATIVE)

test: setup $(FW_TEST_TARGETS)
	@$(PY) -m pytest $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests; the test tree is broken" >&2; exit 1; fi; \
	exit $$rc

# The scenario tests (tests/scenarios) of scenario $(TEST) against $(DUT): live variants recorded
# under $(HIL_RECORD_DIR) (one file each, with its report beside it), the committed recordings
# re-judged, a budget table per run. A TEST no budget judges is refused with the list of scenarios.
hil: setup $(FW_BUILD_TARGETS)
	@$(PY) -m pytest -p no:cacheprovider -q -rs tests/scenarios --scenario '$(TEST)' --dut '$(DUT)' \
	  --record-dir '$(HIL_RECORD_DIR)' --hil-report $(PYTEST_ARGS)

# mypy: every Python file (pyproject.toml), then each conftest.py alone (outside a package each is `conftest`).
lint: setup $(FW_LINT_TARGETS)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy
	@for f in $$(git ls-files -co --exclude-standard -- conftest.py '*/conftest.py'); do \
	  $(VENV)/bin/mypy --no-error-summary $$f || exit 1; done

bench: setup $(FW_BENCH_TARGETS)
	@$(PY) tests/bench/bench_emulator.py
	@$(PY) tests/bench/bench_sitl.py
	@$(PY) tests/bench/bench_bench.py

fuzz: setup $(FW_FUZZ_TARGETS)

clean:
	rm -rf $(BUILD) out

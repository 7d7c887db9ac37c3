# SPDX-License-Identifier: GPL-3.0-or-later
# make soak: SOAK_SECONDS (default an hour) of real-time cf-sitl with a logging cflib client and
# hostile traffic from other local sockets (tests/sitl/test_sitl_soak.py): the client's sample
# rate unchanged, cf-sitl's RSS flat. Not part of `make test`, which runs the same test for 20 s.

SOAK_SECONDS ?= 3600

.PHONY: soak

soak: setup $(SITL_OUT)/cf-sitl
	@SOAK_SECONDS=$(SOAK_SECONDS) $(PY) -m pytest tests/sitl/test_sitl_soak.py -q $(PYTEST_ARGS)

# SPDX-License-Identifier: GPL-3.0-or-later
# make soak: SOAK_SECONDS (default an hour) of real-time cf-sitl with a logging cflib client and
# hostile traffic from other local sockets (tests/sitl/test_sitl_soak.py): the client's sample
# rate unchanged, cf-sitl's RSS flat; then the long cflib examples against hil sitl (the motion
# ones, about 6 minutes, tests/sitl/test_sitl_cflib_examples.py with CFLIB_EXAMPLES_LONG=1; hil sitl
# needs Bitcraze's planner: cffirmware). Not part of `make test`, which
# runs the soak test for 20 s and the short examples.

SOAK_SECONDS ?= 3600

.PHONY: soak

soak: setup $(SITL_OUT)/cf-sitl $(FW_PLANT_LIB) cffirmware
	@SOAK_SECONDS=$(SOAK_SECONDS) CFLIB_EXAMPLES_LONG=1 $(PY) -m pytest tests/sitl/test_sitl_soak.py \
	  tests/sitl/test_sitl_cflib_examples.py -q $(PYTEST_ARGS)

# SPDX-License-Identifier: GPL-3.0-or-later
# Optional native build of the emulator's hot modules: mypyc (part of the pinned mypy) compiles
# the very same .py sources into C extension modules placed next to them, which Python then
# imports instead of the .py files. Without them (a fresh clone, `make emulator-native-clean`)
# the pure-Python modules run, byte for byte the same (tests/emulator/test_native.py checks it).
#
#   make emulator-native         build emulator/*.cpython-*.so and emulator/codecs/pack.cpython-*.so
#                                (and the group's shared library emulator/native__mypyc.*.so) when
#                                any emulator source changed
#   make emulator-native-clean   remove them: back to pure Python
#
# EMULATOR_NATIVE is what the top-level targets depend on (setup/test/bench); set it empty to
# skip the build (`make test EMULATOR_NATIVE=`). Stale modules (older than a source) refuse to
# import, naming the file, so an edit is never silently shadowed by old compiled code.
# -ffp-contract=off keeps the compiled floating point identical to CPython's on every
# architecture (no fused multiply-add where the source has a multiply and an add).

# The codecs stay interpreted but for their packing functions (emulator/codecs/pack.py): compiled,
# their dataclasses would reject the ill-typed packets the encoders' checks are tested with (a
# TypeError at construction instead of the encoder's ValueError); pack.py takes its values as
# ``object`` and checks them itself, so it raises the same ValueError compiled or not.
EMULATOR_NATIVE_MODULES := emulator/world.py emulator/channel.py emulator/anchor_radio.py emulator/clock.py \
                           emulator/neighbours.py emulator/clock_correction.py emulator/propagation.py \
                           emulator/codecs/pack.py
EMULATOR_NATIVE_FILES   := $(EMULATOR_NATIVE_MODULES:.py=.cpython-*.so) emulator/native__mypyc.*.so
EMULATOR_NATIVE_STAMP   := $(BUILD)/mypyc/.stamp
EMULATOR_NATIVE         ?= $(EMULATOR_NATIVE_STAMP)

# mypyc's own command line names the shared library by a hash and puts it at the top of the
# tree; this drives mypycify directly to keep it inside the package.
define EMULATOR_MYPYC_BUILD
import sys
from mypyc.build import mypycify
from setuptools import Distribution
extensions = mypycify(sys.argv[1:], group_name="emulator.native", target_dir="build/mypyc")
dist = Distribution({"name": "emulator-native", "ext_modules": extensions})
dist.script_args = ["-q", "build_ext", "--inplace", "--build-temp", "build/mypyc/temp"]
dist.parse_command_line()
dist.run_commands()
endef
export EMULATOR_MYPYC_BUILD

.PHONY: emulator-native emulator-native-clean

emulator-native: $(EMULATOR_NATIVE_STAMP)

$(EMULATOR_NATIVE_STAMP): $(wildcard emulator/*.py emulator/codecs/*.py) pyproject.toml | $(VENV_STAMP)
	@echo "native: compiling $(words $(EMULATOR_NATIVE_MODULES)) emulator modules with mypyc"
	@mkdir -p $(@D)
	@CFLAGS="-ffp-contract=off" $(PY) -c "$$EMULATOR_MYPYC_BUILD" $(EMULATOR_NATIVE_MODULES) >$(@D)/build.log 2>&1 \
	  || { cat $(@D)/build.log >&2; echo "native: mypyc build failed (log: $(@D)/build.log)" >&2; exit 1; }
	@# setuptools keeps the old time of a module whose C did not change: date them all to this build
	@# (shell patterns: the files exist only now).
	@touch $(EMULATOR_NATIVE_FILES) $@

emulator-native-clean:
	rm -f $(EMULATOR_NATIVE_FILES) $(EMULATOR_NATIVE_STAMP)

# SPDX-License-Identifier: GPL-3.0-or-later
# Bitcraze's crazyflie-firmware as a build input, at one pinned commit. Its sources never enter
# this repository: make takes a checkout the user names, or clones one into build/.
#
#   CRAZYFLIE_BASE=<dir>          use that checkout (or fork) as it is; make only checks that it
#                                 looks like a crazyflie-firmware tree and never writes into it
#   CRAZYFLIE_FIRMWARE_URL=<url>  otherwise clone this (default: Bitcraze's upstream repository;
#                                 a mirror, a fork or a git bundle work too) with its submodules,
#                                 check out the pinned ref and verify the commit, into
#                                 build/crazyflie-firmware, once
#   make cffirmware               Bitcraze's Python bindings (`make bindings_python` in that tree,
#                                 Debian swig), importable as `cffirmware` from the project's venv
#                                 (what they expose: docs/crazyflie.md §7.1)
#
# For other parts:
#   CF_FIRMWARE_DIR     the firmware tree (absolute path)
#   CF_FIRMWARE_STAMP   prerequisite: the verified clone (empty with CRAZYFLIE_BASE)
#   CF_FIRMWARE_CHECK   order-only prerequisite: the check of CRAZYFLIE_BASE (empty without it)
#   CF_FIRMWARE_COMMIT  the pinned upstream commit (the last word of hil/crazyflie_firmware.commit,
#                       which `hil --version` reads too); CF_FIRMWARE_REF its short form, the ref
#                       that is checked out (the vendored bundle tags its snapshot commit with it)
CF_FIRMWARE_COMMIT := $(lastword $(file < hil/crazyflie_firmware.commit))
CF_FIRMWARE_REF    := $(shell printf %.8s '$(CF_FIRMWARE_COMMIT)')
$(if $(filter $(CF_FIRMWARE_REF)%,$(CF_FIRMWARE_COMMIT)),,$(error CF_FIRMWARE_REF $(CF_FIRMWARE_REF) is not a prefix of CF_FIRMWARE_COMMIT $(CF_FIRMWARE_COMMIT)))

CRAZYFLIE_FIRMWARE_URL ?= https://github.com/bitcraze/crazyflie-firmware.git
APT_PACKAGES += git swig python3-dev

CF_CLONE_DIR := $(abspath $(BUILD))/crazyflie-firmware
# Inside .git: it vanishes with the clone, git status never shows it, and a new pin needs a new one.
CF_CLONE_STAMP := $(CF_CLONE_DIR)/.git/hil-pinned-$(CF_FIRMWARE_REF)

ifdef CRAZYFLIE_BASE
CF_FIRMWARE_DIR   := $(abspath $(CRAZYFLIE_BASE))
CF_FIRMWARE_STAMP :=
CF_FIRMWARE_CHECK := cf-firmware-check
else
CF_FIRMWARE_DIR   := $(CF_CLONE_DIR)
CF_FIRMWARE_STAMP := $(CF_CLONE_STAMP)
CF_FIRMWARE_CHECK :=
endif

# A crazyflie-firmware tree has these; the bindings need all of them.
CF_FIRMWARE_MARKERS := Makefile bindings/setup.py bindings/cffirmware.i \
                       src/modules/src/kalman_core/kalman_core.c src/modules/src/kalman_core/mm_tdoa.c

.PHONY: cffirmware cf-firmware-check cf-bindings-other-tree

cf-firmware-check:
	@test -d '$(CF_FIRMWARE_DIR)' || { echo "cffirmware: CRAZYFLIE_BASE=$(CRAZYFLIE_BASE): no such directory" >&2; exit 1; }
	@for f in $(CF_FIRMWARE_MARKERS); do test -f '$(CF_FIRMWARE_DIR)'/$$f || { \
	  echo "cffirmware: CRAZYFLIE_BASE=$(CRAZYFLIE_BASE) does not look like a crazyflie-firmware tree (no $$f)" >&2; \
	  exit 1; }; done

# Cloned into a temporary directory and renamed only once verified, so an interrupted or failed
# clone is never taken for a good one. The bundle CI uses holds a snapshot commit of the pin (its
# submodules' contents in-tree, so its hash differs); its SNAPSHOT.txt names the upstream commit.
$(CF_CLONE_STAMP): | $(APT_STAMP)
	@set -e; tmp='$(CF_CLONE_DIR).tmp'; rm -rf "$$tmp"; \
	echo "cffirmware: cloning $(CRAZYFLIE_FIRMWARE_URL) at $(CF_FIRMWARE_REF) into $(BUILD)/crazyflie-firmware"; \
	git clone -q --no-checkout '$(CRAZYFLIE_FIRMWARE_URL)' "$$tmp" || { \
	  echo "cffirmware: cannot clone $(CRAZYFLIE_FIRMWARE_URL); set CRAZYFLIE_FIRMWARE_URL to a reachable" \
	       "mirror or bundle, or CRAZYFLIE_BASE to a checkout" >&2; exit 1; }; \
	git -C "$$tmp" -c advice.detachedHead=false checkout -q --detach '$(CF_FIRMWARE_REF)' || { \
	  echo "cffirmware: $(CRAZYFLIE_FIRMWARE_URL) has no ref $(CF_FIRMWARE_REF)" >&2; exit 1; }; \
	git -C "$$tmp" submodule -q update --init --recursive; \
	commit=$$(git -C "$$tmp" rev-parse HEAD); \
	if [ "$$commit" = '$(CF_FIRMWARE_COMMIT)' ]; then \
	  echo "cffirmware: checked out $$commit, the pinned commit"; \
	elif head -n1 "$$tmp/SNAPSHOT.txt" 2>/dev/null | grep -q '^crazyflie-firmware $(CF_FIRMWARE_COMMIT) '; then \
	  echo "cffirmware: checked out $$commit, a snapshot of the pinned commit $(CF_FIRMWARE_COMMIT) (its SNAPSHOT.txt)"; \
	else \
	  echo "cffirmware: $(CF_FIRMWARE_REF) in $(CRAZYFLIE_FIRMWARE_URL) is commit $$commit, not the pinned" \
	       "$(CF_FIRMWARE_COMMIT) (nor a snapshot of it); clone left in $$tmp" >&2; exit 1; \
	fi; \
	rm -rf '$(CF_CLONE_DIR)'; mv "$$tmp" '$(CF_CLONE_DIR)'; echo "$$commit" > '$@'

# Bitcraze's recipe (bitcraze/crazyflie-firmware:docs/building-and-flashing/build.md): `make cf2_defconfig` (the bindings
# include the generated autoconf.h), then `make bindings_python`, which builds in the tree's own
# build/ (swig, then setup.py build_ext --inplace). To keep every output out of the firmware tree,
# both run in a shadow of it: build/cffirmware/tree links each top-level entry of the tree but has
# its own build/. The module (cffirmware.py, _cffirmware*.so) is then copied to
# build/cffirmware/python, which the venv's cffirmware.pth puts on sys.path. Rebuilt when the
# bindings' sources change, after a new clone, and when CRAZYFLIE_BASE names another tree (the
# stamp records which tree it was built from).
# Bitcraze's make is a foreign build, run as plain `make` without MAKEFLAGS: none of this
# project's flags or command-line variables reach it, and `make -n` prints it instead of running it.
CF_BINDINGS_WORK  := $(BUILD)/cffirmware
CF_BINDINGS_DIR   := $(CF_BINDINGS_WORK)/python
CF_BINDINGS_STAMP := $(CF_BINDINGS_WORK)/.built
CF_BINDINGS_SRCS  := $(wildcard $(addprefix $(CF_FIRMWARE_DIR)/,bindings/*.i bindings/*.py \
                       src/modules/src/*.c src/modules/src/*/*.c src/modules/interface/*.h \
                       src/modules/interface/*/*.h src/utils/src/*.c src/utils/interface/*.h))
CF_BINDINGS_FROM  := $(if $(wildcard $(CF_BINDINGS_STAMP)),$(file < $(CF_BINDINGS_STAMP)))
CF_PTH_STAMP      := $(VENV)/.cffirmware-pth

cf-bindings-other-tree:

$(CF_BINDINGS_STAMP): $(CF_FIRMWARE_STAMP) $(CF_BINDINGS_SRCS) firmware/crazyflie_firmware.mk \
                      $(if $(filter $(CF_FIRMWARE_DIR),$(CF_BINDINGS_FROM)),,cf-bindings-other-tree) \
                      | $(CF_FIRMWARE_CHECK) $(APT_STAMP) $(VENV_STAMP)
	@echo "cffirmware: building Bitcraze's Python bindings from $(CF_FIRMWARE_DIR)" \
	  "(git describe: $$(git -C '$(CF_FIRMWARE_DIR)' describe --tags --always --dirty 2>/dev/null || echo none); pinned: $(CF_FIRMWARE_REF))"
	@set -e; rm -rf '$(CF_BINDINGS_WORK)'; mkdir -p '$(CF_BINDINGS_WORK)/tree/build' '$(CF_BINDINGS_DIR)'; \
	for entry in '$(CF_FIRMWARE_DIR)'/*; do \
	  [ "$$(basename "$$entry")" = build ] || ln -s "$$entry" '$(CF_BINDINGS_WORK)/tree/'; done
	@{ env -u MAKEFLAGS -u MFLAGS make -C '$(CF_BINDINGS_WORK)/tree' cf2_defconfig && \
	   env -u MAKEFLAGS -u MFLAGS make -C '$(CF_BINDINGS_WORK)/tree' bindings_python PYTHON='$(abspath $(PY))'; } \
	  >'$(CF_BINDINGS_WORK)/build.log' 2>&1 || { cat '$(CF_BINDINGS_WORK)/build.log' >&2; \
	  echo "cffirmware: make bindings_python failed (log: $(CF_BINDINGS_WORK)/build.log)" >&2; exit 1; }
	@cp '$(CF_BINDINGS_WORK)'/tree/build/cffirmware.py '$(CF_BINDINGS_WORK)'/tree/build/_cffirmware*.so '$(CF_BINDINGS_DIR)/'
	@echo '$(CF_FIRMWARE_DIR)' > $@

# Rewritten when the venv is re-created too (this stamp lives in it).
$(CF_PTH_STAMP): $(CF_BINDINGS_STAMP) $(VENV_STAMP)
	@site=$$($(PY) -c 'import sysconfig; print(sysconfig.get_path("purelib"))') && \
	  echo '$(abspath $(CF_BINDINGS_DIR))' > "$$site/cffirmware.pth"
	@$(PY) -c 'import cffirmware' || { echo "cffirmware: the venv cannot import the built module" >&2; exit 1; }
	@touch $@

cffirmware: $(CF_PTH_STAMP)

FW_TEST_TARGETS += cffirmware

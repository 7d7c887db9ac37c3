# SPDX-License-Identifier: GPL-3.0-or-later
# `make fuzz-long`: every firmware decoder's libFuzzer build (the FW_FUZZ_TARGETS binaries of
# `make fuzz`, -fsanitize=fuzzer,address,undefined: common.mk FUZZ_CFLAGS) run for
# FUZZ_LONG_RUNS executions (10^6 by default) from its seeds, one after the other, at low CPU
# priority. Not part of `make test` (whose fuzz runs are 20000 executions each): it takes minutes.
#
#   link   build/fw/link/fuzz_link    link frames: reassembler, decoders (firmware/link/fuzz)
#   crtp   build/fw/sitl/fuzz_crtp    cf-sitl's CRTP dispatcher, log/param (firmware/sitl/fuzz)
#   tdoa3  build/fw/uwb/fuzz_tdoa3    TDoA3 decode + engine + EKF (firmware/sitl/uwb/fuzz)
#   p2p    build/fw/core/fuzz/fuzz_p2p     P2P packet decoder (firmware/core/fuzz)
#   table  build/fw/core/fuzz/fuzz_table   formation table decoder (firmware/core/fuzz)
#
# Each run starts from a fresh corpus directory plus the seeds (-seed=1: the same run every time).
# UBSan is built recoverable, so UBSAN_OPTIONS=halt_on_error=1 makes its reports findings too.
# Per target it prints the executions (libFuzzer's final stats) and the findings (the artifacts
# in build/fw/fuzz-long/<name>/findings/, plus any sanitizer report in its log); it fails when a
# target found anything, after running all of them. FUZZ_LONG=<names> runs only those.
FUZZ_LONG_RUNS    ?= 1000000
FUZZ_LONG_TIMEOUT ?= 10
FUZZ_LONG         ?= link crtp tdoa3 p2p table
FUZZ_LONG_OUT      = $(FW_BUILD)/fuzz-long
# <name>=<binary>=<seed directory>; the *_OUT variables are defined by the parts' makefiles, which
# are included after this one (this is expanded when the recipe runs).
FUZZ_LONG_SPECS    = link=$(FW_LINK_OUT)/fuzz_link=$(FW_LINK_SEEDS) \
                     crtp=$(SITL_OUT)/fuzz_crtp=$(FW_LINK_SEEDS) \
                     tdoa3=$(UWB_OUT)/fuzz_tdoa3=$(UWB_OUT)/fuzz-seeds \
                     p2p=$(FC_CORE_OUT)/fuzz/fuzz_p2p=$(FC_CORE_OUT)/fuzz/seeds/p2p \
                     table=$(FC_CORE_OUT)/fuzz/fuzz_table=$(FC_CORE_OUT)/fuzz/seeds/table

.PHONY: fuzz-long

fuzz-long: fuzz
	@status=0; for spec in $(FUZZ_LONG_SPECS); do \
	  name=$${spec%%=*}; rest=$${spec#*=}; bin=$${rest%%=*}; seeds=$${rest#*=}; \
	  case " $(FUZZ_LONG) " in *" $$name "*) ;; *) continue;; esac; \
	  work=$(FUZZ_LONG_OUT)/$$name; rm -rf "$$work"; mkdir -p "$$work/corpus" "$$work/findings"; \
	  start=$$(date +%s); \
	  UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 nice -n 10 "$$bin" -runs=$(FUZZ_LONG_RUNS) \
	    -seed=1 -timeout=$(FUZZ_LONG_TIMEOUT) -print_final_stats=1 -artifact_prefix="$$work/findings/" \
	    "$$work/corpus" "$$seeds" > "$$work/fuzz.log" 2>&1; rc=$$?; \
	  runs=$$(sed -n 's/^stat::number_of_executed_units: *//p' "$$work/fuzz.log" | tail -n 1); \
	  found=$$(find "$$work/findings" -type f | wc -l); \
	  reports=$$(grep -c -E 'runtime error:|ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)' "$$work/fuzz.log"); \
	  echo "fuzz-long $$name: $${runs:-?} executions in $$(( $$(date +%s) - start )) s," \
	       "$$found finding(s), $$reports sanitizer report(s), exit $$rc; log $$work/fuzz.log"; \
	  if [ $$rc -ne 0 ] || [ $$found -ne 0 ] || [ $$reports -ne 0 ]; then status=1; \
	    find "$$work/findings" -type f -exec echo "  finding: {}" \; ; \
	    grep -m 5 -E 'runtime error:|SUMMARY:' "$$work/fuzz.log" | sed 's/^/  /'; fi; \
	done; exit $$status

# SPDX-License-Identifier: GPL-3.0-or-later
"""The pytest plugin as a user meets it, in pytester sub-sessions: a test needing what the chosen DUT
lacks is skipped with the reason shown, a bad --dut is a usage error, budget tables are printed,
provenance lands in JUnit."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
NEEDS = """
import pytest

@pytest.mark.sitl
def test_needs_sitl():
    pass

@pytest.mark.hardware
def test_needs_hardware():
    pass

@pytest.mark.replay
def test_replay_always_runs():
    pass

def test_live_scenario(hil_bench):
    hil_bench.run("afc_converge", None)
"""


def _session(pytester: pytest.Pytester, source: str, *args: str) -> pytest.RunResult:
    pytester.makeconftest('pytest_plugins = ["hil.pytest_plugin"]')
    pytester.makepyfile(test_needs=source)
    return pytester.runpytest_subprocess("-p", "no:cacheprovider", "-rs", *args)


def test_a_recording_dut_skips_what_needs_firmware_and_says_why(pytester: pytest.Pytester) -> None:
    result = _session(pytester, NEEDS, "--dut", "replay:x.mcap")
    result.assert_outcomes(passed=1, skipped=3)
    result.stdout.fnmatch_lines([
        "SKIPPED*--dut replay:x.mcap lacks 'sitl': this test needs a cf-sitl process*",
        "SKIPPED*--dut replay:x.mcap lacks 'hardware': this test needs a real Crazyflie*",
        "SKIPPED*--dut replay:x.mcap runs no firmware: a live scenario needs sitl or a cflib URI*",
    ])


def test_a_radio_dut_skips_sitl_only_tests(pytester: pytest.Pytester) -> None:
    source = NEEDS.split("def test_live_scenario", maxsplit=1)[0]
    result = _session(pytester, source, "--dut", "radio://0/80/2M/E7E7E7E726")
    result.assert_outcomes(passed=2, skipped=1)
    result.stdout.fnmatch_lines(["SKIPPED*lacks 'sitl'*"])


def test_an_unknown_dut_is_a_usage_error_listing_the_kinds(pytester: pytest.Pytester) -> None:
    result = _session(pytester, NEEDS, "--dut", "tcp://1.2.3.4")
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    result.stderr.fnmatch_lines(["*'tcp://1.2.3.4' is not a kind of DUT; the kinds are:",
                                 "  sitl: cf-sitl*", "  udp://<host>:<port>: *", "  radio://*", "  usb://*",
                                 "  serial://*", "  replay:<file.mcap>: *", "  none: *"])


def test_an_unknown_scenario_is_a_usage_error_listing_the_scenarios(pytester: pytest.Pytester) -> None:
    result = _session(pytester, NEEDS, "--scenario", "nosuch")
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    result.stderr.fnmatch_lines(["*--scenario nosuch: no budget judges a scenario of that name; the scenarios"
                                 " (make hil TEST=<name>) are: afc_converge anchor_outage clock_extremes "
                                 "late_anchor lps_static neighbour_silent p2p_burst_loss ral_drift "
                                 "rates_p2p_vs_hybrid"])


def test_the_scenario_tests_run_each_judged_variant_with_a_readable_id(pytester: pytest.Pytester) -> None:
    pytester.makeconftest('pytest_plugins = ["hil.pytest_plugin"]')
    pytester.copy_example(str(REPO / "tests" / "scenarios" / "test_scenarios.py"))
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider", "--collect-only", "-q")
    ids = [line.split("::")[1] for line in result.outlines if "::" in line]
    assert "test_live[ral_drift/with_ral]" in ids and "test_recorded[afc_converge]" in ids
    assert "test_live[rates_p2p_vs_hybrid/n1_p2p]" not in ids  # no budget judges it
    assert not [i for i in ids if "profile" in i]
    chosen = pytester.runpytest_subprocess("-p", "no:cacheprovider", "--collect-only", "-q",
                                           "--scenario", "ral_drift")
    assert [line.split("::")[1] for line in chosen.outlines if "::" in line] == [
        "test_live[ral_drift/with_ral]", "test_live[ral_drift/without_ral]",
        "test_live[ral_drift/hw_with_ral]",
        "test_recorded[ral_drift/with_ral]", "test_recorded[ral_drift/without_ral]",
        "test_recorded[ral_drift/hw_with_ral]"]


def test_replayed_budgets_are_tabled_and_provenance_goes_to_junit(pytester: pytest.Pytester) -> None:
    recording = REPO / "recordings" / "afc_converge.mcap"
    source = """
import pytest

@pytest.mark.replay
def test_recorded(hil_bench):
    hil_bench.check_recording("afc_converge")
"""
    junit = pytester.path / "junit.xml"
    result = _session(pytester, source, "--dut", f"replay:{recording}", f"--junitxml={junit}")
    result.assert_outcomes(passed=1)
    result.stdout.fnmatch_lines(["*= budgets =*", "replay:afc_converge.mcap",
                                 "*afc_converge.rmse_after_convergence*PASS*"])
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite is not None
    properties = {p.get("name"): p.get("value") for p in suite.iter("property")}
    assert properties["dut"] == f"replay:{recording}"
    assert properties["seed"] == "scenario"
    assert properties["bench_version"]
    assert properties["git_revision"]

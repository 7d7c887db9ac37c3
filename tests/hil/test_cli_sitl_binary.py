# SPDX-License-Identifier: GPL-3.0-or-later
"""``--sitl-binary PATH``: a user points the bench at their own cf-sitl build, in ``hil run`` and in
the pytest plugin. What is not an executable file, or does not answer like cf-sitl (its readiness
line), is refused with a clear error before or instead of a run."""

from __future__ import annotations

import shlex
from pathlib import Path

import pytest

from hil import cli
from hil.dut.sitl import build_id, build_sitl
from hil.recording import Recording
from hil.runner import RunOptions, run_scenario

RUN = ["run", "rates_p2p_vs_hybrid", "--variant", "n1_hybrid", "--no-report"]


def _script(path: Path, body: str) -> Path:
    path.write_text(f"#!/bin/sh\n{body}\n", encoding="utf-8")
    path.chmod(0o755)
    return path


def test_a_missing_or_not_executable_binary_is_refused_before_anything_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    records = tmp_path / "records"
    missing = tmp_path / "nope"
    assert cli.main([*RUN, "--record-dir", str(records), "--sitl-binary", str(missing)]) == 2
    assert capsys.readouterr().err == f"hil run: --sitl-binary {missing}: no such file (a cf-sitl build, " \
                                      "e.g. build/fw/sitl/cf-sitl)\n"
    plain = tmp_path / "cf-sitl"
    plain.write_bytes(build_sitl().read_bytes())  # a copy without the executable bit
    assert cli.main([*RUN, "--record-dir", str(records), "--sitl-binary", str(plain)]) == 2
    assert capsys.readouterr().err == f"hil run: --sitl-binary {plain}: not executable\n"
    assert cli.main([*RUN, "--dut", "none", "--sitl-binary", str(plain)]) == 2
    needs = "--sitl-binary is the cf-sitl the bench starts: it needs --dut sitl, not 'none'"
    assert needs in capsys.readouterr().err
    assert not records.exists()


def test_a_binary_that_does_not_answer_like_cf_sitl_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    impostor = _script(tmp_path / "impostor", "echo 'hello from somewhere else'")
    assert cli.main([*RUN, "--record-dir", str(tmp_path / "records"), "--sitl-binary", str(impostor)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"hil run: --sitl-binary {impostor} does not answer like cf-sitl: printed "
                          "'hello from somewhere else' instead of 'cf-sitl ready udp://127.0.0.1:<port> "
                          "radio-id 0x<id>'"), err


@pytest.mark.sitl
def test_hil_run_runs_the_users_cf_sitl(tmp_path: Path) -> None:
    marker = tmp_path / "started"
    mine = _script(tmp_path / "my-cf-sitl",
                   f"touch {shlex.quote(str(marker))}\nexec {shlex.quote(str(build_sitl()))} \"$@\"")
    options = RunOptions(record_dir=tmp_path / "rec", report=False, duration_s=1.0, sitl_binary=mine)
    result = run_scenario("rates_p2p_vs_hybrid", "n1_hybrid", options)
    assert result.failure is None and marker.exists()
    assert Recording.open(result.path).provenance["firmware"] == build_id(mine) != build_id(build_sitl())


# ``--sitl-binary=PATH`` in one word: pytest takes a separate path argument for a test path when it
# looks for the conftest.py that defines the option.
PLUGIN_TEST = """
def test_bench_has_the_binary(hil_bench, pytestconfig):
    assert str(hil_bench.sitl_binary) == pytestconfig.getoption("--sitl-binary")
"""


def test_the_pytest_plugin_takes_sitl_binary_and_refuses_a_bad_one(pytester: pytest.Pytester,
                                                                    tmp_path: Path) -> None:
    pytester.makeconftest('pytest_plugins = ["hil.pytest_plugin"]')
    pytester.makepyfile(test_bin=PLUGIN_TEST)
    mine = _script(tmp_path / "my-cf-sitl", "exit 1").resolve()
    good = pytester.runpytest_subprocess("-p", "no:cacheprovider", f"--sitl-binary={mine}")
    good.assert_outcomes(passed=1)
    bad = pytester.runpytest_subprocess("-p", "no:cacheprovider", f"--sitl-binary={tmp_path / 'nope'}")
    assert bad.ret == pytest.ExitCode.USAGE_ERROR
    bad.stderr.fnmatch_lines([f"*--sitl-binary {tmp_path / 'nope'}: no such file*"])
    other = pytester.runpytest_subprocess("-p", "no:cacheprovider", "--dut", "none", f"--sitl-binary={mine}")
    assert other.ret == pytest.ExitCode.USAGE_ERROR
    other.stderr.fnmatch_lines(["*--sitl-binary is the cf-sitl the bench starts: it needs --dut sitl*"])


def test_hil_record_and_hil_profile_take_sitl_binary_and_refuse_a_bad_one_before_anything_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = tmp_path / "nope"
    out, work = tmp_path / "out", tmp_path / "work"
    assert cli.main(["record", "lps_static", "--out", str(out), "--work", str(work),
                     "--sitl-binary", str(missing)]) == 2
    assert capsys.readouterr().err.startswith(f"hil record: --sitl-binary {missing}: no such file")
    assert not out.exists() and not work.exists()
    assert cli.main(["profile", "--out", str(out), "--sitl-binary", str(missing)]) == 2
    assert capsys.readouterr().err.startswith(f"hil profile: --sitl-binary {missing}: no such file")
    assert not out.exists()

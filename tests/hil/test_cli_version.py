# SPDX-License-Identifier: GPL-3.0-or-later
"""``hil --version``: the bench's version (package metadata), its cf-sitl build id (what recordings
call its firmware) and the pinned crazyflie-firmware commit, read from the data file
hil/crazyflie_firmware.commit that firmware/crazyflie_firmware.mk reads too (an installed bench
has no Makefile)."""

from __future__ import annotations

import importlib.metadata
import subprocess

import pytest

from hil import cli
from hil.dut.sitl import build_id, build_sitl

REPO_MAKE = ["make", "-s", "--no-print-directory"]


def test_hil_version_names_the_bench_its_firmware_and_the_pinned_crazyflie_firmware(
    capsys: pytest.CaptureFixture[str]
) -> None:
    binary = build_sitl()
    with pytest.raises(SystemExit) as exited:
        cli.main(["--version"])
    assert exited.value.code == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines == [
        f"hil (cf-uwb-hil) {importlib.metadata.version('cf-uwb-hil')}",
        f"firmware: {build_id(binary)} (build/fw/sitl/cf-sitl)",
        f"crazyflie-firmware: {cli.pinned_crazyflie_firmware()} (pinned)",
    ]


def test_make_and_hil_version_read_the_same_pinned_commit() -> None:
    root = build_sitl().parents[3]
    shown = subprocess.run([*REPO_MAKE, "--eval", "_pin: ; @echo $(CF_FIRMWARE_COMMIT) $(CF_FIRMWARE_REF)",
                            "_pin"], cwd=root, capture_output=True, text=True, check=True).stdout.split()
    commit = cli.pinned_crazyflie_firmware()
    assert len(commit) == 40
    assert shown == [commit, commit[:8]]

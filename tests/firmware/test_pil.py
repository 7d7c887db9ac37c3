# SPDX-License-Identifier: GPL-3.0-or-later
"""PIL: the firmware core on QEMU's netduinoplus2 (STM32F405, Cortex-M4F) under -icount.

`make pil` builds the harness (firmware/pil/), runs it under QEMU (hil.pil.run) and prints the cost
table with machine-readable "PIL <name> <value>" lines. The counts are instructions per call and
deterministic, so the tests assert them: every count and the core's flash/RAM within
fixtures/budgets/pil/pil.toml, and two runs giving identical lines. Also the budget loader's and
output parser's error reporting.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from emulator.errors import FixtureError
from hil.pil.budgets import PilBudgets, load_pil_budgets
from hil.pil.run import PilError, parse_uart, qemu_command, run_qemu

ROOT = Path(__file__).resolve().parents[2]
BUDGETS = ROOT / "fixtures" / "budgets" / "pil" / "pil.toml"
ELF = ROOT / "build" / "fw" / "pil" / "pil.elf"
CORE_MHZ = 168


def make_pil() -> str:
    done = subprocess.run(["make", "-s", "pil"], cwd=ROOT, capture_output=True, text=True, check=False,
                          timeout=600)
    if done.returncode != 0 and shutil.which("qemu-system-arm") is None:
        pytest.skip(f"qemu-system-arm is absent and `make pil` could not install it: {done.stderr[-400:]}")
    assert done.returncode == 0, f"make pil failed:\n{done.stdout}{done.stderr}"
    return done.stdout


def machine_lines(out: str) -> dict[str, int]:
    pairs = (line.split() for line in out.splitlines() if line.startswith("PIL "))
    return {fields[1]: int(fields[2]) for fields in pairs}


def icount_shift(out: str) -> int:
    match = re.search(r"-icount shift=(\d+)", out)
    assert match is not None, "the table does not state the -icount shift"
    return int(match.group(1))


@pytest.fixture(scope="module")
def runs() -> tuple[str, str]:
    return make_pil(), make_pil()


@pytest.fixture(scope="module")
def budgets() -> PilBudgets:
    return load_pil_budgets(BUDGETS)


def test_two_runs_give_identical_counts(runs: tuple[str, str]) -> None:
    first, second = (machine_lines(out) for out in runs)
    assert first == second
    assert first.keys() >= {"afc5", "afc5.ticks", "calibration.ticks", "size.core_flash"}


def test_timebase_is_one_calibrated_count_per_instruction(runs: tuple[str, str]) -> None:
    lines = machine_lines(runs[0])
    assert lines["calibration.ticks"] == CORE_MHZ << icount_shift(runs[0])  # 1000 NOPs
    for name, ticks in lines.items():
        if name.endswith(".ticks") and name != "calibration.ticks" and name != "overhead.ticks":
            insns = lines[name.removesuffix(".ticks")]
            assert abs(ticks * 1000 - insns * lines["calibration.ticks"]) <= lines["calibration.ticks"] // 2


def test_every_case_is_budgeted_and_within_budget(runs: tuple[str, str], budgets: PilBudgets) -> None:
    lines = machine_lines(runs[0])
    cases = {name for name in lines if "." not in name}
    assert cases == set(budgets.counts)
    assert {"afc5", "afc7", "afc5_ral", "ral_d2", "ral_d3", "tdoa3", "p2p_store", "p2p_law"} <= cases
    over = {name: (lines[name], b.limit) for name, b in budgets.counts.items() if not b.holds(lines[name])}
    assert not over, f"over budget (count, limit): {over}"


def test_afc_plus_ral_for_five_drones_within_budget(runs: tuple[str, str], budgets: PilBudgets) -> None:
    count = machine_lines(runs[0])["afc5_ral"]
    limit = budgets.counts["afc5_ral"]
    assert count > machine_lines(runs[0])["afc5"]  # RAL really ran on top of the law
    assert limit.holds(count)
    assert limit.limit >= limit.first_measurement * (1.0 + budgets.margin)


def test_core_flash_and_ram_within_budget(runs: tuple[str, str], budgets: PilBudgets) -> None:
    lines = machine_lines(runs[0])
    assert lines["size.core_ram"] >= lines["size.fc_core_t"] > 0
    for name, limit in budgets.sizes.items():
        assert limit.holds(lines[f"size.{name}"]), f"{name}: {lines[f'size.{name}']} B > {limit.limit} B"


def test_budget_loader_names_the_field(tmp_path: Path) -> None:
    text = BUDGETS.read_text(encoding="utf-8")
    tight = tmp_path / "tight.toml"
    tight.write_text(text.replace("limit = 1000\n", "limit = 800\n", 1), encoding="utf-8")
    with pytest.raises(FixtureError, match=r"pil\[0\]\.limit: must be in \[992, "):
        load_pil_budgets(tight)
    typo = tmp_path / "typo.toml"
    typo.write_text(text.replace("first_measurement = 793", "first_measurment = 793", 1), encoding="utf-8")
    with pytest.raises(FixtureError, match=r"pil\[0\]\.first_measurment: unknown key"):
        load_pil_budgets(typo)
    with pytest.raises(FixtureError, match="file: cannot be read"):
        load_pil_budgets(tmp_path / "absent.toml")


def test_parser_rejects_incomplete_or_malformed_harness_output() -> None:
    head = ("PIL begin icount_shift=7 reps=8 ticks_per_1000_insns=21504\n"
            "PIL calibration insns=1000 ticks=21504\nPIL overhead ticks=65\n")
    case = "PIL case afc5 insns=793 insns_min=793 ticks=17053 call=law\n"
    run = parse_uart(head + case + "PIL done\n")
    assert (run.shift, run.cases[0].name, run.cases[0].insns, run.cases[0].call) == (7, "afc5", 793, "law")
    with pytest.raises(PilError, match="incomplete"):
        parse_uart(head + case)
    with pytest.raises(PilError, match="bad field 'insns=x'"):
        parse_uart(head + case.replace("insns=793", "insns=x") + "PIL done\n")
    with pytest.raises(PilError, match="missing ticks"):
        parse_uart(head + case.replace(" ticks=17053", "") + "PIL done\n")


def test_qemu_failure_is_reported_with_the_harness_error() -> None:
    script = "echo 'PIL error afc5: formation table rejected'; exit 1"
    with pytest.raises(PilError, match="status 1: PIL error afc5: formation table rejected"):
        run_qemu(["sh", "-c", script], 10.0)
    with pytest.raises(PilError, match=r"did not end within 0\.5 s"):
        run_qemu(["sh", "-c", "exec sleep 5"], 0.5)


def test_harness_refuses_a_timebase_it_was_not_built_for(runs: tuple[str, str]) -> None:
    with pytest.raises(PilError, match="PIL error calibration: 1000 instructions are not"):
        run_qemu(qemu_command("qemu-system-arm", ELF, icount_shift(runs[0]) - 1), 60.0)

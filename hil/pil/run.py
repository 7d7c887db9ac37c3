# SPDX-License-Identifier: GPL-3.0-or-later
"""Run the PIL harness under QEMU and report: cost per call, the core's flash/RAM, both vs budget
(``python -m hil.pil.run``, as firmware/pil/pil.mk runs it).

QEMU (netduinoplus2, -icount shift=N,align=off,sleep=off) ends by itself through semihosting; the
run is bounded by --timeout all the same. The harness's "PIL ..." lines on USART2 (the second
serial port, here stdout) are parsed, the table is printed, then machine-readable lines::

    PIL <case> <instructions per call>        PIL <case>.ticks <SysTick ticks per call>
    PIL calibration.ticks <1000 NOPs>          PIL overhead.ticks <empty timed call>
    PIL size.<core_flash|core_ram|fc_core_t> <bytes>

--check: exit status 1 when a count or size exceeds its budget (fixtures/budgets/pil/pil.toml),
when a case has no budget, or a budget no case.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from emulator.errors import FixtureError
from hil.pil.budgets import Limit, PilBudgets, load_pil_budgets

CORE_MHZ = 168
_HEAD_KEYS = {"begin": ("icount_shift", "reps", "ticks_per_1000_insns"), "calibration": ("insns", "ticks"),
              "overhead": ("ticks",)}


class PilError(RuntimeError):
    """The run or its output is not usable; the message says what and where."""


@dataclass(frozen=True)
class Case:
    name: str
    insns: int
    insns_min: int
    ticks: int
    call: str


@dataclass(frozen=True)
class Run:
    shift: int
    reps: int
    ticks_per_1000_insns: int
    calibration_ticks: int
    overhead_ticks: int
    cases: tuple[Case, ...]


def qemu_command(qemu: str, elf: Path, shift: int) -> list[str]:
    return [qemu, "-M", "netduinoplus2", "-icount", f"shift={shift},align=off,sleep=off",
            "-display", "none", "-monitor", "none", "-serial", "null", "-serial", "stdio",
            "-semihosting-config", "enable=on,target=native", "-kernel", str(elf)]


def run_qemu(command: Sequence[str], timeout_s: float) -> str:
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=timeout_s, check=False)
    except FileNotFoundError:
        raise PilError(f"{command[0]}: not found (Debian package qemu-system-arm)") from None
    except subprocess.TimeoutExpired:
        raise PilError(f"QEMU did not end within {timeout_s:g} s (no semihosting exit)") from None
    errors = [line for line in done.stdout.splitlines() if line.startswith("PIL error")]
    if done.returncode != 0 or errors:
        detail = "; ".join(errors) or done.stderr.strip() or "no output"
        raise PilError(f"QEMU exited with status {done.returncode}: {detail}")
    return done.stdout


def _fields(line: str, tokens: Sequence[str], keys: Sequence[str]) -> dict[str, int]:
    values: dict[str, int] = {}
    for token in tokens:
        key, sep, value = token.partition("=")
        if not sep or key not in keys or not value.isdigit():
            raise PilError(f"harness line {line!r}: bad field {token!r}")
        values[key] = int(value)
    missing = [k for k in keys if k not in values]
    if missing:
        raise PilError(f"harness line {line!r}: missing {', '.join(missing)}")
    return values


def parse_uart(text: str) -> Run:
    """The harness's USART2 lines (firmware/pil/pil_main.c documents them)."""
    head: dict[str, int] = {}
    cases: list[Case] = []
    done = False
    for line in text.splitlines():
        if not line.startswith("PIL "):
            continue
        kind, _, rest = line[4:].partition(" ")
        if kind == "case":
            name, _, tail = rest.partition(" ")
            numbers, _, call = tail.partition(" call=")
            f = _fields(line, numbers.split(), ("insns", "insns_min", "ticks"))
            cases.append(Case(name, f["insns"], f["insns_min"], f["ticks"], call))
        elif kind in _HEAD_KEYS:
            head.update({f"{kind}.{k}": v for k, v in _fields(line, rest.split(), _HEAD_KEYS[kind]).items()})
        elif kind == "done":
            done = True
    if not done or not cases or len(head) != 6:
        raise PilError("harness output incomplete (no 'PIL done', no case or no calibration)")
    return Run(head["begin.icount_shift"], head["begin.reps"], head["begin.ticks_per_1000_insns"],
               head["calibration.ticks"], head["overhead.ticks"], tuple(cases))


def _size_row(size: str, path: Path, total: bool) -> tuple[int, int, int]:
    """(text, data, bss) of an object file, or the totals of an archive, from arm-none-eabi-size."""
    command = [size, *(["-t"] if total else []), str(path)]
    try:
        out = subprocess.run(command, capture_output=True, text=True, check=True).stdout.splitlines()
    except (OSError, subprocess.CalledProcessError) as error:
        raise PilError(f"{' '.join(command)}: {error}") from None
    fields = out[-1].split() if out else []
    if len(fields) < 3 or not all(f.isdigit() for f in fields[:3]):
        raise PilError(f"{' '.join(command)}: unexpected output {out[-1:]!r}")
    return int(fields[0]), int(fields[1]), int(fields[2])


def core_sizes(size: str, core_lib: Path, core_state: Path) -> dict[str, int]:
    """Flash = text + data of libfccore.a (core + CMSIS); RAM = its data + bss plus one fc_core_t
    (the caller-allocated state: the bss of firmware/core/size/fc_state_probe.c)."""
    text_b, data_b, bss_b = _size_row(size, core_lib, total=True)
    state = _size_row(size, core_state, total=False)[2]
    return {"core_flash": text_b + data_b, "core_ram": data_b + bss_b + state, "fc_core_t": state}


def _verdict(limit: Limit | None, value: int) -> tuple[str, bool]:
    if limit is None:
        return "no budget", False
    ok = limit.holds(value)
    return f"{limit.limit:>7} {100.0 * value / limit.limit:5.1f}% {'ok' if ok else 'OVER'}", ok


def report(run: Run, sizes: dict[str, int], budgets: PilBudgets) -> tuple[list[str], bool]:
    """The table and machine lines, and whether everything is within budget."""
    ns = 1 << run.shift
    lines = [
        f"PIL: firmware core on QEMU netduinoplus2 (STM32F405, Cortex-M4F, FPv4-SP hard float), "
        f"-icount shift={run.shift}, {run.reps} timed repetitions per call",
        f"  insns: instructions per call. Under -icount shift={run.shift} every instruction advances "
        f"virtual time by {ns} ns; SysTick counts the {CORE_MHZ} MHz core clock of that time, "
        f"{run.ticks_per_1000_insns / 1000:g} ticks per instruction (calibrated: 1000 NOPs = "
        f"{run.calibration_ticks} ticks); the empty timed call ({run.overhead_ticks} ticks) is "
        f"subtracted. Exact and identical from run to run.",
        f"  us@{CORE_MHZ}: insns / {CORE_MHZ}, i.e. ASSUMING one cycle per instruction. A real "
        f"Cortex-M4 needs more: loads 2 cycles, taken branches 2-4 (pipeline refill), VDIV/VSQRT "
        f"14, double-precision math is software (libgcc), and flash runs with 5 wait states at "
        f"{CORE_MHZ} MHz (the ART accelerator hides them on cache hits): read it as a lower bound, "
        f"real cycles typically 1.2-2x.",
        "",
        f"  {'case':<10} {'call':<52} {'insns':>7} {'us@168':>7}  {'budget':>7} {'used':>6}",
    ]
    ok = True
    for case in run.cases:
        verdict, good = _verdict(budgets.counts.get(case.name), case.insns)
        ok = ok and good and case.insns == case.insns_min
        spread = "" if case.insns == case.insns_min else f" (min {case.insns_min}: reps differ)"
        lines.append(f"  {case.name:<10} {case.call:<52} {case.insns:>7} {case.insns / CORE_MHZ:>7.2f}  "
                     f"{verdict}{spread}")
    for name in sorted(set(budgets.counts) - {c.name for c in run.cases}):
        lines.append(f"  {name:<10} budgeted, but the harness has no such case")
        ok = False
    lines += ["", "  core size (arm-none-eabi-size; flash = text + data of libfccore.a, core + CMSIS; "
              "RAM = its data + bss + one fc_core_t)"]
    for name in ("core_flash", "core_ram"):
        verdict, good = _verdict(budgets.sizes.get(name), sizes[name])
        ok = ok and good
        lines.append(f"  {name:<10} {sizes[name]:>7} B  {verdict}")
    lines.append(f"  {'fc_core_t':<10} {sizes['fc_core_t']:>7} B  (one instance, caller-allocated)")
    lines.append("")
    lines += [f"PIL calibration.ticks {run.calibration_ticks}", f"PIL overhead.ticks {run.overhead_ticks}"]
    for case in run.cases:
        lines += [f"PIL {case.name} {case.insns}", f"PIL {case.name}.ticks {case.ticks}"]
    lines += [f"PIL size.{name} {value}" for name, value in sizes.items()]
    return lines, ok


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Run the PIL harness under QEMU and report vs budget.")
    parser.add_argument("--elf", type=Path, required=True)
    parser.add_argument("--shift", type=int, required=True,
                        help="-icount shift (the harness's PIL_ICOUNT_SHIFT)")
    parser.add_argument("--qemu", default="qemu-system-arm")
    parser.add_argument("--timeout", type=float, default=60.0, help="seconds before QEMU is killed")
    parser.add_argument("--budgets", type=Path, required=True)
    parser.add_argument("--core-lib", type=Path, required=True, help="libfccore.a (Cortex-M4F)")
    parser.add_argument("--core-state", type=Path, required=True, help="fc_state_probe.o")
    parser.add_argument("--size", default="arm-none-eabi-size")
    parser.add_argument("--check", action="store_true", help="exit 1 when something exceeds its budget")
    args = parser.parse_args(argv)
    try:
        budgets = load_pil_budgets(args.budgets)
        run = parse_uart(run_qemu(qemu_command(args.qemu, args.elf, args.shift), args.timeout))
        if run.shift != args.shift:
            raise PilError(f"the harness was built for -icount shift={run.shift}, QEMU ran with {args.shift}")
        lines, ok = report(run, core_sizes(args.size, args.core_lib, args.core_state), budgets)
    except (PilError, FixtureError) as error:
        print(f"pil: {error}", file=sys.stderr)
        return 1
    print("\n".join(lines))
    if args.check and not ok:
        print("pil: over budget, a case without budget or repetitions that differ (see the table)",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

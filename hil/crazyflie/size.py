# SPDX-License-Identifier: GPL-3.0-or-later
"""The Crazyflie app's size budget: each way's cf2.elf against fixtures/budgets/crazyflie/size.toml.

``python -m hil.crazyflie.size <size.toml> core=<cf2.elf> fork=<cf2.elf>`` (``make cf-app-size``)
prints one line per way and memory with the stock figures beside it, then machine-readable
``CFAPP <way>.<memory> <bytes>`` lines; exit status 1 when a figure exceeds its limit. The
memories are counted as Bitcraze's ``tools/make/size.py`` counts them from ``arm-none-eabi-size -A``:
flash = .text + .data + .ccmdata, static RAM = .data + .bss (FreeRTOS's heap and every static task
stack included), CCM = .ccmbss + .ccmdata.

Budget format (every problem is an emulator.errors.FixtureError naming the file and field)::

    [stock]                  # measured once, not rebuilt by make test
    flash = 330000           # bytes, same memories as below
    ram = 94000
    ccm = 64984
    source = "..."
    [[way]]                  # one per build way (core, fork)
    name = "core"
    flash = 350000           # limits, bytes, inclusive
    ram = 115000
    ccm = 64984
    rationale = "..."
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from emulator.errors import FixtureError
from emulator.fixture import check_keys, integer, read_toml, text

MEMORIES = ("flash", "ram", "ccm")
WAYS = ("core", "fork")
_SECTIONS = {
    "flash": (".text", ".data", ".ccmdata"),
    "ram": (".data", ".bss"),
    "ccm": (".ccmbss", ".ccmdata"),
}
_MAX = 1 << 24


@dataclass(frozen=True)
class WayLimit:
    name: str
    limits: Mapping[str, int]
    rationale: str


@dataclass(frozen=True)
class SizeBudget:
    stock: Mapping[str, int]
    stock_source: str
    ways: Mapping[str, WayLimit]


def _memories(table: Mapping[str, object], path: str, at: str) -> dict[str, int]:
    return {m: integer(table[m], path, f"{at}.{m}", 0, _MAX) for m in MEMORIES}


def load_size_budget(path: str | Path) -> SizeBudget:
    """Load and validate the budget file: a [stock] table and one [[way]] per build way."""
    where, doc = read_toml(path)
    check_keys(doc, where, "", required=("stock", "way"), optional=("stack",))
    stock = doc["stock"]
    if not isinstance(stock, dict):
        raise FixtureError(where, "stock", "must be a table")
    check_keys(stock, where, "stock", required=(*MEMORIES, "source"))
    stock_figures = _memories(stock, where, "stock")
    tables = doc["way"]
    if not isinstance(tables, list):
        raise FixtureError(where, "way", "must be [[way]] tables")
    ways: dict[str, WayLimit] = {}
    for i, table in enumerate(tables):
        at = f"way[{i}]"
        if not isinstance(table, dict):
            raise FixtureError(where, at, "must be a table")
        check_keys(table, where, at, required=("name", *MEMORIES, "rationale"))
        name = text(table["name"], where, f"{at}.name")
        if name not in WAYS or name in ways:
            raise FixtureError(where, f"{at}.name", f"{name!r} is not one of {WAYS} or is repeated")
        rationale = text(table["rationale"], where, f"{at}.rationale")
        ways[name] = WayLimit(name, _memories(table, where, at), rationale)
    if set(ways) != set(WAYS):
        raise FixtureError(where, "way", f"needs exactly one [[way]] for each of {WAYS}")
    return SizeBudget(stock_figures, text(stock["source"], where, "stock.source"), ways)


def parse_size_a(output: str) -> dict[str, int]:
    """Section sizes from ``arm-none-eabi-size -A`` output."""
    sizes: dict[str, int] = {}
    for line in output.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0].startswith(".") and parts[1].isdigit():
            sizes[parts[0]] = int(parts[1])
    return sizes


def memories(sections: Mapping[str, int]) -> dict[str, int]:
    """Flash, static RAM and CCM bytes from section sizes (a missing section counts 0)."""
    return {m: sum(sections.get(s, 0) for s in _SECTIONS[m]) for m in MEMORIES}


def run_tool(command: list[str]) -> str:
    """A binutils tool's standard output (RuntimeError with its standard error if it failed)."""
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed: {done.stderr.strip()}")
    return done.stdout


def elf_memories(elf: Path, size_tool: str = "arm-none-eabi-size") -> dict[str, int]:
    return memories(parse_size_a(run_tool([size_tool, "-A", str(elf)])))


def report(budget: SizeBudget, measured: Mapping[str, Mapping[str, int]]) -> tuple[list[str], bool]:
    """The table lines and machine lines, and whether every figure is within its limit."""
    lines = [f"cf-app size (stock: {budget.stock_source})"]
    machine: list[str] = []
    good = True
    for way, figures in measured.items():
        limits = budget.ways[way].limits
        for m in MEMORIES:
            value, limit, stock = figures[m], limits[m], budget.stock[m]
            ok = value <= limit
            good &= ok
            verdict = "ok" if ok else "OVER BUDGET"
            lines.append(f"  {way:<5} {m:<5} {value:>7} B  (stock {stock:>7} B, {value - stock:+7d} B; "
                         f"limit {limit:>7} B)  {verdict}")
            machine.append(f"CFAPP {way}.{m} {value}")
    return lines + machine, good


def _way_arg(arg: str) -> tuple[str, Path]:
    way, sep, path = arg.partition("=")
    if not sep or way not in WAYS:
        raise argparse.ArgumentTypeError(f"{arg!r} is not <way>=<cf2.elf> with a way of {WAYS}")
    return way, Path(path)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hil.crazyflie.size", description=__doc__.split("\n")[0])
    parser.add_argument("budget", type=Path)
    parser.add_argument("elfs", nargs="+", type=_way_arg, metavar="way=cf2.elf")
    parser.add_argument("--size", default="arm-none-eabi-size")
    args = parser.parse_args(argv)
    try:
        budget = load_size_budget(args.budget)
        measured = {way: elf_memories(elf, args.size) for way, elf in args.elfs}
    except (FixtureError, RuntimeError) as error:
        print(f"cf-app size: {error}", file=sys.stderr)
        return 2
    lines, good = report(budget, measured)
    print("\n".join(lines))
    return 0 if good else 1


if __name__ == "__main__":
    sys.exit(main())

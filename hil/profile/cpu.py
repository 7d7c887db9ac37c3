# SPDX-License-Identifier: GPL-3.0-or-later
"""The CPU load the measured rates imply on the Crazyflie's STM32F405: the PIL harness's
instructions per call (``make pil``, :mod:`hil.pil.run`) x the calls per second of each row / 168 MHz,
and ``cpu_load.md``."""

from __future__ import annotations

import subprocess
from collections.abc import Mapping, Sequence
from pathlib import Path

from hil.pil.run import PilError, parse_uart, qemu_command, run_qemu
from hil.profile.cells import ProfileError
from hil.profile.rates import CellRates
from hil.report.tables import markdown_table

CORE_HZ = 168e6
REPO = Path(__file__).resolve().parents[2]
PIL_ELF = REPO / "build" / "fw" / "pil" / "pil.elf"
PIL_SHIFT = 7
"""firmware/pil/pil.mk's PIL_ICOUNT_SHIFT (``make profile`` passes the make variable)."""
PIL_QEMU = "qemu-system-arm"
PIL_TIMEOUT_S = 60.0
PIL_CALLS = {
    "hybrid": (("law execution", "control_rate_hz", "afc5"), ("P2P frame", "p2p_rx_hz", "p2p_store"),
               ("TDoA3 frame", "tdoa_rx_hz", "tdoa3")),
    "p2p": (("P2P frame + law", "p2p_rx_hz", "p2p_law"), ("TDoA3 frame", "tdoa_rx_hz", "tdoa3")),
}
"""Per DUT mode, the calls the core makes: (what, rate column, PIL case). Hybrid runs the law at every
UWB event and stores P2P frames; p2p runs the law inside the P2P frame's handling (one call, the
PIL case p2p_law)."""


def pil_instructions(shift: int = PIL_SHIFT) -> dict[str, int]:
    """Instructions per call of every PIL case: builds the harness (make pil-build, a no-op when up
    to date) and runs it under QEMU -icount."""
    done = subprocess.run(["make", "-s", "pil-build"], cwd=REPO, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise ProfileError(f"make pil-build failed:\n{done.stdout}{done.stderr}")
    try:
        run = parse_uart(run_qemu(qemu_command(PIL_QEMU, PIL_ELF, shift), PIL_TIMEOUT_S))
    except PilError as error:
        raise ProfileError(f"PIL: {error}") from None
    return {case.name: int(case.insns) for case in run.cases}


def _cpu_terms(row: CellRates, insns: Mapping[str, int]) -> list[tuple[str, float, str, int]]:
    """(what, calls/s, PIL case, instructions per call) of every call kind of the row's mode."""
    calls = PIL_CALLS[row.mode]
    return [(what, float(getattr(row, column)), case, insns[case]) for what, column, case in calls]


def cpu_share(row: CellRates, insns: Mapping[str, int]) -> float:
    """Share of a 168 MHz Cortex-M4 at one instruction per cycle: sum of rate x instructions / 168e6."""
    return sum(rate * count for _, rate, _, count in _cpu_terms(row, insns)) / CORE_HZ


def _share_tables(rows: Sequence[CellRates], insns: Mapping[str, int]) -> list[str]:
    """Per (anchors, policy): a row per mode, a column per swarm size, the CPU share in each."""
    lines: list[str] = []
    for anchors, policy in sorted({(r.anchors, r.p2p_policy) for r in rows}):
        group = [r for r in rows if (r.anchors, r.p2p_policy) == (anchors, policy)]
        sizes = sorted({r.drones for r in group})
        share = {(r.mode, r.drones): cpu_share(r, insns) for r in group}
        body = [[mode] + [f"{100.0 * share[mode, n]:.2f} %" if (mode, n) in share else "-" for n in sizes]
                for mode in sorted({r.mode for r in group})]
        lines += ["", f"## {anchors} anchors, P2P policy {policy}: share of the CPU per swarm size", "",
                  *markdown_table(["mode", *(f"{n} drone{'s' * (n > 1)}" for n in sizes)], body)]
    return lines


def _terms_text(row: CellRates, insns: Mapping[str, int]) -> str:
    return "; ".join(f"{what} {rate:.0f}/s x {count} ({case})" for what, rate, case, count in
                     _cpu_terms(row, insns))


def cpu_markdown(rows: Sequence[CellRates], insns: Mapping[str, int]) -> str:
    lines = [
        "# CPU load of the firmware core on the Crazyflie's STM32F405 (issue 5 §3)",
        "",
        "share = sum over the core's call kinds of (calls/s measured by `make profile`) x (instructions "
        "per call from the PIL harness, `make pil`: QEMU netduinoplus2 under -icount) / 168e6, ASSUMING "
        "one instruction per cycle at 168 MHz. A real Cortex-M4 needs more (loads 2 cycles, taken branches "
        "2-4, flash wait states; the PIL table says typically 1.2-2x): read the shares as lower bounds.",
        "",
        "Call kinds: hybrid mode runs the law at every UWB event (PIL `afc5`) and stores each P2P frame "
        "(`p2p_store`); p2p mode runs the law inside the P2P frame's handling (`p2p_law`); both decode "
        "every TDoA3 anchor frame (`tdoa3`, 7 remotes: with 4 anchors the frames carry 3, so it is an "
        "upper estimate there). `afc5` is the 5-drone law with 4 neighbours; the square4 cells' law has 3. "
        "Not included: the TDoA engine and EKF update per anchor frame and the rest of the Crazyflie "
        "firmware (stabilizer, radio, ...), and with 1 or 2 drones the law's RAL attempt for the formation "
        "neighbours that are absent (refused early: too few known neighbours).",
        "",
        "PIL instructions per call: " + ", ".join(f"{case} {count}" for case, count in sorted(insns.items())),
    ]
    lines += _share_tables(rows, insns)
    lines += ["", "## Terms per cell (calls/s x instructions per call)", ""]
    lines += markdown_table(("cell", "share", "terms"), ([r.variant, f"{100.0 * cpu_share(r, insns):.2f} %",
                                                            _terms_text(r, insns)] for r in rows))
    return "\n".join(lines) + "\n"


__all__ = ["CORE_HZ", "PIL_CALLS", "PIL_SHIFT", "cpu_markdown", "cpu_share", "pil_instructions"]

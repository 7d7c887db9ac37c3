# SPDX-License-Identifier: GPL-3.0-or-later
"""The cells of the profile sweep: the variants of ``fixtures/scenarios/profile.toml``, named
``n<drones>_<mode>_a<anchors>_<policy>``, the filters ``hil profile`` selects them by, and the
measurement's timing (a warm-up, then the measured interval)."""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from emulator.scenario import load_scenario

SCENARIO = "profile"
CELL_NAME = re.compile(r"n(?P<drones>\d+)_(?P<mode>hybrid|p2p)_a(?P<anchors>\d+)_(?P<policy>rate|thesis)")
"""Variant names of the profile scenario: n<drones>_<mode>_a<anchors>_<policy>."""
WARMUP_S = 2.0
"""Virtual seconds before the measurement: four 500 ms statsCnt windows (the first averages since
boot) and the EKF's first fixes."""
MEASURE_S = 10.0
"""Default measured virtual seconds per cell."""


class ProfileError(RuntimeError):
    """A cell or the PIL run failed; the message names it."""


@dataclass(frozen=True)
class Cell:
    """One cell of the sweep: a variant of the profile scenario."""

    variant: str
    drones: int
    mode: str
    anchors: int
    policy: str


def cells() -> list[Cell]:
    """Every cell of the profile scenario, in the file's order, from the variant names (loading each
    variant would take seconds; the worker checks the name against the loaded variant)."""
    found = []
    for variant in load_scenario(SCENARIO).variants:
        match = CELL_NAME.fullmatch(variant)
        if match is None:
            raise ProfileError(f"{SCENARIO}.toml: variant {variant!r} is not named {CELL_NAME.pattern}")
        drones, mode, anchors, policy = match["drones"], match["mode"], match["anchors"], match["policy"]
        found.append(Cell(variant, int(drones), mode, int(anchors), policy))
    return found


def check_cell(cell: Cell) -> None:
    """The variant is what its name says."""
    sc = load_scenario(SCENARIO, cell.variant)
    loaded = Cell(cell.variant, len(sc.present), sc.dut.mode, len(sc.anchors.anchors), sc.p2p.policy)
    if loaded != cell:
        raise ProfileError(f"{SCENARIO}.toml: variant {cell.variant!r} is {loaded}, not what its name says")


def select(all_cells: Iterable[Cell], drones: Sequence[int] | None = None, modes: Sequence[str] | None = None,
           anchors: Sequence[int] | None = None, policies: Sequence[str] | None = None) -> list[Cell]:
    """The cells matching every given filter (None: any value)."""
    def keep(value: object, wanted: Sequence[object] | None) -> bool:
        return wanted is None or value in wanted

    return [c for c in all_cells if keep(c.drones, drones) and keep(c.mode, modes)
            and keep(c.anchors, anchors) and keep(c.policy, policies)]


__all__ = ["CELL_NAME", "MEASURE_S", "SCENARIO", "WARMUP_S", "Cell", "ProfileError", "cells", "check_cell",
           "select"]

# SPDX-License-Identifier: GPL-3.0-or-later
"""The replay DUT, ``replay:<file.mcap>`` (and ``hil replay <file.mcap>``): nothing runs; the
recording's DUT outputs are judged again by the same budgets as a live run's."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from hil.budgets.evaluate import BudgetResult, evaluate
from hil.budgets.spec import Budget
from hil.recording import Recording


class ReplayDut:
    """A recorded run standing in for a DUT."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.recording = Recording.open(path)

    def judge(self, budgets: Iterable[Budget]) -> list[BudgetResult]:
        """The budgets that apply to the recorded scenario variant, judged on the recording."""
        return evaluate(self.recording, budgets)


__all__ = ["ReplayDut"]

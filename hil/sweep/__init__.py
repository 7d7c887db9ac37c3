# SPDX-License-Identifier: GPL-3.0-or-later
"""``hil sweep`` (``make sweep``): a scenario over N seeds, each budget's distribution over them
(median, p95, worst and the seed of the worst, replayable with ``hil run --seed``), the statistical
budgets (``over_seeds``, hil.budgets.spec) judged, the worst seeds' recordings kept.

Modules: :mod:`~hil.sweep.stats` (the distributions and the verdict over seeds),
:mod:`~hil.sweep.seeds` (one seeded run, the local process pool), :mod:`~hil.sweep.cluster` (the
seeds as Ray tasks: ``--ray ADDRESS`` or ``--ray local``), :mod:`~hil.sweep.run` (the sweep: plan,
run, keep the worst recordings, ``<run>_sweep.json``), :mod:`~hil.sweep.report` (what it prints),
:mod:`~hil.sweep.thesis` (``hil thesis-table``: the thesis's experiments beside the sweeps' medians
and p95s, the README's table).
"""

from hil.sweep.report import Replay, format_sweep
from hil.sweep.run import SweepOptions, SweepResult, run_sweep

__all__ = ["Replay", "SweepOptions", "SweepResult", "format_sweep", "run_sweep"]

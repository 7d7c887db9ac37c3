# SPDX-License-Identifier: GPL-3.0-or-later
"""``hil profile`` (``make profile``): the control-rate sweep of the thesis's §3.6.2 / Fig. 3.10 on
the SITL drone in lockstep, and the CPU load it implies on the Crazyflie's STM32F405.

Cells: the variants of ``fixtures/scenarios/profile.toml``, drones {1, 2, 4, 5} x DUT mode {hybrid,
p2p} x anchors {4, 8} x P2P TX policy {rate (100 Hz), thesis (on every radio event)}. Everything is
measured after a warm-up, from each cell's recording. Outputs in ``<out>``: ``rates.csv``,
``rates.md``, ``cpu_load.md`` and ``fig_3_10.png``.

Modules: :mod:`~hil.profile.cells` (the cells and the filters), :mod:`~hil.profile.sweep` (one run
per cell on worker processes, and :func:`run_profile`), :mod:`~hil.profile.rates` (a cell's rates
from its recording; rates.csv, rates.md), :mod:`~hil.profile.cpu` (PIL instructions per call x rates;
cpu_load.md), :mod:`~hil.profile.plot` (fig_3_10.png).
"""

from hil.profile.cells import MEASURE_S, WARMUP_S, ProfileError
from hil.profile.cpu import PIL_SHIFT
from hil.profile.rates import COLUMNS
from hil.profile.sweep import ProfileOptions, ProfileResult, run_profile

__all__ = ["COLUMNS", "MEASURE_S", "PIL_SHIFT", "WARMUP_S", "ProfileError", "ProfileOptions", "ProfileResult",
           "run_profile"]

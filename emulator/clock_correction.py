# SPDX-License-Identifier: GPL-3.0-or-later
"""The tag's clock-correction filter (docs/lps_tdoa3.md §4 step 4).

Behaves like bitcraze's ``clockCorrectionEngine.c`` on the tag: a candidate ratio (T ticks per An
tick over the last packet interval) is accepted as *reliable* only if it lies within 0.03 ppm of
the current estimate; then the estimate becomes ``0.1 * old + 0.9 * candidate`` and a leaky bucket
(max 4) fills. A rejected candidate drains the bucket; once the bucket is empty, a candidate
within +-20 ppm of 1 replaces the estimate outright, without being reliable. A fresh estimate of
0 therefore needs two intervals (three packets) before its first reliable sample.

The anchor firmware (``uwb_tdoa_anchor3.c``) runs the same gate, bucket and fallback but filters
the other way round, ``0.9 * old + 0.1 * candidate``: construct with the ``ANCHOR_*`` weights.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from emulator.constants import MASK32

ACCEPTED_NOISE: Final = 0.03e-6
"""``CLOCK_CORRECTION_ACCEPTED_NOISE``: the gate, 0.03 ppm."""
FILTER: Final = 0.1
"""``CLOCK_CORRECTION_FILTER``: weight of the *old* estimate in the tag's low-pass filter."""
TAG_WEIGHTS = (FILTER, 1.0 - FILTER)
"""(old, new) weights as the tag computes them: ``old * 0.1 + new * (1.0 - 0.1)``."""
ANCHOR_WEIGHTS = (1.0 - FILTER, FILTER)
"""(old, new) weights as the anchor computes them: ``old * (1.0 - 0.1) + new * 0.1``."""
BUCKET_MAX: Final = 4
MAX_CLOCK_DEVIATION_SPEC: Final = 10e-6
SPEC_MIN: Final = 1.0 - MAX_CLOCK_DEVIATION_SPEC * 2
SPEC_MAX: Final = 1.0 + MAX_CLOCK_DEVIATION_SPEC * 2


def candidate_ratio(new_ref: int, old_ref: int, new_x: int, old_x: int, mask: int = MASK32) -> float:
    """Ticks of the reference clock per tick of clock x between two events; -1 if x did not move.

    Both differences are truncated with ``mask`` (32 bits in the TDoA engine), which makes the
    ratio immune to counter wraps as long as the interval is shorter than one wrap.
    """
    ticks_x = (new_x - old_x) & mask
    if ticks_x == 0:
        return -1.0
    return ((new_ref - old_ref) & mask) / ticks_x


@dataclass
class ClockCorrection:
    """One clock-correction state (the tag's per anchor by default); ``value`` 0 means none yet."""

    value: float = 0.0
    bucket: int = 0
    weights: tuple[float, float] = TAG_WEIGHTS
    """(old, new) low-pass weights, :data:`TAG_WEIGHTS` or :data:`ANCHOR_WEIGHTS`."""

    def update(self, candidate: float) -> bool:
        """Feed one candidate; True if the sample is reliable (accepted by the 0.03 ppm gate)."""
        difference = candidate - self.value
        if -ACCEPTED_NOISE < difference < ACCEPTED_NOISE:
            old_weight, new_weight = self.weights
            self.value = self.value * old_weight + candidate * new_weight
            if self.bucket < BUCKET_MAX:
                self.bucket += 1
            return True
        if self.bucket > 0:
            self.bucket -= 1
        elif SPEC_MIN < candidate < SPEC_MAX:
            self.value = candidate
        return False

# SPDX-License-Identifier: GPL-3.0-or-later
"""DW1000 clocks: a 40-bit counter at 63.8976 GHz with its own offset, drift and drift random walk.

True time is float seconds of virtual time. A clock maps it to *unwrapped* float ticks
``offset + F*t + F*1e-6*integral_0^t(drift_ppm)`` and to the 40-bit hardware stamp (rounded to
integer ticks, AND ``MASK40``, wrapping every 17.2 s); on-air stamps are the low 32 bits (67.2 ms).
``offset`` is the counter at t = 0; a clock is defined from ``start_s`` (<= 0: devices such as the
anchors run before the drones do).

The drift is either constant or a slow random walk: knots every ``walk_step_s`` seconds from
``start_s``, each knot
the previous one plus a Gaussian step of ``walk_ppm_per_sqrt_s * sqrt(walk_step_s)``, reflected into
``[-max_drift_ppm, +max_drift_ppm]``, linearly interpolated in between. Knots are drawn in fixed
blocks from the clock's own Generator, so the walk is the same whatever times are asked for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np

from emulator.constants import DW_TICK_HZ, MASK32, MASK40

_KNOT_BLOCK: Final = 256
"""Random-walk knots drawn per refill; fixed so the walk does not depend on the query pattern."""
_NEWTON_STEPS: Final = 2


@dataclass(frozen=True)
class ClockParams:
    """How device clocks are drawn (a scenario's ``[clocks]`` table)."""

    max_drift_ppm: float = 10.0
    """Initial drift is uniform in [-max, +max] ppm; the random walk is reflected into the same range."""
    walk_ppm_per_sqrt_s: float = 0.0
    """Random-walk intensity of the drift, ppm per sqrt(second); 0 keeps the drift constant."""
    walk_step_s: float = 1.0
    """Spacing of the random-walk knots, seconds."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_drift_ppm) and self.max_drift_ppm >= 0.0):
            raise ValueError(f"max_drift_ppm: must be a finite number >= 0, got {self.max_drift_ppm}")
        if not (math.isfinite(self.walk_ppm_per_sqrt_s) and self.walk_ppm_per_sqrt_s >= 0.0):
            raise ValueError(
                f"walk_ppm_per_sqrt_s: must be a finite number >= 0, got {self.walk_ppm_per_sqrt_s}"
            )
        if not (math.isfinite(self.walk_step_s) and self.walk_step_s > 0.0):
            raise ValueError(f"walk_step_s: must be a finite number > 0, got {self.walk_step_s}")


@dataclass(frozen=True)
class ClockState:
    """A clock's truth at one instant: what the recorder and the oracle need."""

    offset_ticks: float
    drift_ppm: float


def round_half_even(value: float) -> int:
    """``round(value)`` of a finite float (ties to even) in plain float operations, which the compiled
    modules run natively (``round`` is a generic call there). ``value - floor(value)`` is exact."""
    whole = math.floor(value)
    rest = value - whole
    if rest > 0.5 or (rest == 0.5 and whole & 1):
        whole += 1
    return whole


class Dw1000Clock:
    """One device's DW1000 clock. Construct with :meth:`draw` or with explicit values."""

    def __init__(
        self,
        offset_ticks: float,
        drift_ppm: float,
        *,
        walk_ppm_per_sqrt_s: float = 0.0,
        max_drift_ppm: float = 10.0,
        walk_step_s: float = 1.0,
        start_s: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> None:
        if not (math.isfinite(offset_ticks) and 0.0 <= offset_ticks < float(MASK40 + 1)):
            raise ValueError(f"offset_ticks: must be in [0, 2^40), got {offset_ticks}")
        if not (math.isfinite(drift_ppm) and abs(drift_ppm) <= max_drift_ppm):
            raise ValueError(f"drift_ppm: must be within +-{max_drift_ppm} ppm, got {drift_ppm}")
        ClockParams(max_drift_ppm, walk_ppm_per_sqrt_s, walk_step_s)
        if walk_ppm_per_sqrt_s > 0.0 and max_drift_ppm <= 0.0:
            raise ValueError("walk_ppm_per_sqrt_s: a random walk needs max_drift_ppm > 0 to reflect into")
        if not (math.isfinite(start_s) and start_s <= 0.0):
            raise ValueError(f"start_s: must be a finite time <= 0, got {start_s}")
        if walk_ppm_per_sqrt_s > 0.0 and rng is None:
            raise ValueError("rng: a random walk needs a seeded numpy Generator")
        self.offset_ticks = float(offset_ticks)
        self.initial_drift_ppm = float(drift_ppm)
        self.max_drift_ppm = float(max_drift_ppm)
        self._rate = DW_TICK_HZ * (1.0 + drift_ppm * 1e-6)
        self._walking = walk_ppm_per_sqrt_s > 0.0
        self._step_s = float(walk_step_s)
        self._step_ppm = walk_ppm_per_sqrt_s * math.sqrt(walk_step_s)
        self._rng = rng
        self.start_s = float(start_s)
        self._knots: list[float] = [float(drift_ppm)]
        self._integral: list[float] = [0.0]
        """ppm*s integral of the drift from start_s to each knot."""
        self._integral_at_zero = self._integral_to(0.0) if self._walking else 0.0
        # The span of time ticks() evaluates directly (ticks quadratic in it): for a constant drift
        # all of it, for a random walk the segment between two knots, entered on first use.
        self._seg_lo, self._seg_hi = (math.inf, -math.inf) if self._walking else (self.start_s, math.inf)
        self._seg_base = self.offset_ticks + self._rate * self.start_s
        self._seg_rate, self._seg_curv = self._rate, 0.0

    @classmethod
    def draw(cls, rng: np.random.Generator, params: ClockParams, start_s: float = 0.0,
             drift_ppm: float | None = None) -> Dw1000Clock:
        """A clock with offset uniform in [0, 2^40) and drift uniform in +-max_drift_ppm, or
        ``drift_ppm`` when given (drawn all the same, so the random walk's draws do not change)."""
        offset = float(rng.integers(0, MASK40 + 1))
        drift = float(rng.uniform(-params.max_drift_ppm, params.max_drift_ppm))
        if drift_ppm is not None:
            drift = drift_ppm
        return cls(
            offset,
            drift,
            walk_ppm_per_sqrt_s=params.walk_ppm_per_sqrt_s,
            max_drift_ppm=params.max_drift_ppm,
            walk_step_s=params.walk_step_s,
            start_s=start_s,
            rng=rng,
        )

    # -- drift ---------------------------------------------------------------------------------
    def _extend(self, k: int) -> None:
        """Make knots 0..k+1 exist."""
        assert self._rng is not None
        limit = self.max_drift_ppm
        while len(self._knots) < k + 2:
            steps = self._rng.standard_normal(_KNOT_BLOCK) * self._step_ppm
            for step in steps.tolist():
                previous = self._knots[-1]
                value = previous + step
                # Reflect into [-limit, +limit] (a step larger than the range folds back and forth).
                while value > limit or value < -limit:
                    value = 2 * limit - value if value > limit else -2 * limit - value
                self._integral.append(self._integral[-1] + 0.5 * (previous + value) * self._step_s)
                self._knots.append(value)

    def drift_at(self, t_s: float) -> float:
        """The drift in ppm at true time ``t_s``."""
        if not self._walking:
            return self.initial_drift_ppm
        k, frac = self._locate(t_s)
        a, b = self._knots[k], self._knots[k + 1]
        return a + (b - a) * frac

    def _locate(self, t_s: float) -> tuple[int, float]:
        if not (t_s >= self.start_s and math.isfinite(t_s)):
            raise ValueError(f"t_s: must be a finite time >= the clock's start {self.start_s}, got {t_s}")
        position = (t_s - self.start_s) / self._step_s
        k = int(position)
        self._extend(k)
        return k, position - k

    def _integral_to(self, t_s: float) -> float:
        k, frac = self._locate(t_s)
        a, b = self._knots[k], self._knots[k + 1]
        tau = frac * self._step_s
        return self._integral[k] + a * tau + (b - a) * tau * frac * 0.5

    # -- time to ticks -------------------------------------------------------------------------
    def ticks(self, t_s: float) -> float:
        """Unwrapped float ticks at true time ``t_s`` (offset included, no 40-bit wrap)."""
        lo = self._seg_lo
        if lo <= t_s < self._seg_hi:
            tau = t_s - lo
            return self._seg_base + (self._seg_rate + self._seg_curv * tau) * tau
        return self._enter_segment(t_s)

    def _enter_segment(self, t_s: float) -> float:
        """Cache the random-walk segment holding ``t_s`` (ticks are quadratic in it) and evaluate."""
        k, _ = self._locate(t_s)
        a, b = self._knots[k], self._knots[k + 1]
        lo = self.start_s + k * self._step_s
        self._seg_lo, self._seg_hi = lo, lo + self._step_s
        integral = self._integral[k] - self._integral_at_zero
        self._seg_base = self.offset_ticks + DW_TICK_HZ * (lo + 1e-6 * integral)
        self._seg_rate = DW_TICK_HZ * (1.0 + 1e-6 * a)
        self._seg_curv = DW_TICK_HZ * 1e-6 * (b - a) / (2.0 * self._step_s)
        return self.ticks(t_s)

    def stamp40(self, t_s: float) -> int:
        """The 40-bit hardware stamp at ``t_s``: rounded to integer ticks, AND MASK40."""
        return round_half_even(self.ticks(t_s)) & MASK40

    def stamp32(self, t_s: float) -> int:
        """The on-air (low 32-bit) stamp at ``t_s``."""
        return round_half_even(self.ticks(t_s)) & MASK32

    def time_of(self, ticks: float) -> float:
        """True time at which the unwrapped counter reads ``ticks`` (inverse of :meth:`ticks`)."""
        rate = self._seg_rate
        t = (ticks - self._seg_base) / rate + self._seg_lo
        if self._walking:
            if not self._seg_lo <= t < self._seg_hi:
                self._enter_segment(max(t, self.start_s))
            # Newton on the quadratic of the segment; two steps are exact to float precision.
            lo, base, curv = self._seg_lo, self._seg_base, self._seg_curv
            rate = self._seg_rate
            for _ in range(_NEWTON_STEPS):
                tau = t - lo
                t -= (base + (rate + curv * tau) * tau - ticks) / (rate + 2.0 * curv * tau)
        return t

    def state(self, t_s: float) -> ClockState:
        """Offset and current drift, for the truth record."""
        return ClockState(self.offset_ticks, self.drift_at(t_s))

    def knots(self) -> list[float]:
        """Drift values in ppm at the random-walk knots drawn so far (knot k at start_s + k*step)."""
        return list(self._knots)


__all__ = ["ClockParams", "ClockState", "Dw1000Clock", "round_half_even"]

# SPDX-License-Identifier: GPL-3.0-or-later
"""The budget metrics: one pure function per metric, on numpy arrays.

Every metric returns a :class:`Measurement`: the value, how many samples it rests on, and (when the
value is NaN) why it could not be computed. Deciding PASS/FAIL/INCONCLUSIVE is the evaluator's job.

Errors are RSE = ||z - target|| over the chosen axes (thesis eq. 2.6), always against the agent's
target A p + b (docs/afc_ral.md §2), never the nominal p. RMSE is the usual sqrt(mean(RSE^2)): the
thesis's eq. 2.7 prints the root over the mean of the unsquared norms, which has units of sqrt(m);
its tables are in metres, i.e. the usual RMSE.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from emulator.types import FloatArray

AXES: dict[str, tuple[int, ...]] = {"xy": (0, 1), "xyz": (0, 1, 2)}
"""Axis selections a position metric may use: the plane of a d = 2 formation, or all three."""


@dataclass(frozen=True)
class Measurement:
    """A metric's value, the number of samples behind it, and why it is NaN if it is."""

    value: float
    samples: int
    note: str = ""


def as_xyz(position: FloatArray) -> FloatArray:
    """A 2- or 3-vector as 3 coordinates, z NaN when absent (a d = 2 target without altitude)."""
    full = np.full(3, np.nan)
    full[: position.size] = position
    return full


def in_window(t: FloatArray, lo: float, hi: float) -> npt.NDArray[np.bool_]:
    """Mask of the times in the closed window [lo, hi]."""
    return np.asarray((t >= lo) & (t <= hi))


def _undefined(samples: int, note: str) -> Measurement:
    return Measurement(math.nan, samples, note)


def rse(positions: FloatArray, target: FloatArray, axes: str) -> FloatArray:
    """Root squared error of each row of ``positions`` (N x 3) from ``target`` (3,) over ``axes``."""
    cols = list(AXES[axes])
    diff = positions[:, cols] - target[cols]
    return np.asarray(np.sqrt(np.sum(diff * diff, axis=1)), dtype=np.float64)


def rmse(errors: FloatArray) -> Measurement:
    """Root mean square of a series of RSE values (m)."""
    if errors.size == 0:
        return _undefined(0, "no samples in the window")
    return Measurement(float(np.sqrt(np.mean(errors * errors))), int(errors.size))


def tracking_rmse(t_est: FloatArray, est: FloatArray, t_truth: FloatArray, truth: FloatArray,
                  axes: str) -> Measurement:
    """RMSE of an estimate against the truth, the truth interpolated linearly at the estimate times.

    Estimate samples outside the span of the truth are not used (no extrapolation).
    """
    if t_truth.size < 2:
        return _undefined(0, "fewer than two truth samples")
    return rmse(tracking_errors(t_est, est, t_truth, truth, axes)[1])


def tracking_errors(t_est: FloatArray, est: FloatArray, t_truth: FloatArray, truth: FloatArray,
                    axes: str) -> tuple[FloatArray, FloatArray]:
    """(t, RSE) of an estimate against the truth interpolated at the estimate times, the estimate
    samples within the span of the truth only (``t_truth`` must hold two samples or more)."""
    inside = (t_est >= t_truth[0]) & (t_est <= t_truth[-1])
    times = t_est[inside]
    ref = np.column_stack([np.interp(times, t_truth, truth[:, k]) for k in range(3)])
    return times, rse(est[inside] - ref, np.zeros(3), axes)


def convergence_time(t: FloatArray, errors: FloatArray, threshold: float,
                     hold_s: float | None = None) -> Measurement:
    """First time the RSE is below ``threshold`` and stays below it (s, in the time base of ``t``).

    ``hold_s`` None: it stays below until the last sample (the thesis's "consistently remains").
    ``hold_s`` given: it stays below for at least ``hold_s`` seconds (the window must extend that
    far). Never converging gives +inf: a definite failure, not a missing value.
    """
    if t.size == 0:
        return _undefined(0, "no samples in the window")
    below = errors < threshold
    # First and last index of every run of consecutive below-threshold samples.
    starts = np.flatnonzero(below & ~np.concatenate(([False], below[:-1])))
    ends = np.flatnonzero(below & ~np.concatenate((below[1:], [False])))
    for start, end in zip(starts, ends, strict=True):
        held = end == t.size - 1 if hold_s is None else t[end] - t[start] >= hold_s
        if held:
            return Measurement(float(t[start]), int(t.size))
    return Measurement(math.inf, int(t.size))


def settling_time(t: FloatArray, errors: FloatArray, threshold: float) -> Measurement:
    """First time from which the RMSE of the RSE over the rest of the window is at most ``threshold``
    (s, in the time base of ``t``).

    The RMS counterpart of :func:`convergence_time`: a drone whose positioning error is of the order of
    the threshold (LPS: about 0.1 m RMSE) crosses it sample after sample for ever, so "every sample
    below from then on" measures the noise, not the convergence; the thesis itself qualifies its
    converged flight by an RMSE over the rest of the run. Never settling gives +inf.
    """
    if t.size == 0:
        return _undefined(0, "no samples in the window")
    tail_sq = np.cumsum((errors * errors)[::-1])[::-1] / np.arange(t.size, 0, -1)
    within = np.flatnonzero(tail_sq <= threshold * threshold)
    if within.size == 0:
        return Measurement(math.inf, int(t.size))
    return Measurement(float(t[within[0]]), int(t.size))


def time_to_first(t: FloatArray, hit: npt.NDArray[np.bool_], start_s: float) -> Measurement:
    """Seconds from ``start_s`` to the first sample where ``hit`` holds; +inf if it never does (a
    definite failure, not a missing value)."""
    if t.size == 0:
        return _undefined(0, "no samples in the window")
    found = np.flatnonzero(hit)
    if found.size == 0:
        return Measurement(math.inf, int(t.size))
    return Measurement(float(t[found[0]]) - start_s, int(t.size))


def minimum(values: FloatArray) -> Measurement:
    """Smallest value of a series (e.g. fc.controlRate, 1/s)."""
    if values.size == 0:
        return _undefined(0, "no samples in the window")
    return Measurement(float(np.min(values)), int(values.size))


def counter_excess(executions: FloatArray, received: FloatArray) -> Measurement:
    """Largest excess of law executions over P2P packets received, both counted from the window start.

    The counters are cumulative (readings of the DUT's counters, in time order). In p2p mode the law
    runs only after a handled P2P packet, so the excess can never be positive.
    """
    if executions.size < 2:
        return _undefined(int(executions.size), "fewer than two counter readings in the window")
    d_exec = executions - executions[0]
    d_recv = received - received[0]
    if d_exec[-1] == 0 and d_recv[-1] == 0:
        return _undefined(int(executions.size), "no law executions and no P2P packets in the window")
    return Measurement(float(np.max(d_exec - d_recv)), int(executions.size))


def rate_ratio(control: FloatArray, p2p: FloatArray) -> Measurement:
    """Mean control rate over mean P2P receive rate (both 1/s, statsCnt rates read together)."""
    if control.size == 0:
        return _undefined(0, "no samples in the window")
    mean_control = float(np.mean(control))
    mean_p2p = float(np.mean(p2p))
    if mean_p2p == 0.0:
        if mean_control == 0.0:
            return _undefined(int(control.size), "control and P2P rates are both zero")
        return Measurement(math.inf, int(control.size))
    return Measurement(mean_control / mean_p2p, int(control.size))


def rate_ratio_error(control: FloatArray, p2p: FloatArray) -> Measurement:
    """Relative difference |mean control rate / mean P2P rate - 1| (p2p mode: the two are equal)."""
    ratio = rate_ratio(control, p2p)
    if math.isnan(ratio.value):
        return ratio
    return Measurement(abs(ratio.value - 1.0), ratio.samples)


def last_percentile(counts: FloatArray, percentile: FloatArray) -> Measurement:
    """The DUT's own cumulative percentile at its last reading; samples = latencies it summarises."""
    if counts.size == 0:
        return _undefined(0, "no latency statistics in the window")
    count = int(counts[-1])
    if count == 0:
        return _undefined(0, "the DUT measured no P2P-to-setpoint latency")
    return Measurement(float(percentile[-1]), count)


def max_gap_ms(stamps_us: FloatArray) -> Measurement:
    """Longest interval between consecutive DUT time stamps (µs in, ms out)."""
    if stamps_us.size < 2:
        return _undefined(int(stamps_us.size), "fewer than two DUT time stamps in the window")
    ordered = np.sort(stamps_us)
    return Measurement(float(np.max(np.diff(ordered))) / 1000.0, int(stamps_us.size))


__all__ = [
    "AXES",
    "Measurement",
    "as_xyz",
    "convergence_time",
    "counter_excess",
    "in_window",
    "last_percentile",
    "max_gap_ms",
    "minimum",
    "rate_ratio",
    "rate_ratio_error",
    "rmse",
    "rse",
    "settling_time",
    "time_to_first",
    "tracking_errors",
    "tracking_rmse",
]

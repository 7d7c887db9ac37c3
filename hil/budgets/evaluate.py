# SPDX-License-Identifier: GPL-3.0-or-later
"""Evaluate budgets on a recording: PASS, FAIL, or INCONCLUSIVE — never a false PASS or FAIL.

The same code judges a live run's recording and a replayed one: everything comes from the MCAP.
A result is INCONCLUSIVE (with the reason) when the bench fell behind at or before the end of the
budget's window (``/bench/health``), when the data a metric needs is absent, when the metric is
undefined on the data (e.g. no P2P traffic to compare with), or when it rests on fewer samples than
the budget requires. A run that did not complete never PASSes (``judged_on_completion``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from enum import StrEnum
from functools import cached_property
from pathlib import Path

import numpy as np
import numpy.typing as npt

from emulator.types import FloatArray
from hil.budgets import metrics as m
from hil.budgets.spec import Budget, Window, applicable, load_budget_dir, recorded_runs
from hil.dut.registry import KINDS
from hil.recording.reader import Completion, Recording
from hil.recording.writer import Recorder

SIGNALS: Mapping[str, str] = {
    "control_rate": "fc.controlRate",
    "p2p_rate": "fc.P2PRate",
    "rx_rate": "fc.rxRate",
    "law_count": "fc.lawRuns",
    "p2p_count": "fc.p2pRx",
    "latency_count": "fc.latCount",
    "latency_p99": "fc.latP99",
    "x": "stateEstimate.x",
    "y": "stateEstimate.y",
    "z": "stateEstimate.z",
    "sp_status": "fc.spStatus",
    "stack_free": "hil.stackFree",
}
"""DUT log variables the budgets and the report read ("group.name"), wherever the run put them (any
log block).
Names as firmware/sitl/sitl_vars.c declares them; ``fc.p2pRx`` is the count behind fc.P2PRate (P2P
frames handed to the formation core). ``hil.stackFree`` is the Crazyflie app's (firmware/crazyflie/app,
link_task.c), logged on real-time links (hil.runner.bench_log_blocks)."""


class Verdict(StrEnum):
    PASS = "PASS"
    FAIL = "FAIL"
    INCONCLUSIVE = "INCONCLUSIVE"


@dataclass(frozen=True)
class BudgetResult:
    """The judgement of one budget on one recording."""

    budget: Budget
    value: float
    verdict: Verdict
    samples: int
    clock_domain: str
    """"dut" for DUT-time metrics, else the run's bench clock ("virtual" or "host")."""
    window_s: tuple[float, float]
    """The judged part of the run (scenario seconds), after resolving defaults and convergence."""
    reason: str = ""
    """Why the verdict is INCONCLUSIVE (empty otherwise)."""


class MissingDataError(Exception):
    """The recording lacks what a metric needs: the result is INCONCLUSIVE with this reason."""


class Run:
    """Data of one recording, looked up once and shared by every budget evaluated on it."""

    def __init__(self, recording: Recording) -> None:
        self.recording = recording
        self._rse_cache: dict[str, tuple[FloatArray, FloatArray]] = {}

    @property
    def dut(self) -> str:
        """The DUT's agent id ("0xNN"), from the provenance (the contract requires it)."""
        return self.recording.provenance["dut_agent"]

    def target(self, axes: str) -> FloatArray:
        """The DUT's formation target as 3 coordinates (z NaN for a 2-D target)."""
        try:
            targets = self.recording.formation_targets()
        except ValueError as error:
            raise MissingDataError(f"no formation targets: {error}") from None
        if self.dut not in targets:
            raise MissingDataError(f"the formation metadata has no target for the DUT {self.dut}")
        target = m.as_xyz(targets[self.dut])
        if np.isnan(target[list(m.AXES[axes])]).any():
            given = targets[self.dut].tolist()
            raise MissingDataError(f"the DUT's target {given} has no z: use axes = \"xy\"")
        return target

    def truth(self) -> tuple[FloatArray, FloatArray]:
        if self.dut not in self.recording.agents():
            raise MissingDataError(f"no truth for the DUT {self.dut}")
        return self.recording.truth(self.dut)

    def rse(self, axes: str) -> tuple[FloatArray, FloatArray]:
        """(t_s, RSE) of the DUT's true position against its target."""
        if axes not in self._rse_cache:
            t, xyz = self.truth()
            self._rse_cache[axes] = (t, m.rse(xyz, self.target(axes), axes))
        return self._rse_cache[axes]

    def signals(self, *names: str) -> tuple[FloatArray, list[FloatArray]]:
        """(t_s, [values]) of log variables read together (one block holds them all); samples where
        any of them is missing are dropped."""
        wanted = [SIGNALS[n] for n in names]
        for block in self.recording.log_blocks():
            t, _, values = self.recording.log(block)
            if all(w in values for w in wanted):
                columns = [values[w] for w in wanted]
                keep = np.all([np.isfinite(c) for c in columns], axis=0)
                return t[keep], [c[keep] for c in columns]
        raise MissingDataError(f"no log block carries {', '.join(wanted)}")

    def estimate_rmse(self, lo: float, hi: float, axes: str) -> m.Measurement:
        """RMSE of the DUT's position estimate (stateEstimate) against its true position over the
        samples with bench time in [lo, hi], on ``axes``."""
        t_est, est = self.signals("x", "y", "z")
        keep = m.in_window(t_est, lo, hi)
        t_truth, truth = self.truth()
        return m.tracking_rmse(t_est[keep], np.column_stack(est)[keep], t_truth, truth, axes)

    def dut_stamps_us(self, lo: float, hi: float) -> FloatArray:
        """DUT times (µs) of the log samples with bench time in [lo, hi], over every log block."""
        stamps = []
        for block in self.recording.log_blocks():
            t, dut_ms, _ = self.recording.log(block)
            stamps.append(dut_ms[m.in_window(t, lo, hi)].astype(np.float64) * 1000.0)
        return np.concatenate(stamps) if stamps else np.empty(0)

    @cached_property
    def behind(self) -> list[tuple[float, str]]:
        """(t_s, description) of every health sample that says the bench fell behind."""
        return [
            (h.t_s, f"acks lost {h.acks_lost}, late {h.acks_late}, send jitter max "
                    f"{h.send_jitter_us_max:g} us{': ' + h.note if h.note else ''}")
            for h in self.recording.health() if h.fell_behind
        ]


def _inside(t: FloatArray, window: tuple[float, float]) -> npt.NDArray[np.bool_]:
    return m.in_window(t, *window)


def _rate_pair(run: Run, window: tuple[float, float]) -> tuple[FloatArray, FloatArray]:
    t, (control, p2p) = run.signals("control_rate", "p2p_rate")
    keep = _inside(t, window)
    return control[keep], p2p[keep]


def _control_rate_min(run: Run, budget: Budget, window: tuple[float, float]) -> m.Measurement:
    t, (rate,) = run.signals("control_rate")
    return m.minimum(rate[_inside(t, window)])


def _law_exec_excess(run: Run, budget: Budget, window: tuple[float, float]) -> m.Measurement:
    t, (law, p2p) = run.signals("law_count", "p2p_count")
    keep = _inside(t, window)
    return m.counter_excess(law[keep], p2p[keep])


def _rate_error(run: Run, budget: Budget, window: tuple[float, float]) -> m.Measurement:
    return m.rate_ratio_error(*_rate_pair(run, window))


def _rate_ratio(run: Run, budget: Budget, window: tuple[float, float]) -> m.Measurement:
    return m.rate_ratio(*_rate_pair(run, window))


def _latency_p99(run: Run, budget: Budget, window: tuple[float, float]) -> m.Measurement:
    t, (count, p99) = run.signals("latency_count", "latency_p99")
    keep = _inside(t, window)
    return m.last_percentile(count[keep], p99[keep])


def _setpoint_gap(run: Run, budget: Budget, window: tuple[float, float]) -> m.Measurement:
    setpoints = run.recording.setpoints()
    inside = _inside(setpoints["t_s"], window)
    stamps = setpoints["dut_time_us"][inside].astype(np.float64)
    edges = run.dut_stamps_us(*window)
    if edges.size:
        stamps = np.concatenate([stamps, np.unique([edges.min(), edges.max()])])
    return m.max_gap_ms(stamps)


def _position_rmse(run: Run, budget: Budget, window: tuple[float, float]) -> m.Measurement:
    return run.estimate_rmse(*window, budget.param("axes"))


def _formation_rmse(run: Run, budget: Budget, window: tuple[float, float]) -> m.Measurement:
    t, errors = run.rse(budget.param("axes"))
    return m.rmse(errors[_inside(t, window)])


def _settling_time(run: Run, budget: Budget, window: tuple[float, float]) -> m.Measurement:
    t, errors = run.rse(budget.param("axes"))
    keep = _inside(t, window)
    return m.settling_time(t[keep], errors[keep], budget.param("threshold_m"))


RAL_STATUSES = (2, 3)
"""fc.spStatus of a setpoint whose law inferred a neighbour by RAL: FC_SP_RAL and FC_SP_RAL_DEGENERATE
(fc_setpoint_status_t, firmware/core/include/fc_core.h)."""


def _ral_detection(run: Run, budget: Budget, window: tuple[float, float]) -> m.Measurement:
    t, (status,) = run.signals("sp_status")
    keep = _inside(t, window)
    return m.time_to_first(t[keep], np.isin(status[keep], RAL_STATUSES), window[0])


def _position_recovery(run: Run, budget: Budget, window: tuple[float, float]) -> m.Measurement:
    t_est, est = run.signals("x", "y", "z")
    keep = _inside(t_est, window)
    t_truth, truth = run.truth()
    if t_truth.size < 2:
        raise MissingDataError("fewer than two truth samples")
    axes = budget.param("axes")
    t, errors = m.tracking_errors(t_est[keep], np.column_stack(est)[keep], t_truth, truth, axes)
    converged = m.convergence_time(t, errors, budget.param("threshold_m"), budget.param("hold_s"))
    if math.isfinite(converged.value):
        return m.Measurement(converged.value - window[0], converged.samples)
    return converged


def _stack_free_min(run: Run, budget: Budget, window: tuple[float, float]) -> m.Measurement:
    t, (free,) = run.signals("stack_free")
    return m.minimum(free[_inside(t, window)])


Extractor = Callable[[Run, Budget, tuple[float, float]], m.Measurement]

EXTRACTORS: Mapping[str, Extractor] = {
    "control_rate_min": _control_rate_min,
    "law_exec_excess": _law_exec_excess,
    "control_p2p_rate_error": _rate_error,
    "control_p2p_rate_ratio": _rate_ratio,
    "latency_p99_us": _latency_p99,
    "setpoint_gap_max_ms": _setpoint_gap,
    "position_rmse_m": _position_rmse,
    "formation_rmse_m": _formation_rmse,
    "settling_time_s": _settling_time,
    "ral_detection_time_s": _ral_detection,
    "position_recovery_time_s": _position_recovery,
    "stack_free_min_words": _stack_free_min,
}
"""How each metric of spec.METRICS gets its arrays from a recording."""


def resolve_window(run: Run, budget: Budget) -> tuple[float, float]:
    """The budget's window in scenario seconds; "after_convergence" starts at the DUT's convergence."""
    window: Window = budget.window
    end = window.to_s if window.to_s is not None else run.recording.duration_s
    if not window.after_convergence:
        return (window.from_s or 0.0, end)
    t, errors = run.rse(budget.param("axes"))
    keep = _inside(t, (0.0, end))
    converged = m.convergence_time(t[keep], errors[keep], budget.param("threshold_m"), budget.param("hold_s"))
    if not math.isfinite(converged.value):
        hold = budget.param("hold_s")
        held = f"for {hold:g} s" if hold is not None else "until the end"
        threshold = budget.param("threshold_m")
        raise MissingDataError(f"the DUT never converged (RSE < {threshold:g} m held {held})")
    return (converged.value, end)


def evaluate_one(run: Run, budget: Budget) -> BudgetResult:
    """Judge one budget on a run (applicability is the caller's business).

    An INCONCLUSIVE result still carries the value and sample count when they could be measured.
    """
    clock = "dut" if budget.spec.clock == "dut" else run.recording.clock.domain
    window = (budget.window.from_s or 0.0, budget.window.to_s or run.recording.duration_s)
    measured = m.Measurement(math.nan, 0)
    try:
        window = resolve_window(run, budget)
        measured = EXTRACTORS[budget.metric](run, budget, window)
    except MissingDataError as missing:
        measured = m.Measurement(math.nan, 0, str(missing))
    behind = [(t, what) for t, what in run.behind if t <= window[1]]
    reason = ""
    if behind:
        reason = f"the bench fell behind at t = {behind[0][0]:.3f} s ({behind[0][1]})"
    elif math.isnan(measured.value):
        reason = measured.note
    elif measured.samples < budget.required_samples:
        reason = f"{measured.samples} samples, fewer than the {budget.required_samples} needed"
    if reason:
        verdict = Verdict.INCONCLUSIVE
    else:
        verdict = Verdict.PASS if budget.holds(measured.value) else Verdict.FAIL
    return BudgetResult(budget, measured.value, verdict, measured.samples, clock, window, reason)


def judged_on_completion(result: BudgetResult, completion: Completion) -> BudgetResult:
    """``result`` as a run's completion allows: an incomplete run never PASSes. A run that says it
    failed (ERROR event, ``run`` record) FAILs every budget; one that cannot prove it completed
    (crashed, recovered, older contract) is INCONCLUSIVE unless the budget FAILed anyway."""
    if completion.completed:
        return result
    failed = completion.failed or result.verdict is Verdict.FAIL
    verdict = Verdict.FAIL if failed else Verdict.INCONCLUSIVE
    reason = completion.reason + (f"; {result.reason}" if result.reason else "")
    return dataclasses.replace(result, verdict=verdict, reason=reason)


def budgets_for(recording: Recording, budget_dir: str | Path) -> tuple[Budget, ...]:
    """The budget files of ``budget_dir``, their names resolved against fixtures/scenarios and the
    recording's own scenario (e.g. an example's, run from its file)."""
    prov = recording.provenance
    run = recording.metadata("run") if "run" in recording.metadata_names() else {}
    try:
        duration_s = float(run.get("duration_s", ""))
    except ValueError:
        duration_s = recording.duration_s
    attached = "scenario.toml" in recording.attachment_names()
    toml = recording.attachment("scenario.toml").decode("utf-8", "replace") if attached else ""
    known = recorded_runs(prov["scenario"], prov["variant"], toml, duration_s)
    return load_budget_dir(budget_dir, also=known)


def evaluate(recording: Recording, budgets: Iterable[Budget], over_seeds: bool = False) -> list[BudgetResult]:
    """Judge every budget that applies to the recording's scenario, variant and DUT kind's features
    (``recorded_features`` of its provenance ``dut``), in the given order,
    on what the run's completion allows (``judged_on_completion``). Statistical budgets (judged over
    seeds, ``Budget.over_seeds``) are left out: one run does not judge them. With ``over_seeds`` they
    are measured too (``hil sweep`` collects each seed's value; their per-run verdict means nothing)."""
    scenario = recording.provenance["scenario"]
    variant = recording.provenance.get("variant")
    run = Run(recording)
    done = recording.completion
    features = recorded_features(recording.provenance["dut"])
    return [judged_on_completion(evaluate_one(run, b), done)
            for b in applicable(budgets, scenario, variant, features) if over_seeds or b.over_seeds is None]


def recorded_features(dut: str) -> frozenset[str]:
    """The features every DUT kind shares that records itself as ``dut`` (provenance ``dut``:
    "crazyflie" for radio://, usb://, serial:// and rtt://); none for a name no kind records."""
    kinds = [kind.features for kind in KINDS if kind.provenance == dut]
    return frozenset.intersection(*kinds) if kinds else frozenset()


def record_results(recorder: Recorder, t_ns: int, results: Iterable[BudgetResult]) -> None:
    """Write results to a recording's ``/budgets`` topic (bench time ``t_ns``)."""
    for r in results:
        recorder.budget(
            t_ns, name=r.budget.name, metric=r.budget.metric, value=r.value, limit=r.budget.limit,
            comparator=r.budget.comparator, verdict=r.verdict.value, rationale=r.budget.rationale,
            source=r.budget.source, samples=r.samples, clock_domain=r.clock_domain,
        )


__all__ = [
    "EXTRACTORS",
    "RAL_STATUSES",
    "SIGNALS",
    "BudgetResult",
    "MissingDataError",
    "Run",
    "Verdict",
    "budgets_for",
    "evaluate",
    "evaluate_one",
    "judged_on_completion",
    "record_results",
    "resolve_window",
]

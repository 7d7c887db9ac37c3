# SPDX-License-Identifier: GPL-3.0-or-later
"""``build_report(recording, out_dir)``: the figures and the markdown report of one recording.

Writes ``trajectories.png``, ``rse.png``, ``rates.png`` (when the DUT logged its rates) and
``report.md`` (provenance, how the run ended with its ERROR events, the RMSE per drone and interval,
the budget table re-evaluated with the
current budgets, and the results recorded during the run, if any). Leaders/followers and the anchors
come from the scenario file attached to the recording (its formation and anchor layout fixtures);
without them the report still has every number, only ungrouped and without anchors.
"""

from __future__ import annotations

import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from emulator.anchors import load_anchor_layout
from emulator.device import DeviceId
from emulator.errors import FixtureError
from emulator.formation import load_formation
from emulator.types import FloatArray
from hil.budgets.evaluate import SIGNALS, BudgetResult, MissingDataError, Run, budgets_for, evaluate
from hil.budgets.metrics import as_xyz, in_window, rse
from hil.budgets.spec import DEFAULT_BUDGET_DIR
from hil.budgets.table import format_value
from hil.recording.reader import Recording, RecordingError
from hil.report import plots, tables

RATE_SIGNALS = (SIGNALS["control_rate"], SIGNALS["p2p_rate"], SIGNALS["rx_rate"])


@dataclass(frozen=True)
class Layout:
    """What the scenario file adds: agent roles (leader/follower), the formation's d, anchor positions."""

    roles: dict[int, str]
    """Leaders or Followers by radio id (agent names' hex case differs between emulator and recorder)."""
    d: int | None
    anchors: FloatArray | None


def scenario_layout(recording: Recording) -> Layout:
    """Roles, d and anchors from the attached scenario.toml (empty when it or its fixtures are missing)."""
    try:
        scenario = tomllib.loads(recording.attachment("scenario.toml").decode("utf-8"))
        formation = load_formation(str(scenario["formation"]))
        layout = load_anchor_layout(str(scenario["anchors"]))
    except (RecordingError, FixtureError, KeyError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return Layout({}, None, None)
    roles = {radio: ("Leaders" if i in formation.leaders else "Followers")
             for i, radio in enumerate(formation.ids)}
    anchors = np.array([a.position for a in layout.anchors], dtype=np.float64)
    return Layout(roles, formation.d, anchors)


def _estimate(run: Run) -> tuple[FloatArray, FloatArray] | None:
    """The DUT's stateEstimate (t_s, N x 3), from whichever log block carries it."""
    try:
        t, (x, y, z) = run.signals("x", "y", "z")
    except MissingDataError:
        return None
    return t, np.column_stack([x, y, z])


def _rates(recording: Recording) -> tuple[FloatArray, dict[str, FloatArray]] | None:
    for block in recording.log_blocks():
        t, _, values = recording.log(block)
        found = {name: values[name] for name in RATE_SIGNALS if name in values}
        if SIGNALS["control_rate"] in found:
            return t, found
    return None


def _targets(recording: Recording) -> dict[str, FloatArray]:
    try:
        return {agent: as_xyz(t) for agent, t in recording.formation_targets().items()}
    except RecordingError:
        return {}


@dataclass
class _Content:
    """The report's numbers and figure data, assembled agent by agent."""

    rows: list[tables.RmseRow]
    tracks: list[plots.Track]
    rse: dict[str, tuple[FloatArray, FloatArray]]
    estimate: plots.Track | None = None


def _content(run: Run, layout: Layout, axes: str, columns: Sequence[tables.Interval]) -> _Content:
    recording = run.recording
    dut = run.dut
    targets = _targets(recording)
    settled = columns[-1]
    content = _Content([], [], {})
    for agent in recording.agents():
        t, xyz = recording.truth(agent)
        label = f"{agent} (DUT)" if agent == dut else agent
        target = targets.get(agent)
        keep = in_window(t, settled.from_s, settled.to_s)
        content.tracks.append(plots.Track(label, xyz[:, :2], xyz[keep, :2],
                                          None if target is None else (float(target[0]), float(target[1])),
                                          t[keep]))
        if target is not None:
            group = layout.roles.get(DeviceId.parse(agent).id, "Drones")
            content.rows.append(tables.formation_row(label, group, t, xyz, target, axes, columns))
            content.rse[label] = (t, rse(xyz, target, axes))
    estimate = _estimate(run)
    if estimate is not None and dut in recording.agents():
        t_est, est = estimate
        t_truth, truth = recording.truth(dut)
        content.rows.append(tables.estimate_row(f"{dut} (DUT) estimate vs truth", t_est, est, t_truth, truth,
                                                axes, columns))
        keep = in_window(t_est, settled.from_s, settled.to_s)
        content.estimate = plots.Track(f"{dut} estimate", est[:, :2], est[keep, :2], None, t_est[keep])
    return content


def build_report(recording_path: str | Path, out_dir: str | Path,
                 budget_dir: str | Path = DEFAULT_BUDGET_DIR) -> list[Path]:
    """Write the report of one recording into ``out_dir``; return the files written."""
    recording = Recording.open(recording_path)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    results = evaluate(recording, budgets_for(recording, budget_dir))
    layout = scenario_layout(recording)
    planar = layout.d == 2 or any(np.isnan(t[2]) for t in _targets(recording).values())
    axes = "xy" if planar else "xyz"
    columns = tables.intervals(recording.duration_s, results)
    content = _content(Run(recording), layout, axes, columns)
    title = f"{recording.provenance['scenario']} / {recording.provenance['variant']}"
    written = [
        plots.plot_trajectories(out / "trajectories.png", content.tracks, content.estimate, layout.anchors,
                                f"{title}: x-y trajectories\n95 % ellipses of the stationary parts of "
                                f"{columns[-1].label}"),
        plots.plot_series(out / "rse.png", content.rse, "RSE (m)", f"{title}: RSE against A p + b",
                          (plots.EXPECTED_ERROR_M, "10 cm")),
    ]
    rates = _rates(recording)
    if rates is not None:
        t_rates, values = rates
        written.append(plots.plot_series(out / "rates.png", {k: (t_rates, v) for k, v in values.items()},
                                         "rate (1/s)", f"{title}: DUT rates (statsCnt, 500 ms)"))
    report = out / "report.md"
    report.write_text(_markdown(recording, title, axes, content.rows, columns, results,
                                [p.name for p in written]), encoding="utf-8")
    return [*written, report]


def _markdown(recording: Recording, title: str, axes: str, rows: Sequence[tables.RmseRow],
              columns: Sequence[tables.Interval], results: Sequence[BudgetResult],
              images: Sequence[str]) -> str:
    parts = [
        "<!-- SPDX-License-Identifier: GPL-3.0-or-later -->",
        f"# HIL report: {title}",
        "",
        tables.provenance_markdown(recording.provenance),
        "",
        f"**{recording.completion.describe()}**",
        *(f"- {e.level} at t = {e.t_s:.3f} s ({e.name}): {e.message}" for e in recording.completion.errors),
        "",
        *(f"![{Path(name).stem}]({name})" for name in images),
        "",
        f"## RMSE per drone and interval (RSE over {', '.join(axes)} against A p + b)",
        "",
        tables.rmse_markdown(rows, columns),
        "",
        "## Budgets (evaluated on this recording)",
        "",
        tables.budget_markdown(results),
    ]
    recorded = recording.budgets()
    if recorded:
        parts += ["", "## Budgets recorded during the run", "",
                  "| budget | value | limit | verdict | samples |", "|---|---|---|---|---|"]
        parts += [f"| {b.name} | {format_value(b.value, '')} | {b.comparator} {format_value(b.limit, '')} | "
                  f"{b.verdict} | {b.samples} |" for b in recorded]
    return "\n".join(parts) + "\n"


__all__ = ["Layout", "build_report", "scenario_layout"]

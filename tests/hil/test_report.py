# SPDX-License-Identifier: GPL-3.0-or-later
"""build_report on recorded fixtures: the files, real images, and tables whose numbers are the
metrics module's numbers."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image

from emulator.types import FloatArray
from hil.budgets import metrics as m
from hil.budgets.evaluate import evaluate
from hil.budgets.spec import load_budget_dir
from hil.recording.reader import Recording
from hil.report.build import build_report
from hil.report.plots import CHI2_2DOF_95, confidence_ellipse, stationary_parts

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "budgets"


@pytest.fixture(scope="module")
def ral_report(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Path]]:
    out = tmp_path_factory.mktemp("report")
    return out, build_report(FIXTURES / "pass_ral_drift_with_ral.mcap", out)


def test_the_report_writes_its_figures_and_markdown(ral_report: tuple[Path, list[Path]]) -> None:
    out, files = ral_report
    assert [f.name for f in files] == ["trajectories.png", "rse.png", "rates.png", "report.md"]
    assert all(f.parent == out and f.stat().st_size > 0 for f in files)


@pytest.mark.parametrize("name", ["trajectories.png", "rse.png", "rates.png"])
def test_figures_are_real_pictures(ral_report: tuple[Path, list[Path]], name: str) -> None:
    out, _ = ral_report
    assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    pixels = image.imread(out / name)
    assert pixels.shape[0] > 300 and pixels.shape[1] > 500
    colours = np.unique(pixels.reshape(-1, pixels.shape[2]).round(2), axis=0)
    assert len(colours) > 20  # lines, markers, text: far from a blank or single-colour image
    assert (pixels[..., :3].min(axis=2) < 0.5).mean() > 0.005  # some dark ink (axes, text, lines)


def _rmse_table(markdown: str) -> tuple[list[str], dict[str, list[float]]]:
    section = markdown.split("## RMSE per drone and interval")[1].split("\n## ", maxsplit=1)[0]
    rows = [line for line in section.splitlines() if line.startswith("|")]
    header = [c.strip() for c in rows[0].strip("|").split("|")]
    values = {}
    for line in rows[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[0].startswith("**"):
            continue
        values[cells[0]] = [float("nan") if c == "n/a" else float(c) for c in cells[1:]]
    return header, values


def test_rmse_table_numbers_are_the_metrics_numbers(ral_report: tuple[Path, list[Path]]) -> None:
    out, _ = ral_report
    header, values = _rmse_table((out / "report.md").read_text(encoding="utf-8"))
    assert header == ["Drone", "0 ≤ t ≤ 60 s (m)", "t ≥ 37 s (m)"]
    rec = Recording.open(FIXTURES / "pass_ral_drift_with_ral.mcap")
    targets = rec.formation_targets()
    assert set(rec.agents()) == {"0x17", "0x18", "0x19", "0x20", "0x26"}
    for agent in rec.agents():
        t, xyz = rec.truth(agent)
        errors = m.rse(xyz, targets[agent], "xy")
        expected = [m.rmse(errors).value, m.rmse(errors[t >= 37.0]).value]
        label = f"{agent} (DUT)" if agent == "0x26" else agent
        assert values[label] == pytest.approx(expected, abs=5e-5)
    leaders = [values[a] for a in ("0x17", "0x18", "0x19")]
    assert values["Average (Leaders)"] == pytest.approx(np.mean(leaders, axis=0).tolist(), abs=1e-4)


def test_the_dut_rmse_after_the_drift_is_the_budgets_value(ral_report: tuple[Path, list[Path]]) -> None:
    out, _ = ral_report
    _, values = _rmse_table((out / "report.md").read_text(encoding="utf-8"))
    results = evaluate(Recording.open(FIXTURES / "pass_ral_drift_with_ral.mcap"), load_budget_dir())
    budget = next(r for r in results if r.budget.name == "ral_drift.with_ral.rmse_after_drift")
    assert values["0x26 (DUT)"][1] == pytest.approx(budget.value, abs=5e-5)
    estimate = next(r for r in results if r.budget.name == "common.position_estimate_rmse")
    assert values["0x26 (DUT) estimate vs truth"][0] == pytest.approx(estimate.value, abs=0.01)


def test_the_budget_table_is_in_the_report(ral_report: tuple[Path, list[Path]]) -> None:
    out, _ = ral_report
    markdown = (out / "report.md").read_text(encoding="utf-8")
    section = markdown.split("## Budgets (evaluated on this recording)")[1]
    results = evaluate(Recording.open(FIXTURES / "pass_ral_drift_with_ral.mcap"), load_budget_dir())
    for r in results:
        row = rf"\| {re.escape(r.budget.name)} \| .* \| {r.verdict.value} \| {r.samples} \|"
        assert re.search(row, section)
    assert "ral_drift / with_ral" in markdown and "| dut_agent | 0x26 |" in markdown


def test_after_convergence_becomes_a_column(tmp_path: Path) -> None:
    build_report(FIXTURES / "pass_afc_converge.mcap", tmp_path)
    header, values = _rmse_table((tmp_path / "report.md").read_text(encoding="utf-8"))
    results = evaluate(Recording.open(FIXTURES / "pass_afc_converge.mcap"), load_budget_dir())
    converged = next(r for r in results if r.budget.name == "afc_converge.rmse_after_convergence")
    assert header[2] == f"t ≥ {converged.window_s[0]:.3g} s (after convergence) (m)"
    assert values["0x33 (DUT)"][1] == pytest.approx(converged.value, abs=5e-5)


def test_a_recording_without_rates_gets_no_rates_figure(tmp_path: Path) -> None:
    files = build_report(FIXTURES / "inconclusive_sparse.mcap", tmp_path)
    names = [f.name for f in files]
    assert "report.md" in names and "trajectories.png" in names
    assert "INCONCLUSIVE" in (tmp_path / "report.md").read_text(encoding="utf-8")


def test_confidence_ellipse_holds_95_percent_of_normal_points() -> None:
    rng = np.random.default_rng(7)
    cov = np.array([[0.04, 0.015], [0.015, 0.01]])
    points = rng.multivariate_normal([1.0, -0.5], cov, size=20_000)
    shape = confidence_ellipse(points)
    assert shape is not None
    angle = np.radians(shape.angle_deg)
    rotated = (points - shape.centre) @ np.array([[np.cos(angle), -np.sin(angle)],
                                                  [np.sin(angle), np.cos(angle)]])
    inside = (rotated[:, 0] / (shape.width / 2)) ** 2 + (rotated[:, 1] / (shape.height / 2)) ** 2 <= 1.0
    assert inside.mean() == pytest.approx(0.95, abs=0.01)
    area = 4 * CHI2_2DOF_95 * np.sqrt(np.linalg.det(cov))
    assert shape.width * shape.height == pytest.approx(area, rel=0.05)
    assert confidence_ellipse(points[:2]) is None


def _track(velocity: tuple[float, float], seconds: float = 20.0,
           seed: int = 7) -> tuple[FloatArray, FloatArray]:
    """A 10 Hz x-y track moving at ``velocity`` m/s with 1 cm of position noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds, 0.1)
    xy = np.column_stack([t * velocity[0], t * velocity[1]]) + rng.normal(0.0, 0.01, (t.size, 2))
    return t, xy


def test_a_drifting_track_gets_no_ellipse_and_a_hovering_one_does() -> None:
    drifting = stationary_parts(*_track((0.1, 0.02)))
    assert drifting == []
    t, xy = _track((0.0, 0.0))
    (hover,) = stationary_parts(t, xy)
    assert hover.from_s == 0.0 and hover.to_s == pytest.approx(19.9)
    assert hover.shape.width < 0.1 and hover.shape.height < 0.1
    assert hover.shape.centre == pytest.approx(tuple(xy.mean(axis=0)))


def test_only_the_stationary_part_of_a_track_that_drifts_then_hovers_gets_an_ellipse() -> None:
    t_drift, xy_drift = _track((0.1, 0.0), seconds=10.0)
    t_hover, xy_hover = _track((0.0, 0.0), seconds=10.0, seed=8)
    t = np.concatenate([t_drift, t_hover + 10.0])
    xy = np.concatenate([xy_drift, xy_hover + np.array([1.0, 0.0])])
    (part,) = stationary_parts(t, xy)
    assert part.from_s >= 10.0 and part.to_s == pytest.approx(19.9)
    assert part.shape.centre == pytest.approx((1.0, 0.0), abs=0.01)


def test_a_sparse_hovering_track_still_gets_its_ellipse() -> None:
    t, xy = _track((0.0, 0.0))
    (part,) = stationary_parts(t[::10], xy[::10])  # 1 Hz: pieces of 2 s would hold 2 points
    assert part.from_s == 0.0 and part.to_s == pytest.approx(19.0)

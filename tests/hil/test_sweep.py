# SPDX-License-Identifier: GPL-3.0-or-later
"""``hil sweep`` end to end on a local Ray cluster: 2 seeds of a 3 s scenario (tests/fixtures/sweep),
each on its own cf-sitl; the report names the worst seed with the ``hil run`` command that replays
it, only that seed's recording is kept, and the replay reproduces its metric exactly (lockstep runs
are deterministic). No assertion depends on the metric's value: the channel and the estimator may
change it."""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import pytest

from hil import cli
from hil.budgets.evaluate import evaluate
from hil.budgets.spec import load_budget_dir
from hil.recording import Recording

pytestmark = pytest.mark.sitl

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "sweep"
SCENARIO = FIXTURE / "short_hover.toml"
BUDGETS = FIXTURE / "budgets"
PER_RUN = "short_hover.position_rmse"


def test_a_sweep_on_local_ray_names_its_worst_seed_and_hil_run_reproduces_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sweep"
    code = cli.main(["sweep", str(SCENARIO), "--budget-dir", str(BUDGETS), "--seeds", "2",
                     "--first-seed", "77", "--ray", "local", "--jobs", "2", "--record-dir", str(out)])
    text = capsys.readouterr().out
    assert code in (0, 1), text
    assert "short_hover: 2 seeds 77..78, 2 completed, 0 did not complete" in text
    assert "2 runs on a local Ray cluster of 2 CPUs" in text
    summary = json.loads((out / "short_hover_sweep.json").read_text(encoding="utf-8"))
    values = {s["seed"]: s["values"][PER_RUN] for s in summary["seeds"]}
    assert set(values) == {77, 78}
    worst = summary["budgets"][PER_RUN]["worst"]
    worst_seed = max(values, key=lambda seed: (values[seed], -seed))  # ties: the lower seed
    assert worst == {"seed": worst_seed, "value": values[worst_seed]}
    command = f"hil run {SCENARIO} --seed {worst['seed']} --budget-dir {BUDGETS}"
    assert f"    {command}   # worst of {PER_RUN}" in text
    assert "short_hover.position_rmse_worst" in text and "2 seeds needed" in text
    assert [p.name for p in out.glob("*.mcap")] == [f"short_hover_seed{worst['seed']}.mcap"]
    assert not (out / ".work").exists()

    replayed = tmp_path / "replay"
    assert cli.main([*shlex.split(command)[1:], "--record-dir", str(replayed), "--no-report"]) in (0, 1)
    capsys.readouterr()
    (result,) = evaluate(Recording.open(replayed / "short_hover.mcap"), load_budget_dir(BUDGETS))
    assert result.budget.name == PER_RUN
    assert result.value == worst["value"]

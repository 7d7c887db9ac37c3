# SPDX-License-Identifier: GPL-3.0-or-later
"""Every scenario of fixtures/scenarios/*.toml, judged by its budgets (fixtures/budgets): each
variant some budget judges is run live through --dut (recorded under --record-dir), then its
committed recording (recordings/<scenario>[_<variant>].mcap) is judged again. A new scenario
needs only its TOML, a budget that applies to it and, for the replay test, `make record`.

What each scenario checks is in its budgets, e.g. ral_drift: RMSE after the drift <= 0.20 m with
RAL, >= 0.80 m without (the failure RAL fixes is reproduced); rates_p2p_vs_hybrid: in p2p mode the
control rate equals the P2P rx rate within 2 %, in hybrid mode it is higher (n1_p2p has no P2P
traffic, so no budget and no test: `make record` still records it).

``--scenario <name>`` (``make hil TEST=<name>``) keeps that scenario's runs only. Test ids are
``<scenario>`` or ``<scenario>/<variant>``.
"""

from __future__ import annotations

import pytest

from hil.pytest_plugin import Bench, scenario_runs
from hil.runner import recording_name, run_label


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    if "run" in metafunc.fixturenames:
        runs = scenario_runs(metafunc.config)
        metafunc.parametrize("run", runs, ids=[run_label(*run) for run in runs])


def test_live(hil_bench: Bench, run: tuple[str, str | None]) -> None:
    hil_bench.check_live(*run)


@pytest.mark.replay
def test_recorded(hil_bench: Bench, run: tuple[str, str | None]) -> None:
    hil_bench.check_recording(recording_name(*run))

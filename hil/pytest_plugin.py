# SPDX-License-Identifier: GPL-3.0-or-later
"""The bench's pytest plugin (loaded by the root ``conftest.py``).

Options: ``--dut`` (``sitl`` by default, any kind of :mod:`hil.dut.registry`: a cflib URI,
``replay:<file.mcap>``, ``none``), ``--record-dir`` (``out/recordings``; a finished recording there
is never replaced: a run whose name is taken records to ``<run>-2.mcap``, ``<run>-3.mcap``, … and
the test's ``recording`` property says which, unless ``--overwrite`` asks to replace it), ``--seed`` (override
every scenario's seed), ``--hil-report`` (each live run's report beside its recording),
``--scenario`` (only that scenario's runs in the scenario tests, ``make hil TEST=<name>``),
``--sitl-binary`` (with ``--dut sitl``: run this cf-sitl build instead of the bench's own).

Markers say what a test needs: ``sitl`` (a cf-sitl process the bench owns), ``hardware`` (a real
Crazyflie), ``replay`` (judges recordings: always possible). A test whose needs the chosen DUT
lacks is SKIPPED with the reason shown, never deselected silently. Scenario tests use the
``hil_bench`` fixture; ``hil_bench.run`` skips (with the reason) when the DUT runs no firmware.
:func:`scenario_runs` gives them what to run: every scenario variant a budget judges.

Provenance goes to JUnit as testsuite properties (dut, seed, bench version, git revision) and, per
run, as test properties (recording, firmware, real-time factor).
"""

from __future__ import annotations

import importlib.metadata
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from hil.budgets.evaluate import BudgetResult
from hil.budgets.spec import DEFAULT_BUDGET_DIR, load_budget_dir
from hil.budgets.table import failure_lines, format_table
from hil.dut.base import DutError, DutKind
from hil.dut.registry import REPLAY, replay_path, resolve
from hil.dut.replay import ReplayDut
from hil.dut.sitl import check_binary
from hil.runner import RunOptions, RunResult, judged_runs, run_scenario

REPO = Path(__file__).resolve().parents[1]
RECORDINGS = REPO / "recordings"
MARKERS = {
    "sitl": ("sitl", "needs a cf-sitl process the bench starts and owns (--dut sitl)"),
    "hardware": ("hardware", "needs a real Crazyflie (--dut radio://… / usb://… / serial://…)"),
    "replay": ("replay", "judges recorded runs (recordings/*.mcap or --dut replay:<file>)"),
}


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("hil", "HIL bench")
    group.addoption("--dut", default="sitl", help="sitl (default), a cflib URI, replay:<file.mcap> or none")
    group.addoption("--record-dir", default="out/recordings", help="where live runs are recorded")
    group.addoption("--overwrite", action="store_true",
                    help="replace finished recordings in --record-dir (default: record to <run>-N.mcap)")
    group.addoption("--seed", type=int, default=None, help="override every scenario's seed")
    group.addoption("--hil-report", action="store_true",
                    help="write each live run's report (PNG plots, RMSE tables) next to its recording")
    group.addoption("--scenario", help="run only this scenario's runs in the scenario tests "
                                       "(a name of fixtures/scenarios/*.toml that budgets judge)")
    group.addoption("--sitl-binary", help="with --dut sitl: run this cf-sitl build instead of the bench's")


def pytest_configure(config: pytest.Config) -> None:
    for name, (_, needs) in MARKERS.items():
        config.addinivalue_line("markers", f"{name}: {needs}")
    try:
        replay_path(config.getoption("--dut"))
    except DutError as error:
        raise pytest.UsageError(str(error)) from None
    _sitl_binary(config)
    scenario = config.getoption("--scenario")
    if scenario is not None and scenario not in judged_runs():
        raise pytest.UsageError(f"--scenario {scenario}: no budget judges a scenario of that name; the "
                                "scenarios (make hil TEST=<name>) are: " + " ".join(judged_runs()))


def _sitl_binary(config: pytest.Config) -> Path | None:
    """``--sitl-binary``, checked (an executable file, with ``--dut sitl``); UsageError otherwise."""
    given = config.getoption("--sitl-binary")
    if given is None:
        return None
    try:
        return check_binary(Path(given), resolve(config.getoption("--dut")).name)
    except DutError as error:
        raise pytest.UsageError(str(error)) from None


def scenario_runs(config: pytest.Config) -> list[tuple[str, str | None]]:
    """(scenario, variant) of every run the scenario tests make: each variant a budget judges, of
    the ``--scenario`` given or of every scenario."""
    chosen = config.getoption("--scenario")
    return [(name, variant) for name, variants in judged_runs().items() if chosen in (None, name)
            for variant in variants]


def pytest_runtest_setup(item: pytest.Item) -> None:
    spec = item.config.getoption("--dut")
    features = resolve(spec).features
    for marker in item.iter_markers():
        need = MARKERS.get(marker.name)
        if need is not None and need[0] not in features and marker.name != "replay":
            pytest.skip(f"--dut {spec} lacks '{need[0]}': this test {need[1]}")


def _git_revision() -> str:
    try:
        done = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True,
                              check=False)
    except OSError:
        return "unknown (no git)"
    return done.stdout.strip() or "unknown (not a git checkout)"


@pytest.fixture(scope="session", autouse=True)
def hil_provenance(record_testsuite_property: Any, pytestconfig: pytest.Config) -> None:
    """The bench's provenance as JUnit testsuite properties."""
    record_testsuite_property("dut", pytestconfig.getoption("--dut"))
    record_testsuite_property("seed", str(pytestconfig.getoption("--seed") or "scenario"))
    record_testsuite_property("bench_version", importlib.metadata.version("cf-uwb-hil"))
    record_testsuite_property("git_revision", _git_revision())


JUDGED = pytest.StashKey[list[tuple[str, list[BudgetResult]]]]()
"""Every judged run of the session (what, results): the terminal summary prints their tables."""


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter, config: pytest.Config) -> None:
    judged = config.stash.get(JUDGED, [])
    if not judged:
        return
    terminalreporter.section("budgets")
    for what, results in judged:
        terminalreporter.write_line(what)
        terminalreporter.write_line(format_table(results))


def judge(results: list[BudgetResult], what: str, judged: list[tuple[str, list[BudgetResult]]]) -> None:
    """Fail (never skip or xfail) unless every budget PASSed; INCONCLUSIVE fails with its reason.
    The results join ``judged`` first, for the session's budget tables."""
    judged.append((what, results))
    if not results:
        pytest.fail(f"{what}: no budget applies, nothing was judged")
    lines = failure_lines(results)
    if lines:
        pytest.fail(f"{what}:\n" + "\n".join(lines) + "\n" + format_table(results), pytrace=False)


@dataclass
class Bench:
    """What a scenario test uses: live runs through ``--dut`` and recordings to re-judge."""

    spec: str
    kind: DutKind
    record_dir: Path
    seed: int | None
    report: bool
    overwrite: bool
    """Replace finished recordings of the same name (else record to the next free ``<run>-N.mcap``)."""
    properties: list[tuple[str, object]]
    """The test's ``user_properties`` (in JUnit with junit_family = legacy / xunit1)."""
    judged: list[tuple[str, list[BudgetResult]]]
    sitl_binary: Path | None = None
    """``--sitl-binary``: the cf-sitl build the ``sitl`` kind runs (None: the bench's own)."""

    def run(self, scenario: str, variant: str | None) -> RunResult:
        """Run a scenario variant live (skips if the DUT runs no firmware); fails on a lost link."""
        if "live" not in self.kind.features:
            pytest.skip(f"--dut {self.spec} runs no firmware: a live scenario needs sitl or a cflib URI")
        options = RunOptions(dut=self.spec, record_dir=self.record_dir, seed=self.seed, report=self.report,
                             sitl_binary=self.sitl_binary, overwrite=self.overwrite,
                             numbered=not self.overwrite)
        result = run_scenario(scenario, variant, options)
        self.properties += [("recording", str(result.path)),
                            ("real_time_factor", f"{result.real_time_factor:.2f}"),
                            ("recorder_host_s", f"{result.recorder_s:.3f}")]
        if result.failure:
            pytest.fail(f"{result.label}: {result.failure} (recording {result.path})", pytrace=False)
        return result

    def check_live(self, scenario: str, variant: str | None) -> RunResult:
        """Run live and judge the run's budgets."""
        result = self.run(scenario, variant)
        names = ", ".join(path.name for path in result.report)
        written = f"\n  report: {result.report[0].parent}/ ({names})" if result.report else ""
        what = f"{result.label} on {self.spec}\n  recording: {result.path}{written}"
        judge(result.results, what, self.judged)
        return result

    def recording(self, name: str) -> Path:
        """``--dut replay:<file>`` if given and its name matches, else ``recordings/<name>.mcap``."""
        given = replay_path(self.spec)
        if given is not None:
            if given.stem != name:
                pytest.skip(f"--dut {self.spec} is not the recording {name}.mcap")
            return given
        path = RECORDINGS / f"{name}.mcap"
        if not path.exists():
            pytest.fail(f"{path.relative_to(REPO)} is missing: run `make record`")
        return path

    def check_recording(self, name: str) -> list[BudgetResult]:
        """Judge a recording with the budgets (the replay DUT)."""
        path = self.recording(name)
        results = ReplayDut(path).judge(load_budget_dir(DEFAULT_BUDGET_DIR))
        judge(results, f"{REPLAY.spec}{path.name}", self.judged)
        return results


@pytest.fixture
def hil_bench(pytestconfig: pytest.Config, request: pytest.FixtureRequest) -> Bench:
    judged = pytestconfig.stash.setdefault(JUDGED, [])
    spec = pytestconfig.getoption("--dut")
    return Bench(spec, resolve(spec), Path(pytestconfig.getoption("--record-dir")),
                 pytestconfig.getoption("--seed"), pytestconfig.getoption("--hil-report"),
                 pytestconfig.getoption("--overwrite"), request.node.user_properties, judged,
                 _sitl_binary(pytestconfig))

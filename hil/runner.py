# SPDX-License-Identifier: GPL-3.0-or-later
"""One closed-loop run of one scenario variant through a live DUT, recorded and judged.

Order (nothing starts before every input is valid):

1. load the scenario and every budget file (a bad file raises FixtureError naming file and
   field), encode the formation table, resolve the DUT's kind (:mod:`hil.dut.registry`), check
   that the run fits the kind's link (:mod:`hil.link.capacity`);
2. start the DUT (cf-sitl, or connect a Crazyflie) and open the recording;
3. configure the DUT (:mod:`hil.dut.configure`): HELLO (lockstep on SITL), formation-table upload,
   params, log blocks;
4. the loop, one window at a time: ``world.advance`` -> UWB_RX (+ IDEAL_POS, + PLANT_STATE: the
   plant's body state at ``dut.body_rate_hz`` for the DUT's IMU, predicted for the window, to a
   DUT that takes it) -> ADVANCE -> ACK;
   SETPOINT -> plant, UWB_TX -> ``world.inject_tx``, log samples, truth at 100 Hz, scenario
   events and faults (emulator.faults), fc.formationControl = 1 when the plant engages and
   fc.missingDrone at ``dut.missing_from_s`` on /events, bench health;
5. the budgets judged on the recording (``/budgets``), the table printed, the report written.

A DUT that stops answering ends the run with "DUT link lost at t = … s" and a finished, valid
MCAP holding everything until then, with an ERROR event and a ``run`` record saying it did not
complete (cflib's own warnings, tracebacks and all, become one note line each). Every run ends
with the ``run`` record (CONTRACT.md), written before the budgets are judged; a finished recording
of the same name is never replaced unless ``RunOptions.overwrite``. Link problems (ACK counters or
CRC off, ERROR frames, packets
the bench could not reassemble) are recorded as ``fell_behind`` health: the budgets then come out
INCONCLUSIVE instead of a false PASS or FAIL.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import datetime
import importlib.metadata
import itertools
import logging
import math
import threading
import time
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from emulator.errors import FixtureError
from emulator.fixture import fixture_path
from emulator.neighbours import AgentEvent
from emulator.scenario import Scenario, load_scenario
from emulator.world import World, WorldStats
from hil.budgets.evaluate import BudgetResult, evaluate, record_results
from hil.budgets.spec import (
    DEFAULT_BUDGET_DIR,
    DEFAULT_SCENARIO_DIR,
    Budget,
    applicable,
    load_budget_dir,
    runs_of,
)
from hil.budgets.table import failure_lines, format_table
from hil.dut.base import Dut, DutInfo, DutLinkLostError, DutSetup, LogBlocks
from hil.dut.configure import ENGAGE_PARAM, law_on_s
from hil.dut.registry import live_kind
from hil.flight import dut_body, neighbour_positions
from hil.link import capacity
from hil.link import frames as lf
from hil.link.formation_table import encode_table
from hil.plant import Body, BodySampler, BodyState
from hil.recording import Recorder, Recording, RunClock
from hil.recording.mcapfile import check_free, part_path
from hil.recording.schema import RUN_COMPLETED
from hil.recording.writer import RecorderError, RecordTap, end_reason
from hil.report.build import build_report
from hil.scheduler import LockstepScheduler, RealtimeScheduler, Window

WINDOW_S = 0.01
"""Lockstep window (virtual time advanced per ADVANCE)."""
TRUTH_PERIOD_S = 0.01
"""Truth of every agent is recorded at 100 Hz."""
HEALTH_PERIOD_S = 1.0
LOG_BLOCKS: LogBlocks = {
    "fc": (100, ("fc.controlRate", "fc.P2PRate", "fc.lawRuns", "fc.p2pRx", "fc.latCount", "fc.latP99")),
    "state": (10, ("stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "fc.rxRate", "fc.spSeq",
                   "fc.spStatus", "fc.ralStatus")),
    "velocity": (10, ("stateEstimate.vx", "stateEstimate.vy", "stateEstimate.vz")),
}
"""Log blocks: (period ms, variables); each fits one CRTP log packet, variables judged together
share a block. The rates are 500 ms statsCnt averages, so 100 ms samples them finely enough. The
flying plant's controller flies on ``state``'s and ``velocity``'s estimate (hil.flight)."""
REALTIME_STATE_PERIOD_MS = 20
"""The state block's period on a real-time link (50 Hz instead of 100): there every packet counts
against the link (a Crazyradio carries about 500/s, hil/link/capacity.py), and 50 Hz still gives
the budgets hundreds of samples."""
APP_BLOCK: LogBlocks = {"app": (1000, ("hil.stackFree",))}
"""On a real-time link (a Crazyflie running firmware/crazyflie/app): the app task's stack
high-water mark once a second (fixtures/budgets/hardware.toml; the app refreshes it every 256 loops)."""


def bench_log_blocks(lockstep: bool) -> LogBlocks:
    """LOG_BLOCKS as the bench starts them: in lockstep as they are, in real time with the state
    block at REALTIME_STATE_PERIOD_MS, without the velocity block (another 50 packets/s would not
    fit a Crazyradio: there the plant's controller flies on the estimated position and the true
    velocity) and with the app's APP_BLOCK."""
    if lockstep:
        return LOG_BLOCKS
    return {"fc": LOG_BLOCKS["fc"], "state": (REALTIME_STATE_PERIOD_MS, LOG_BLOCKS["state"][1]), **APP_BLOCK}


@dataclass(frozen=True)
class RunOptions:
    dut: str = "sitl"
    record_dir: Path = Path("out/recordings")
    seed: int | None = None
    budget_dir: Path = DEFAULT_BUDGET_DIR
    window_s: float = WINDOW_S
    report: bool = True
    progress: Callable[[float, float], None] | None = None
    on_window: Callable[[float, Dut], None] | None = None
    """Called after each window with its end time and the DUT (fault injection in tests)."""
    on_world: Callable[[float, World], None] | None = None
    """Called after each window with its end time and the emulated world (e.g. to read its stats)."""
    extra_log_blocks: LogBlocks = field(default_factory=dict)
    """Log blocks started besides LOG_BLOCKS (same form; each fits one CRTP log packet, 26 bytes)."""
    duration_s: float | None = None
    """Virtual seconds to run instead of the scenario's duration_s (no scenario event may lie beyond)."""
    overwrite: bool = False
    """Replace a finished recording of the same name (never a ``.part``: a live run's or a crash's)."""
    numbered: bool = False
    """Record to the first free name of ``<run>.mcap``, ``<run>-2.mcap``, … instead (nothing replaced)."""
    live: RecordTap | None = None
    """Also hand the recording's records to this tap as they are written (``hil.live.LivePublisher.tap``)."""
    sitl_binary: Path | None = None
    """The cf-sitl to run on the ``sitl`` kind instead of the bench's own build (``--sitl-binary``)."""


@dataclass
class RunResult:
    scenario: str
    variant: str | None
    path: Path
    results: list[BudgetResult]
    failure: str | None
    """"DUT link lost at t = …" when the run did not complete."""
    virtual_s: float
    host_s: float
    recorder_s: float
    """Host time spent in recorder calls on the loop's thread."""
    recorder_writer_s: float = 0.0
    """CPU time of the recorder's writer process (beside the bench, off its GIL), its start included."""
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    report: list[Path] = field(default_factory=list)
    world_stats: WorldStats | None = None
    """The emulated world's counters at the end of the run (warm-up included)."""
    over_seeds: list[Budget] = field(default_factory=list)
    """The statistical budgets that apply: one run does not judge them (``hil sweep`` does)."""

    @property
    def label(self) -> str:
        return run_label(self.scenario, self.variant)

    @property
    def real_time_factor(self) -> float:
        return self.virtual_s / self.host_s if self.host_s > 0 else math.nan

    def verdict_failures(self) -> list[str]:
        """One line per budget that did not PASS (FAIL, or INCONCLUSIVE with its reason)."""
        return failure_lines(self.results)


SCENARIO_DIR = DEFAULT_SCENARIO_DIR
"""The repository's scenarios (fixtures/scenarios)."""
SEED_MAX = 2**32 - 1
"""Largest seed a run takes: cf-sitl's ``--seed`` is an integer in 0..0xFFFFFFFF (firmware/sitl/main.c
parse_args), checked before anything starts so that a run never fails inside cf-sitl."""


def judged_runs(budget_dir: Path = DEFAULT_BUDGET_DIR) -> dict[str, list[str | None]]:
    """The scenario variants some budget of ``budget_dir`` judges, by scenario name (every
    ``fixtures/scenarios/*.toml`` in name order; None is a scenario without variants). A scenario
    no budget judges, such as the profile's sweep, is left out."""
    budgets = load_budget_dir(budget_dir)
    judged: dict[str, list[str | None]] = {}
    for path in sorted(SCENARIO_DIR.glob("*.toml")):
        variants: list[str | None] = [*load_scenario(path.stem).variants] or [None]
        runs = [v for v in variants if applicable(budgets, path.stem, v or "base")]
        if runs:
            judged[path.stem] = runs
    return judged


def run_label(scenario: str, variant: str | None) -> str:
    """``<scenario>`` or ``<scenario>/<variant>``: a run in tables, summaries and test ids."""
    return scenario + (f"/{variant}" if variant else "")


def recording_name(scenario: str, variant: str | None) -> str:
    """The recording's file name without ``.mcap``: ``<scenario>`` or ``<scenario>_<variant>``."""
    return scenario + (f"_{variant}" if variant else "")


def recording_path(scenario: str, variant: str | None, options: RunOptions) -> Path:
    """Where the run of ``scenario``/``variant`` is recorded in ``options.record_dir``: ``<run>.mcap``,
    refused (RecordingExistsError) when a finished recording is there and not ``options.overwrite``,
    or a ``.part`` is (a live run's, or a crashed run's evidence); with ``options.numbered``, the
    first free one of ``<run>.mcap``, ``<run>-2.mcap``, …"""
    base = recording_name(scenario, variant)
    if options.numbered:
        for n in itertools.count(1):
            path = options.record_dir / (f"{base}.mcap" if n == 1 else f"{base}-{n}.mcap")
            if not path.exists() and not part_path(path).exists():
                return path
    path = options.record_dir / f"{base}.mcap"
    check_free(path, overwrite=options.overwrite)
    return path


def _log_blocks(options: RunOptions, lockstep: bool) -> LogBlocks:
    """The bench's log blocks (:func:`bench_log_blocks`) and the options' extra blocks (a name may not
    be used twice)."""
    clash = sorted(set(LOG_BLOCKS) & set(options.extra_log_blocks))
    if clash:
        raise ValueError(f"extra log block {', '.join(clash)}: the bench's own block has that name")
    return {**bench_log_blocks(lockstep), **options.extra_log_blocks}


def _with_duration(scenario: Scenario, duration_s: float | None) -> Scenario:
    """The scenario run for ``duration_s`` virtual seconds (None: its own duration_s)."""
    if duration_s is None:
        return scenario
    last = max([e.t_s for e in scenario.events] + [t for t, _ in scenario.faults.timeline()]
               + [scenario.dut.missing_from_s or 0.0])
    if not duration_s > 0.0 or last > duration_s:
        reason = f"cannot run for {duration_s:g} s: must be > 0 and reach every event (last at {last:g} s)"
        raise FixtureError(scenario.path, "duration_s", reason)
    return dataclasses.replace(scenario, duration_s=duration_s)


def prepare(name: str, variant: str | None, budget_dir: Path, seed: int | None = None,
            features: Collection[str] = ()) -> tuple[Scenario, tuple[Budget, ...], bytes]:
    """Load and check every input of a run (FixtureError / TableError name file and field), the seed
    (``seed``, else the scenario's) within 0..SEED_MAX; the budgets that judge it on a DUT kind with
    ``features``."""
    scenario = load_scenario(name, variant)
    chosen = scenario.seed if seed is None else seed
    if not 0 <= chosen <= SEED_MAX:
        where = ("command line", "--seed") if seed is not None else (scenario.path, "seed")
        raise FixtureError(*where, f"{chosen} is outside 0..{SEED_MAX} (cf-sitl's --seed range)")
    known = load_budget_dir(budget_dir, also=runs_of(name, scenario))
    budgets = applicable(known, scenario.name, scenario.variant or "base", features)
    return scenario, budgets, encode_table(scenario.formation)


class _Recording:
    """The run's recorder with a count of queued messages and the host time spent queueing them."""

    def __init__(self, recorder: Recorder) -> None:
        self.recorder = recorder
        self.messages = 0
        self.host_s = 0.0

    def put(self, method: Callable[..., None], *args: object, **kwargs: object) -> None:
        started = time.perf_counter()
        method(*args, **kwargs)
        self.queued(1, started)

    def queued(self, messages: int, started: float) -> None:
        """Count ``messages`` queued by direct recorder calls since ``started`` (time.perf_counter)."""
        self.messages += messages
        self.host_s += time.perf_counter() - started


def _ns(t_s: float) -> int:
    return max(0, round(t_s * 1e9))


class _Loop:
    """State of one closed loop."""

    def __init__(self, scenario: Scenario, dut: Dut, rec: _Recording, options: RunOptions) -> None:
        self.scenario = scenario
        self.dut = dut
        self.rec = rec
        self.options = options
        sc = scenario
        self.plant: Body = dut_body(sc, sc.seed if options.seed is None else options.seed,
                                    lambda: neighbour_positions(self.world))  # washed by the neighbours
        self.world = World(sc, seed=options.seed, dut_position=self.plant.position,
                           dut_attitude=lambda t: self.plant.body(t).attitude)  # the antenna pattern's pose
        self.lockstep = "lockstep" in dut.info.features
        self.scheduler = (LockstepScheduler(dut.link, dut.alive) if self.lockstep
                          else RealtimeScheduler(dut.link, dut.alive))
        self._samples: list[tuple[str, int, Mapping[str, float]]] = []
        self._samples_lock = threading.Lock()
        self.problems: list[str] = []
        self.notes: list[str] = []
        self.t_s = 0.0
        self._law_on_s = law_on_s(sc)
        self._law_pending = self._law_on_s > 0.0
        self._missing_done = sc.dut.missing_from_s is None or not sc.dut.ral
        self._events = sorted([(e.t_s, event_text(sc, e)) for e in sc.events] + sc.faults.timeline(),
                              key=lambda event: event[0])
        """(t_s, text) of the scenario's events and faults (emulator.faults), for /events."""
        self._next_truth = 0.0
        self._next_health = HEALTH_PERIOD_S
        self._bodies = BodySampler(sc.dut.body_rate_hz)

    # -- set-up ------------------------------------------------------------------------------------
    def configure(self, blob: bytes) -> None:
        """Configure the DUT for the scenario through the scheduler; record what was done."""
        blocks = _log_blocks(self.options, self.lockstep)
        done = self.dut.configure(self.scheduler, self.scenario, blob, blocks, self._on_log)
        for note in done.notes:
            self.notes.append(note)
            self.rec.put(self.rec.recorder.event, 0, "bench", note, "WARNING")
        info = self.dut.info
        self.rec.put(self.rec.recorder.event, 0, "bench",
                     f"DUT {info.kind} {info.uri}: {info.firmware}; table {len(blob)} B accepted; "
                     + ", ".join(f"{n} = {v:g}" for n, v in done.params))

    def _on_log(self, block: str, dut_ms: int, values: Mapping[str, float]) -> None:
        with self._samples_lock:
            self._samples.append((block, dut_ms, values))

    # -- the loop ----------------------------------------------------------------------------------
    def run(self) -> None:
        sc, window_s = self.scenario, self.options.window_s
        steps = max(1, math.ceil(sc.duration_s / window_s - 1e-9))
        self.record_truth(0.0)
        for k in range(1, steps + 1):
            t_end = min(sc.duration_s, k * window_s)
            self.before_window(self.t_s)
            frames = self.world.advance(t_end)
            ideal = None
            if sc.dut.positioning == "ideal":
                pos, vel = self.plant.state(self.t_s)
                ideal = ((pos[0], pos[1], pos[2]), (vel[0], vel[1], vel[2]))
            window = self.scheduler.window(t_end, frames, ideal, self.bodies(t_end))
            injected = self.rec.recorder.injected
            started = time.perf_counter()
            for r in frames:
                injected(_ns(r.t_s), r.receiver, r.sender, r.rx_ticks, r.frame)
            self.rec.queued(len(frames), started)
            self.after_window(window)
            if self.options.on_window is not None:
                self.options.on_window(t_end, self.dut)
            if self.options.on_world is not None:
                self.options.on_world(t_end, self.world)
            if self.options.progress is not None:
                self.options.progress(t_end, sc.duration_s)
        if isinstance(self.scheduler, RealtimeScheduler):
            self.record_problems(self.scheduler.finish())
        self.record_health(force=True)

    def bodies(self, t_end_s: float) -> list[BodyState]:
        """The DUT's body states for the window ending at ``t_end_s``, predicted by the plant (none
        unless the DUT takes PLANT_STATE)."""
        return self._bodies.due(self.plant, t_end_s) if self.scheduler.plant_state else []

    def before_window(self, t_s: float) -> None:
        """Scenario events and the bench's own param changes due at the window start."""
        sc = self.scenario
        while self._events and self._events[0][0] <= t_s + 1e-9:
            at, text = self._events.pop(0)
            self.rec.put(self.rec.recorder.event, _ns(at), "scenario", text)
        if self._law_pending and t_s >= self._law_on_s - 1e-9:  # the law starts when the plant engages
            self._law_pending = False
            self.dut.set_param(ENGAGE_PARAM, 1)
            self.rec.put(self.rec.recorder.event, _ns(t_s), "bench", f"{ENGAGE_PARAM} = 1 (engage)")
        if not self._missing_done and sc.dut.missing_from_s is not None and sc.dut.missing_agent is not None \
                and t_s >= sc.dut.missing_from_s - 1e-9:
            self._missing_done = True
            self.dut.set_param("fc.missingDrone", sc.dut.missing_agent)
            self.rec.put(self.rec.recorder.event, _ns(t_s), "bench",
                         f"fc.missingDrone = {sc.dut.missing_agent} ({sc.agent_name(sc.dut.missing_agent)})")

    def after_window(self, window: Window) -> None:
        t_end = window.t_end_s
        t_ns = _ns(t_end)
        recorder = self.rec.recorder
        for event in window.events:
            if isinstance(event, lf.Setpoint):
                self.plant.apply(t_end, event)
                position = event.v if event.kind == lf.SetpointKind.POSITION else (0.0, 0.0, event.z_hold_m)
                velocity = event.v if event.kind == lf.SetpointKind.VELOCITY else (0.0, 0.0, 0.0)
                self.rec.put(recorder.setpoint, t_ns, seq=event.sp_seq, dut_time_us=event.t_us,
                             mode=int(event.kind), x=position[0], y=position[1], z=position[2],
                             vx=velocity[0], vy=velocity[1], vz=velocity[2])
            elif isinstance(event, lf.UwbTx):
                tx_ns = max(0, (event.t_us - self.scheduler.t0_us) * 1000)
                self.world.inject_tx(tx_ns * 1e-9, self.world.dut_name, event.frame)
                self.rec.put(recorder.dut_p2p, tx_ns, self.world.dut_name, event.tx_ticks, event.frame)
        with self._samples_lock:
            samples, self._samples = self._samples, []
        for block, dut_ms, values in samples:
            self.rec.put(recorder.log_sample, t_ns, block, dut_ms, values)
            self.plant.estimate(t_end, self.scheduler.bench_s(dut_ms * 1000), values)
        self.plant.commit(t_end)
        self.t_s = t_end
        self.record_problems(window)
        while self._next_truth <= t_end + 1e-9:
            self.record_truth(self._next_truth)
            self._next_truth += TRUTH_PERIOD_S
        self.record_health()

    def record_truth(self, t_s: float) -> None:
        agents = self.world.agent_positions()
        dut = self.world.dut_name
        own = self.plant.position(t_s)
        record, t_ns = self.rec.recorder.truth, _ns(t_s)
        started = time.perf_counter()
        for agent, xyz in agents.items():
            record(t_ns, agent, own if agent == dut else xyz)
        self.rec.queued(len(agents), started)

    def record_problems(self, window: Window) -> None:
        for problem in window.problems:
            self.problems.append(f"t = {window.t_end_s:.3f} s: {problem}")
            self.rec.put(self.rec.recorder.event, _ns(window.t_end_s), "bench", problem, "WARNING")
        if window.problems:
            self.record_health(force=True, note="; ".join(window.problems))

    def record_health(self, force: bool = False, note: str = "") -> None:
        if not force and self.t_s < self._next_health - 1e-9:
            return
        self._next_health = self.t_s + HEALTH_PERIOD_S
        h = self.scheduler.health
        late = self.world.stats.late_injections
        self.rec.put(self.rec.recorder.health, _ns(self.t_s), windows=h.windows, acks_late=h.acks_late,
                     acks_lost=h.acks_lost, send_jitter_us_max=h.send_jitter_us_max,
                     fell_behind=bool(note) or h.acks_lost > 0,
                     note=note or f"link problems {h.problems}; DUT frames injected late {late}")


def event_text(scenario: Scenario, event: AgentEvent) -> str:
    """A scenario event as ``/events`` shows it: ``drift 0x20 at [0.1, 0.0, 0.0] m/s``, ``silent 0x21``."""
    drift = f" at {list(event.velocity)} m/s" if event.kind == "drift" else ""
    return f"{event.kind} {scenario.agent_name(event.agent)}{drift}"


def scenario_text(name_or_path: str | Path) -> str:
    """The text of the scenario file ``load_scenario(name_or_path)`` reads (a name resolves against
    the project's fixtures, a path against the current directory), for the recording."""
    return fixture_path("scenarios", name_or_path)[0].read_text(encoding="utf-8")


def provenance(scenario: Scenario, seed: int, info: DutInfo) -> dict[str, str]:
    """The recording's ``provenance`` of a run of ``scenario`` with ``seed`` on the DUT ``info``."""
    return {
        "scenario": scenario.name,
        "variant": scenario.variant or "base",
        "seed": str(seed),
        "dut": info.kind,
        "dut_uri": info.uri,
        "dut_agent": scenario.dut.name,
        "firmware": info.firmware,
        "bench_version": f"cf-uwb-hil {importlib.metadata.version('cf-uwb-hil')}",
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds").replace("+00:00", "Z"),
    }


def formation_targets(scenario: Scenario) -> dict[str, list[float]]:
    """Each agent's target position (the recording's ``formation`` metadata)."""
    targets = scenario.formation.targets()
    return {scenario.agent_name(i): [float(v) for v in target] for i, target in enumerate(targets)}


class _LibraryLog(logging.Handler):
    """The DUT library's (cflib's) warnings during a run, one line each: its link-error warning
    carries a whole traceback, which would otherwise reach stderr through logging's last resort."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.lines: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        try:
            text = record.getMessage()
        except (TypeError, ValueError):  # a malformed format: its raw message
            text = str(record.msg)
        parts = [line.strip() for line in text.splitlines()
                 if line.strip() and not line[0].isspace() and not line.startswith("Traceback")]
        line = f"{record.name}: {': '.join(parts[:2])}"
        if line not in self.lines:
            self.lines.append(line)


@contextlib.contextmanager
def _library_log() -> Iterator[_LibraryLog]:
    """Collect cflib's warnings in a ``_LibraryLog`` while the block runs."""
    logger = logging.getLogger("cflib")
    handler = _LibraryLog()
    logger.addHandler(handler)
    try:
        yield handler
    finally:
        logger.removeHandler(handler)


def _judge(rec: _Recording, budgets: Sequence[Budget], t_ns: int) -> list[BudgetResult]:
    """Judge the budgets on everything recorded so far (read from the flushed ``.part`` file) and
    write the results into the same recording."""
    recorder = rec.recorder
    recorder.flush()
    if not recorder.wait_flushed(rec.messages, timeout_s=60.0):
        raise RuntimeError(f"{recorder.path}: the recorder did not flush {rec.messages} messages")
    results = evaluate(Recording.open_flushed(part_path(recorder.path)), budgets)
    record_results(recorder, t_ns, results)
    return results


def run_scenario(name: str, variant: str | None, options: RunOptions) -> RunResult:
    """Run one variant of a scenario through the live DUT of ``options.dut``."""
    kind = live_kind(options.dut)
    scenario, budgets, blob = prepare(name, variant, options.budget_dir, options.seed, kind.features)
    scenario = _with_duration(scenario, options.duration_s)
    seed = scenario.seed if options.seed is None else options.seed
    dut_tx_hz = scenario.p2p.rate_hz if scenario.p2p.policy == "rate" else capacity.THESIS_P2P_HZ
    lockstep = "lockstep" in kind.features
    blocks = _log_blocks(options, lockstep)
    log_hz = sum(1000.0 / period for period, _ in blocks.values())
    need = capacity.needed(scenario, kind.link, options.window_s if lockstep else None, log_hz, dut_tx_hz)
    capacity.check(need)
    options.record_dir.mkdir(parents=True, exist_ok=True)
    path = recording_path(scenario.name, scenario.variant, options)
    failure: str | None = None
    results: list[BudgetResult] = []
    started = time.perf_counter()
    setup = DutSetup(scenario.dut.radio_id, seed, options.record_dir / ".cflib-cache", options.sitl_binary)
    with _library_log() as library, kind.open(options.dut, setup) as dut:
        clock = RunClock.start("virtual" if lockstep else "host")
        with Recorder(path, provenance(scenario, seed, dut.info), clock, overwrite=options.overwrite,
                      tap=options.live) as recorder:
            rec = _Recording(recorder)
            recorder.formation(formation_targets(scenario))
            recorder.scenario(scenario_text(name))
            periods = ", ".join(f"{block} {period}" for block, (period, _) in blocks.items())
            bench = {"window_s": repr(options.window_s), "truth_period_s": repr(TRUTH_PERIOD_S),
                     "log_periods_ms": periods, "link_budget": need.describe()}
            if options.duration_s is not None:
                bench["duration_s"] = repr(scenario.duration_s)
            recorder.metadata("bench", bench)
            loop = _Loop(scenario, dut, rec, options)
            try:
                loop.configure(blob)
                loop.run()
            except DutLinkLostError as lost:
                failure = str(DutLinkLostError(max(lost.t_s, loop.t_s), lost.reason))
                rec.put(recorder.event, _ns(loop.t_s), "bench", failure, "ERROR")
            except BaseException as error:  # Ctrl-C, SIGTERM, a bench error: the run record says so
                with contextlib.suppress(RecorderError):
                    recorder.run_end(covered_s=loop.t_s, duration_s=scenario.duration_s,
                                     end=end_reason(error))
                raise
            rec.put(recorder.run_end, covered_s=loop.t_s, duration_s=scenario.duration_s,
                    end=failure or RUN_COMPLETED)
            if failure is None:
                # cflib's link teardown idles on its threads' 1 s timeouts: judge the budgets meanwhile.
                closing = threading.Thread(target=dut.close, name="close DUT")
                closing.start()
                try:
                    results = _judge(rec, budgets, _ns(loop.t_s))
                finally:
                    closing.join()
    host_s = time.perf_counter() - started
    result = RunResult(scenario.name, scenario.variant, path, results, failure, loop.t_s, host_s,
                       rec.host_s, recorder.stats.writer_cpu_s, loop.problems, loop.notes + library.lines,
                       world_stats=copy.deepcopy(loop.world.stats),
                       over_seeds=[b for b in budgets if b.over_seeds is not None])
    if options.report and failure is None:
        result.report = build_report(path, path.with_suffix(""), options.budget_dir)
    return result


def summary(result: RunResult) -> str:
    """What the terminal shows after a run: the budget table and the figures of the run."""
    lines = [f"{result.label}: {result.virtual_s:g} s of virtual time in {result.host_s:.1f} s of host time "
             f"(real-time factor {result.real_time_factor:.1f}x), recorded to {result.path}"]
    lines += [f"  note: {n}" for n in result.notes]
    lines += [f"  link problem: {p}" for p in result.problems]
    if result.failure:
        lines.append(f"  FAILED: {result.failure}")
    elif not result.results and not result.over_seeds:
        lines.append(f"  no budget applies to {result.label}: nothing was judged (budgets are in "
                     "fixtures/budgets/*.toml)")
    if result.results:
        lines.append(format_table(result.results))
    variant = f" --variant {result.variant}" if result.variant else ""
    lines += [f"  not judged on a single run: {b.name} ({b.over_seeds.describe()}; "
              f"hil sweep {result.scenario}{variant} --seeds {b.over_seeds.seeds})"
              for b in result.over_seeds if b.over_seeds is not None]
    return "\n".join(lines)


__all__ = ["LOG_BLOCKS", "SCENARIO_DIR", "TRUTH_PERIOD_S", "WINDOW_S", "RunOptions", "RunResult",
           "event_text", "formation_targets", "judged_runs", "prepare", "provenance", "recording_name",
           "recording_path", "run_label", "run_scenario", "scenario_text", "summary"]

# SPDX-License-Identifier: GPL-3.0-or-later
"""The ``hil`` command: run, sweep, record, profile, replay, report, budgets, recover, sitl, list,
linkbudget, channel-report, thesis-table."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import importlib.metadata
import importlib.resources
import math
import re
import sys
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from emulator.errors import FixtureError
from emulator.flight import PLANT_KINDS
from emulator.scenario import load_scenario
from hil.budgets.evaluate import budgets_for
from hil.budgets.spec import DEFAULT_BUDGET_DIR, applicable, load_budget_dir
from hil.budgets.table import format_table
from hil.channel_report import format_report, report
from hil.dut.base import DutError, LiveKind
from hil.dut.registry import KINDS, NONE, SITL, resolve
from hil.dut.replay import ReplayDut
from hil.dut.sitl import BINARY, REPO, build_id, check_binary
from hil.dut.world_only import run_world_only
from hil.link import capacity
from hil.link.capacity import LinkCapacityError
from hil.link.formation_table import TableError
from hil.live import DEFAULT_HOST, DEFAULT_PORT, LivePublisher, is_loopback
from hil.profile import MEASURE_S, PIL_SHIFT, WARMUP_S, ProfileError, ProfileOptions, run_profile
from hil.recording import Recording, RecordingError, install_sigterm_handler
from hil.recording.mcapfile import RecordingExistsError
from hil.recording.recover import NothingRecoveredError, recover
from hil.recording.trim import trim
from hil.report.build import build_report
from hil.runner import (
    SCENARIO_DIR,
    WINDOW_S,
    RunOptions,
    bench_log_blocks,
    judged_runs,
    prepare,
    recording_name,
    recording_path,
    run_scenario,
    summary,
)
from hil.sweep import Replay, SweepOptions, format_sweep, run_sweep, thesis

PROGRESS_PERIOD_S = 5.0
"""Without a terminal, a progress line every this many seconds of run time (logs of long runs)."""


def progress(t: float, total: float) -> None:
    """The progress the commands show on stderr while a run (or a sweep of runs) goes on: a bar on
    a terminal, else a line every PROGRESS_PERIOD_S."""
    if sys.stderr.isatty():
        width = 30
        done = int(width * t / total)
        sys.stderr.write(f"\r  [{'#' * done}{'.' * (width - done)}] {t:6.1f} / {total:g} s")
        if t >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()
    elif math.isclose(t % PROGRESS_PERIOD_S, 0.0, abs_tol=1e-6) or t >= total:
        sys.stderr.write(f"  t = {t:g} / {total:g} s\n")
        sys.stderr.flush()


def _variants(scenario: str, variant: str | None) -> list[str | None]:
    base = load_scenario(scenario)
    return [variant] if variant else [*base.variants] or [None]


def _sitl_binary(args: argparse.Namespace, dut: str | None = None) -> Path | None:
    """``--sitl-binary``, checked (an executable file, ``--dut sitl``) before anything starts; ``dut``
    for a command that has no ``--dut`` (``hil profile`` runs on SITL only)."""
    kind = resolve(dut if dut is not None else args.dut).name
    return None if args.sitl_binary is None else check_binary(Path(args.sitl_binary), kind)


def _refused(error: RecordingExistsError) -> int:
    hint = "; pass --overwrite to replace it" if error.finished else ""
    print(f"hil run: {error}{hint}", file=sys.stderr)
    return 2


def _cmd_run(args: argparse.Namespace) -> int:
    variants = _variants(args.scenario, args.variant)
    sitl_binary = _sitl_binary(args)
    checked = RunOptions(record_dir=Path(args.record_dir), overwrite=args.overwrite)
    if resolve(args.dut) is NONE:
        print("DUT: none. The emulated world (anchors, neighbours, channel) runs alone; no budget is "
              "evaluated.")
        scenarios = [load_scenario(args.scenario, variant) for variant in variants]
        try:
            for scenario in scenarios:  # refused before the first run starts, as below
                recording_path(scenario.name, scenario.variant, checked)
        except RecordingExistsError as error:
            return _refused(error)
        live = _live_view(args)
        with live or contextlib.nullcontext():
            for scenario in scenarios:
                path = recording_path(scenario.name, scenario.variant, checked)
                run = run_world_only(args.scenario, scenario, args.seed, path, progress,
                                     None if live is None else live.tap, args.overwrite)
                print(run.summary)
        if live is not None:
            print(f"live view: {live.stats.describe()}")
        return 0
    budget_dir = Path(args.budget_dir)
    try:
        for variant in variants:  # every input is checked before the first run starts
            scenario, _, _ = prepare(args.scenario, variant, budget_dir, args.seed)
            recording_path(scenario.name, scenario.variant, checked)
    except RecordingExistsError as error:
        return _refused(error)
    live = _live_view(args)
    install_sigterm_handler()
    options = RunOptions(dut=args.dut, record_dir=Path(args.record_dir), seed=args.seed,
                         budget_dir=budget_dir, report=not args.no_report, progress=progress,
                         live=None if live is None else live.tap, sitl_binary=sitl_binary,
                         overwrite=args.overwrite)
    worst = 0
    with live or contextlib.nullcontext():
        for variant in variants:
            try:
                result = run_scenario(args.scenario, variant, options)
            except KeyboardInterrupt:
                scenario, _, _ = prepare(args.scenario, variant, budget_dir, args.seed)
                path = options.record_dir / f"{recording_name(scenario.name, scenario.variant)}.mcap"
                kept = (f"its recording {path} is finished with an ERROR event saying so" if path.exists()
                        else "it had not started recording")
                label = f"{scenario.name}/{scenario.variant or 'base'}"
                print(f"\nhil run: interrupted by Ctrl-C during {label}; {kept}", file=sys.stderr)
                return 130
            print(summary(result), flush=True)
            if result.failure or result.verdict_failures():
                worst = 1
    if live is not None:
        print(f"live view: {live.stats.describe()}")
    return worst


def _live_view(args: argparse.Namespace) -> LivePublisher | None:
    """The live view of ``hil run --live`` (None without --live), its address printed."""
    if not args.live:
        return None
    host = args.live_host
    if not is_loopback(host):
        print(f"hil run: warning: --live-host {host}: the live view is open to every machine that can "
              "reach this one (no authentication, no encryption)", file=sys.stderr)
    live = LivePublisher(host, args.live_port)
    print(f"live view: {live.url} (Foxglove: Open connection, Foxglove WebSocket)", flush=True)
    return live


def _cmd_sweep(args: argparse.Namespace) -> int:
    sitl_binary = _sitl_binary(args)
    options = SweepOptions(seeds=args.seeds, first_seed=args.first_seed, jobs=args.jobs, ray=args.ray,
                           keep_worst=args.keep_worst, record_dir=Path(args.record_dir), dut=args.dut,
                           budget_dir=Path(args.budget_dir), sitl_binary=sitl_binary,
                           progress=lambda line: print(line, file=sys.stderr, flush=True))
    result = run_sweep(args.scenario, args.variant, options)
    print(format_sweep(result, Replay(args.scenario, args.dut, Path(args.budget_dir), sitl_binary)))
    return 1 if result.failures() else 0


RECORD_TOPICS = ("/dut/log/*", "/dut/setpoint", "/bench/health", "/events", "/budgets")
"""What the committed recordings keep over the whole run, with the DUT's truth: what the budgets read."""
TRIM_START_S = {"ral_drift": 30.0}
"""Scenarios whose committed recording starts later than 0 s to stay <= 1 MB: ral_drift's 60 s of
15k setpoints do not fit; from 30 s on it keeps the drift (37 s) and the whole RAL window, and the
common budgets are judged on 30-60 s (the ``trim`` metadata says so)."""
GOLDEN = ("afc_converge", None, 2.0)
"""The golden recording: the first seconds of this scenario with every topic (injected frame bytes,
DUT transmissions, setpoints), which tests/hil/test_golden_recordings.py regenerates."""


def _cmd_record(args: argparse.Namespace) -> int:
    out, work = Path(args.out), Path(args.work)
    sitl_binary = _sitl_binary(args)
    scenarios = args.scenarios or list(judged_runs())
    runs = [(name, variant) for name in scenarios for variant in _variants(name, None)]
    for name, variant in runs:
        prepare(name, variant, DEFAULT_BUDGET_DIR)
    install_sigterm_handler()
    # --work holds the full recordings only until they are trimmed: each `make record` replaces them
    options = RunOptions(dut=args.dut, record_dir=work, report=False, progress=progress, overwrite=True,
                         sitl_binary=sitl_binary)
    out.mkdir(parents=True, exist_ok=True)
    worst = 0
    for name, variant in runs:
        try:
            result = run_scenario(name, variant, options)
        except KeyboardInterrupt:
            print(f"\nhil record: interrupted by Ctrl-C during {name}/{variant or 'base'}; {out} keeps the "
                  "recordings trimmed before it", file=sys.stderr)
            return 130
        print(summary(result), flush=True)
        if result.failure:
            worst = 1
            continue
        topics = (f"/truth/{load_scenario(name, variant).dut.name}", *RECORD_TOPICS)
        start = TRIM_START_S.get(name, 0.0)
        written = [trim(result.path, out / result.path.name, start_s=start, topics=topics, overwrite=True)]
        if (name, variant) == GOLDEN[:2] and resolve(args.dut) is SITL:  # the golden test re-runs a SITL run
            golden = out / f"golden_{result.path.name}"
            written.append(trim(result.path, golden, end_s=GOLDEN[2], overwrite=True))
        for kept in written:
            print(f"  -> {kept.path}: {kept.messages} messages, {kept.size_bytes / 1e6:.2f} MB", flush=True)
    return worst


def _cmd_profile(args: argparse.Namespace) -> int:
    options = ProfileOptions(Path(args.out), args.duration, args.jobs, args.drones, args.mode, args.anchors,
                             args.policy, args.pil_shift, _sitl_binary(args, "sitl"))
    try:
        result = run_profile(options, progress)
    except ProfileError as error:
        print(f"hil profile: {error}", file=sys.stderr)
        return 2
    print(result.tables)
    for path in result.written:
        print(f"  -> {path}")
    for failure in result.failures:
        print(f"  FAILED: {failure}")
    return 1 if result.failures else 0


def _print_completion(recording: Recording) -> None:
    """How the recorded run ended, and every ERROR event it logged, one line each."""
    done = recording.completion
    print(f"  {done.describe()}")
    for event in done.errors:
        print(f"  {event.level} at t = {event.t_s:.3f} s ({event.name}): {event.message}")


def _cmd_budgets(args: argparse.Namespace) -> int:
    worst = 0
    for path in args.recordings:
        replay = ReplayDut(Path(path))
        results = replay.judge(budgets_for(replay.recording, args.budget_dir))
        print(f"{path}:")
        _print_completion(replay.recording)
        if not results:
            prov = replay.recording.provenance
            print(f"  no budget of {args.budget_dir} applies to {prov['scenario']}/{prov['variant']}: "
                  "nothing was judged")
            worst = 1
            continue
        print(format_table(results))
        if any(r.verdict != "PASS" for r in results) or not replay.recording.completion.completed:
            worst = 1
    return worst


def _cmd_report(args: argparse.Namespace) -> int:
    out = Path(args.out) if args.out else Path(args.recording).with_suffix("")
    recording = Recording.open(args.recording)
    print(f"{args.recording}:")
    _print_completion(recording)
    for written in build_report(args.recording, out):
        print(written)
    return 0 if recording.completion.completed else 1


def _cmd_recover(args: argparse.Namespace) -> int:
    try:
        report = recover(args.file, args.out, overwrite=args.overwrite)
    except RecordingExistsError as error:
        print(f"hil recover: {error}: pass --overwrite to replace it, or --out to write elsewhere",
              file=sys.stderr)
        return 2
    except NothingRecoveredError as error:
        print(f"hil recover: {error}", file=sys.stderr)
        return 1
    print(report.summary())
    return 0


LIST_WIDTH = 110
"""Lines of ``hil list`` wrap at this width."""


def _cmd_sitl(args: argparse.Namespace) -> int:
    # Imported here: hil.standalone needs Bitcraze's bindings (make cffirmware), no other command does.
    from hil.standalone.run import StandaloneOptions, main  # noqa: PLC0415

    binary = None if args.sitl_binary is None else check_binary(Path(args.sitl_binary), "sitl")
    if not is_loopback(args.host):
        print(f"hil sitl: listening on {args.host}: any machine that reaches it can fly the simulated "
              "Crazyflie", file=sys.stderr)
    return main(StandaloneOptions(args.scenario, args.variant, args.port, args.seed, args.duration, binary,
                                  host=args.host, plant=args.plant))


def _cmd_list(args: argparse.Namespace) -> int:
    budgets = load_budget_dir(args.budget_dir)
    lines = [f"Scenarios ({SCENARIO_DIR.parent.name}/{SCENARIO_DIR.name}/*.toml; hil run <name> "
             "[--variant <variant>]), each run with the budgets that judge it:"]
    for path in sorted(SCENARIO_DIR.glob("*.toml")):
        base = load_scenario(path.stem)
        lines.append(f"  {base.name}: {base.description}")
        judged: dict[tuple[str, ...], list[str]] = {}  # variants grouped by the budgets that judge them
        for variant in base.variants or ("base",):
            names = tuple(b.name for b in applicable(budgets, base.name, variant))
            judged.setdefault(names, []).append(variant)
        for names, variants in judged.items():
            runs = f"variants {', '.join(variants)}" if base.variants else "no variants"
            judges = ", ".join(names) if names else "none (no budget judges these runs)"
            lines += textwrap.wrap(runs, LIST_WIDTH, initial_indent="    ", subsequent_indent="      ")
            lines += textwrap.wrap(f"budgets: {judges}", LIST_WIDTH, initial_indent="      ",
                                   subsequent_indent="        ")
    lines.append("DUT kinds (hil run --dut <spec>):")
    lines += [f"  {kind.summary}" for kind in KINDS]
    print("\n".join(lines))
    return 0


def _cmd_linkbudget(args: argparse.Namespace) -> int:
    """The need of each variant per link, in link-frame versions 2 and 3, against each link's capacity."""
    log_hz = {lockstep: sum(1000.0 / period for period, _ in bench_log_blocks(lockstep).values())
              for lockstep in (True, False)}
    links: dict[str, tuple[capacity.Link, bool]] = {}
    for kind in KINDS:
        if isinstance(kind, LiveKind):
            link = kind.link
            lockstep = "lockstep" in kind.features or links.get(link.name, (link, False))[1]
            links[link.name] = (link, lockstep)
    head = (f"{'link':<8} {'timing':<9} {'frames':<6} {'down/s':>7} {'up/s':>6} {'total/s':>8} "
            f"{'B down/s':>9} {'B up/s':>7} {'carries':>8}  fits")
    for variant in _variants(args.scenario, args.variant):
        sc = load_scenario(args.scenario, variant)
        n, p2p_hz = len(sc.anchors.anchors), capacity.dut_tx_hz(sc)
        print(f"{sc.name}{f' ({variant})' if variant else ''}: {n} anchors, {len(sc.emulated)} emulated "
              f"neighbours' P2P at {p2p_hz:g} Hz, "
              f"DUT mode {sc.dut.mode}; {log_hz[True]:g} log samples/s in lockstep, "
              f"{log_hz[False]:g} in real time; packets and payload bytes per second")
        print(head)
        for link, lockstep in links.values():
            for version in (2, 3):
                need = capacity.needed(sc, link, WINDOW_S if lockstep else None, log_hz[lockstep], p2p_hz,
                                       version)
                fits = {None: "not judged", True: "yes", False: "NO"}[need.fits]
                have = "-" if link.capacity is None else f"{link.capacity:.0f}"
                print(f"{link.name:<8} {'lockstep' if lockstep else 'real time':<9} {f'v{version}':<6} "
                      f"{need.down:7.0f} {need.up:6.0f} {need.total:8.0f} {need.bytes_down:9.0f} "
                      f"{need.bytes_up:7.0f} {have:>8}  {fits}")
        default = ", ".join(f"{link.name} v{capacity.link_version(link)}" for link, _ in links.values())
        print(f"  (the bench speaks: {default}; v3 needs a DUT that announces COMPACT)")
    return 0


def _cmd_channel_report(args: argparse.Namespace) -> int:
    """The channel's statistics beside the published LPS figures (hil.channel_report); 1 if any is outside."""
    worst = 0
    for variant in _variants(args.scenario, args.variant):
        scenario = load_scenario(args.scenario, variant)
        if args.seed is not None:
            scenario = dataclasses.replace(scenario, seed=args.seed)
        rows = report(scenario, args.seconds, anchors_only=args.anchors_only)
        print(format_report(scenario, rows, args.seconds, args.anchors_only))
        worst = max(worst, 0 if all(r.ok for r in rows) else 1)
    return worst


def _cmd_thesis_table(args: argparse.Namespace) -> int:
    """The thesis's experiments beside the bench's (hil.sweep.thesis); with --run, their sweeps first."""
    rows = thesis.load_rows()
    thesis.check_rows(rows, load_budget_dir(DEFAULT_BUDGET_DIR))
    directory = Path(args.sweep_dir)
    if args.run:
        for scenario, variant in thesis.runs(rows):
            options = SweepOptions(seeds=args.seeds, jobs=args.jobs, ray=args.ray, keep_worst=0,
                                   record_dir=directory,
                                   progress=lambda line: print(line, file=sys.stderr, flush=True))
            result = run_sweep(scenario, variant, options)
            print(format_sweep(result, Replay(scenario, "sitl", DEFAULT_BUDGET_DIR, None)), file=sys.stderr)
    table = thesis.format_table(rows, directory)
    print(table)
    if args.write:
        target = Path(args.write)
        target.write_text(thesis.replace_block(target.read_text(encoding="utf-8"), table), encoding="utf-8")
        print(f"thesis table written into {target}", file=sys.stderr)
    return 0


PIN_FILE = "crazyflie_firmware.commit"
"""The pinned crazyflie-firmware commit, beside this module (firmware/crazyflie_firmware.mk reads it too)."""


def pinned_crazyflie_firmware() -> str:
    """The crazyflie-firmware commit the bench is pinned to (hil/crazyflie_firmware.commit)."""
    text = importlib.resources.files("hil").joinpath(PIN_FILE).read_text(encoding="utf-8")
    lines = [line.strip() for line in text.splitlines() if line.strip() and not line.startswith("#")]
    if len(lines) != 1 or re.fullmatch(r"[0-9a-f]{40}", lines[0]) is None:
        raise FixtureError(f"hil/{PIN_FILE}", "file", "must hold one 40-digit commit besides its comments")
    return lines[0]


def versions() -> str:
    """What ``hil --version`` prints: the bench, its cf-sitl build and the pinned crazyflie-firmware."""
    binary = REPO / BINARY
    sitl = f"{build_id(binary)} ({BINARY})" if binary.is_file() else f"not built (make {BINARY})"
    return "\n".join((f"hil (cf-uwb-hil) {importlib.metadata.version('cf-uwb-hil')}",
                      f"firmware: {sitl}",
                      f"crazyflie-firmware: {pinned_crazyflie_firmware()} (pinned)"))


class _Version(argparse.Action):
    """``--version``: computed when asked for (it reads the cf-sitl binary), then exit."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        print(versions())
        parser.exit()


def _scenario_arguments(parser: argparse.ArgumentParser, variant_help: str) -> None:
    """The scenario positional and ``--variant`` of the commands that take a scenario."""
    parser.add_argument("scenario", help="scenario name (fixtures/scenarios/<name>.toml) or path")
    parser.add_argument("--variant", help=variant_help)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``hil``."""
    parser = argparse.ArgumentParser(prog="hil", description=__doc__)
    parser.add_argument("--version", action=_Version, nargs=0,
                        help="show the bench's version, its cf-sitl build and the pinned crazyflie-firmware")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a scenario (every variant unless --variant is given)")
    _scenario_arguments(run, "run only this variant")
    run.add_argument("--dut", default="sitl", help="sitl (default), a cflib URI, or none (world only)")
    run.add_argument("--seed", type=int, help="override the scenario's seed")
    run.add_argument("--record-dir", default="out/recordings", help="recordings directory")
    run.add_argument("--budget-dir", default=str(DEFAULT_BUDGET_DIR), help="budget TOML directory")
    run.add_argument("--no-report", action="store_true", help="do not write the plots and tables")
    run.add_argument("--overwrite", action="store_true", help="replace finished recordings of the same name")
    run.add_argument("--live", action="store_true",
                     help="stream the run to Foxglove (WebSocket) as it happens, with the recording's topics")
    run.add_argument("--live-host", default=DEFAULT_HOST,
                     help=f"address the live view listens on (default {DEFAULT_HOST}: this machine only)")
    run.add_argument("--live-port", type=int, default=DEFAULT_PORT,
                     help=f"port of the live view (default {DEFAULT_PORT}, Foxglove's)")
    run.add_argument("--sitl-binary", help="with --dut sitl: run this cf-sitl build instead of the bench's")
    run.set_defaults(func=_cmd_run)

    sweep = sub.add_parser("sweep", help="run a scenario over N seeds: each budget's median, p95 and worst "
                                         "seed; statistical budgets judged")
    _scenario_arguments(sweep, "only this variant (default: every one)")
    sweep.add_argument("--seeds", type=int,
                       help="how many seeds (default: the most any statistical budget of the runs needs)")
    sweep.add_argument("--first-seed", type=int,
                       help="first seed, the others follow it (default: the scenario's)")
    sweep.add_argument("--jobs", type=int, help="runs at once (default: every local core; Ray: its CPUs)")
    sweep.add_argument("--ray", metavar="ADDRESS|local",
                       help="run the seeds as Ray tasks on this cluster; local starts one on this machine")
    sweep.add_argument("--keep-worst", type=int, default=1,
                       help="keep the recordings of the K worst seeds of each budget (default 1)")
    sweep.add_argument("--record-dir", default="out/sweep", help="kept recordings and <run>_sweep.json")
    sweep.add_argument("--dut", default="sitl", help="sitl (default: a cf-sitl per run), or one device, run "
                                                     "seed after seed")
    sweep.add_argument("--budget-dir", default=str(DEFAULT_BUDGET_DIR), help="budget TOML directory")
    sweep.add_argument("--sitl-binary", help="with --dut sitl: run this cf-sitl build instead of the bench's")
    sweep.set_defaults(func=_cmd_sweep)

    record = sub.add_parser("record", help="run the scenarios on a DUT (default SITL), trim the recordings")
    record.add_argument("scenarios", nargs="*", help="scenario names (default: every one with a budget file)")
    record.add_argument("--dut", default="sitl", help="sitl (default) or a cflib URI of a real Crazyflie")
    record.add_argument("--out", default="recordings", help="trimmed recordings (default recordings/)")
    record.add_argument("--work", default="out/recordings/full", help="full recordings")
    record.add_argument("--sitl-binary",
                        help="with --dut sitl: run this cf-sitl build instead of the bench's")
    record.set_defaults(func=_cmd_record)

    prof = sub.add_parser("profile", help="control/UWB rate sweep on SITL (thesis Fig. 3.10) and CPU load")
    prof.add_argument("--out", default="out/profile", help="output directory (default out/profile)")
    prof.add_argument("--sitl-binary", help="profile this cf-sitl build instead of the bench's")
    prof.add_argument("--duration", type=float, default=MEASURE_S,
                      help=f"virtual seconds measured per cell after the {WARMUP_S:g} s warm-up")
    prof.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    prof.add_argument("--drones", type=int, nargs="+", choices=(1, 2, 4, 5), help="only these swarm sizes")
    prof.add_argument("--mode", nargs="+", choices=("hybrid", "p2p"), help="only these DUT modes")
    prof.add_argument("--anchors", type=int, nargs="+", choices=(4, 8), help="only these anchor counts")
    prof.add_argument("--policy", nargs="+", choices=("rate", "thesis"), help="only these P2P TX policies")
    prof.add_argument("--pil-shift", type=int, default=PIL_SHIFT, help="-icount shift the PIL harness was "
                                                                       "built for (pil.mk PIL_ICOUNT_SHIFT)")
    prof.set_defaults(func=_cmd_profile)

    budgets = sub.add_parser("budgets", help="evaluate the budgets on recordings (replay)")
    budgets.add_argument("recordings", nargs="+", help="MCAP files")
    budgets.add_argument("--budget-dir", default=str(DEFAULT_BUDGET_DIR), help="budget TOML directory")
    budgets.set_defaults(func=_cmd_budgets)
    replay = sub.add_parser("replay", help="re-evaluate a recording with the budgets (replay DUT)")
    replay.add_argument("recordings", nargs="+", help="MCAP files")
    replay.add_argument("--budget-dir", default=str(DEFAULT_BUDGET_DIR), help="budget TOML directory")
    replay.set_defaults(func=_cmd_budgets)

    report = sub.add_parser("report", help="plots and RMSE tables of a recording")
    report.add_argument("recording", help="MCAP file")
    report.add_argument("--out", help="output directory (default: next to the recording)")
    report.set_defaults(func=_cmd_report)

    rec = sub.add_parser("recover", help="restore a recording left behind by a killed run")
    rec.add_argument("file", help="the .mcap.part file")
    rec.add_argument("--out", help="output path (default: <name>.recovered.mcap)")
    rec.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    rec.set_defaults(func=_cmd_recover)

    budget = sub.add_parser("linkbudget", help="the link need of a scenario per link, link frames v2 and v3")
    _scenario_arguments(budget, "only this variant")
    budget.set_defaults(func=_cmd_linkbudget)

    chan = sub.add_parser("channel-report", help="a scenario's channel (emulator only) beside the published "
                                                 "LPS statistics (docs/uwb_realism.md §2-5)")
    _scenario_arguments(chan, "only this variant")
    chan.add_argument("--seed", type=int, help="override the scenario's seed")
    chan.add_argument("--seconds", type=float, default=10.0, help="virtual seconds of each of the two runs")
    chan.add_argument("--anchors-only", action="store_true",
                      help="the neighbours' radios off: the published figures' tag among 8 anchors")
    chan.set_defaults(func=_cmd_channel_report)

    table = sub.add_parser("thesis-table", help="the thesis's experiments beside the bench's: median and p95 "
                                                "over seeds (fixtures/thesis/experiments.toml)")
    table.add_argument("--sweep-dir", default=str(thesis.SUMMARIES),
                       help=f"where the sweeps' <run>_sweep.json are (default {thesis.SUMMARIES})")
    table.add_argument("--run", action="store_true", help="run the rows' sweeps first (long: tens of runs)")
    table.add_argument("--seeds", type=int, default=20, help="with --run: seeds per run (default 20)")
    table.add_argument("--jobs", type=int, help="with --run: runs at once (default: every local core)")
    table.add_argument("--ray", metavar="ADDRESS|local", help="with --run: run the seeds on a Ray cluster")
    table.add_argument("--write", metavar="FILE",
                       help="replace the table between FILE's thesis-table markers (README.md)")
    table.set_defaults(func=_cmd_thesis_table)

    sitl = sub.add_parser("sitl", help="a simulated Crazyflie in real time (cf-sitl, world, plant) for cflib "
                                       "clients and cfclient on udp://127.0.0.1:<port>")
    sitl.add_argument("--scenario", default="lps_static",
                      help="the world: anchors and neighbours (default lps_static)")
    sitl.add_argument("--variant", help="a variant of the scenario")
    sitl.add_argument("--port", type=int, default=19850,
                      help="UDP port on 127.0.0.1 (default 19850; 0: any free)")
    sitl.add_argument("--host", default="127.0.0.1",
                      help="address to listen on (default 127.0.0.1: this machine only)")
    sitl.add_argument("--seed", type=int, help="override the scenario's seed")
    sitl.add_argument("--duration", type=float, help="stop after this many seconds (default: at Ctrl-C)")
    sitl.add_argument("--sitl-binary", help="run this cf-sitl build instead of the bench's")
    sitl.add_argument("--plant", choices=PLANT_KINDS, default="flying",
                      help="the bodies: flying (default: Crazyflie rigid bodies flown by Bitcraze's "
                           "controller) or ideal (the velocity tracker)")
    sitl.set_defaults(func=_cmd_sitl)

    listing = sub.add_parser("list", help="the scenarios (descriptions, variants, budgets) and the DUT kinds")
    listing.add_argument("--budget-dir", default=str(DEFAULT_BUDGET_DIR), help="budget TOML directory")
    listing.set_defaults(func=_cmd_list)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``hil`` console script."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (FixtureError, RecordingError, TableError, LinkCapacityError, DutError, OSError) as error:
        print(f"hil {args.command}: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

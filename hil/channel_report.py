# SPDX-License-Identifier: GPL-3.0-or-later
"""``hil channel-report``: what a scenario's channel gives a tag, beside the published LPS figures.

From the emulated world alone (no DUT): the DUT's receptions are fed to the reference TDoA engine
(:class:`emulator.tdoa_engine.TdoaEngine`, Bitcraze's ``tdoaEngine.c``) and every measurement is
compared with the true distance difference. Two runs of ``seconds`` each:

- *static*: the tag at the DUT's start, as the scenario places it: TDoA noise (robust sigma of each
  measurement about its anchor pair's median), the largest static per-pair offset, the gross share
  (errors above 1 m), the TDoA rate (measurements per second, ``tdoaEngine.stEst``);
- *flight*: the tag flies a level horizontal circle (radius 0.5 m, 0.5 m/s) around that start: the
  spread of the per-pair biases (standard deviation of each pair's median over 1 s windows).

Plus the clocks' largest drift, the share of collided frames some receiver still captured, and what
the tag receives in the static run: the P2P frames per second and the share of those sent to it that
it lost, and every frame it received per second (its UWB receive events, TDoA3 and P2P). Each
statistic is printed beside its published value and the source (docs/uwb_realism.md; the thesis's
Fig. 3.10 rates, which the thesis measured with its own P2P policy and three neighbours: compared
only for a scenario like that, ``[p2p] policy = "thesis"`` with three neighbours).
"""

from __future__ import annotations

import dataclasses
import math
import statistics
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass

from emulator.codecs import decode_frame
from emulator.codecs.tdoa3 import Tdoa3Packet
from emulator.scenario import Scenario
from emulator.tdoa_engine import TdoaEngine
from emulator.world import World
from hil.profile.rates import THESIS

GROSS_M = 1.0
"""An error above this is gross (docs/uwb_realism.md §2: "wrong by more than a metre")."""
SKIP_S = 1.0
"""The engine's first second (clock corrections and storage filling) is left out."""
CIRCLE_RADIUS_M = 0.5
CIRCLE_SPEED_MPS = 0.5
BIAS_WINDOW_S = 1.0
THESIS_P2P_HZ = THESIS["control_rate_hz"]["p2p", 4]
"""P2P frames received per second by a drone with 3 neighbours under the thesis's P2P policy (thesis
§3.6.2, Fig. 3.10: the p2p-mode control rate, which equals the P2P rate)."""
THESIS_UWB_HZ = THESIS["uwb_rx_hz"]["p2p", 4]
"""Every UWB frame received per second by that drone (thesis §3.6.2, Fig. 3.10, p2p mode)."""
THESIS_TOLERANCE = 0.3
"""The thesis's rates are single measurements given as approximations: +-30 %."""


@dataclass(frozen=True)
class Statistic:
    """One line of the report: the bench's value, the published one, and whether it agrees."""

    key: str
    label: str
    value: float
    unit: str
    published: str
    low: float
    high: float
    """The published range the value is checked against (inclusive)."""
    source: str

    @property
    def ok(self) -> bool:
        """The value lies in the published range."""
        return self.low <= self.value <= self.high


@dataclass
class _Run:
    errors: dict[tuple[int, int], list[tuple[float, float]]]
    """Per (Ar, An): (time, error in metres) of every measurement after SKIP_S."""
    measurements: int
    seconds: float
    at_tag: dict[str, dict[str, int]]
    """What reached the tag after SKIP_S, per frame kind: received and lost by cause (WorldStats.at)."""


def _counts(world: World) -> dict[str, dict[str, int]]:
    """The tag's reception counts so far, per frame kind (a copy)."""
    return {kind: dict(counts) for kind, counts in world.stats.at.get(world.dut_name, {}).items()}


def _feed(world: World, seconds: float, tag_at: Callable[[float], tuple[float, float, float]]) -> _Run:
    engine = TdoaEngine()
    anchors = {int(name[1:]): position for name, position in world.truth().anchors.items()}
    errors: dict[tuple[int, int], list[tuple[float, float]]] = defaultdict(list)
    receptions = world.advance(SKIP_S)
    before = _counts(world)
    receptions += world.advance(seconds)
    after = _counts(world)
    at_tag = {kind: {key: n - before.get(kind, {}).get(key, 0) for key, n in counts.items()}
              for kind, counts in after.items()}
    for reception in receptions:
        frame = decode_frame(reception.frame)
        measurement = engine.process_frame(reception.rx_ticks, frame, int(reception.t_s * 1000))
        if measurement is None or not isinstance(frame.body, Tdoa3Packet) or reception.t_s < SKIP_S:
            continue
        ar, an = measurement.anchor_ids
        tag = tag_at(reception.t_s)
        true = math.dist(tag, anchors[an]) - math.dist(tag, anchors[ar])
        errors[(ar, an)].append((reception.t_s, measurement.distance_diff - true))
    return _Run(errors, sum(len(v) for v in errors.values()), seconds - SKIP_S, at_tag)


def _robust_sigma(values: list[float]) -> float:
    return 1.4826 * statistics.median(abs(v) for v in values) if values else math.nan


def _circle(start: tuple[float, float, float]) -> Callable[[float], tuple[float, float, float]]:
    omega = CIRCLE_SPEED_MPS / CIRCLE_RADIUS_M

    def at(t_s: float) -> tuple[float, float, float]:
        return (start[0] + CIRCLE_RADIUS_M * math.cos(omega * t_s),
                start[1] + CIRCLE_RADIUS_M * math.sin(omega * t_s), start[2])
    return at


def report(scenario: Scenario, seconds: float = 10.0, anchors_only: bool = False) -> list[Statistic]:
    """The statistics of docs/uwb_realism.md §2-5 for ``scenario``'s channel (see the module doc)."""
    if anchors_only:
        scenario = dataclasses.replace(scenario, present=(scenario.dut.index,))
    start = scenario.dut.start
    static_world = World(scenario)
    static = _feed(static_world, seconds, lambda _t: start)
    flying = _circle(start)
    flight = _feed(World(scenario, dut_position=flying), seconds, flying)

    good = {pair: [e for _, e in v if abs(e) <= GROSS_M] for pair, v in static.errors.items()}
    medians = {pair: statistics.median(v) for pair, v in good.items() if v}
    deviations = [e - medians[pair] for pair, v in good.items() if v for e in v]
    gross = sum(abs(e) > GROSS_M for v in static.errors.values() for _, e in v)
    windows: dict[tuple[int, int, int], list[float]] = defaultdict(list)
    for pair, values in flight.errors.items():
        for t, e in values:
            if abs(e) <= GROSS_M:
                windows[(pair[0], pair[1], int(t / BIAS_WINDOW_S))].append(e)
    window_medians = [statistics.median(v) for v in windows.values() if len(v) >= 3]
    stats = static_world.stats
    drift = max(abs(c.drift_ppm) for c in static_world.truth().clocks.values())
    collided = stats.losses["collision"]
    received = stats.receptions
    p2p = static.at_tag.get("p2p", {})
    p2p_received = p2p.get("received", 0)
    p2p_offered = sum(p2p.values())
    uwb_received = sum(counts.get("received", 0) for counts in static.at_tag.values())
    thesis_like = scenario.p2p.policy == "thesis" and len(scenario.emulated) == 3
    src = "docs/uwb_realism.md"
    return [
        Statistic("tdoa_noise_m", "TDoA noise (robust sigma about the pair's median, static)",
                  _robust_sigma(deviations), "m", "about 0.04-0.06 m", 0.035, 0.07, f"{src} §2"),
        Statistic("static_offset_max_m", "largest static per-pair offset |median|",
                  max((abs(m) for m in medians.values()), default=math.nan), "m",
                  "up to about 0.1 m", 0.03, 0.2, f"{src} §2"),
        Statistic("bias_spread_m", "per-pair bias spread in flight (std of 1 s medians)",
                  statistics.pstdev(window_medians) if len(window_medians) > 1 else math.nan, "m",
                  "roughly 0.1 m", 0.05, 0.2, f"{src} §2"),
        Statistic("gross_share", "gross errors (> 1 m) among the measurements",
                  gross / static.measurements if static.measurements else math.nan, "",
                  "well under 1 %", 0.0, 0.01, f"{src} §2"),
        Statistic("tdoa_rate_hz", "TDoA measurements per second at the tag",
                  static.measurements / static.seconds, "1/s", "about 200/s with 8 anchors",
                  150.0, 250.0, f"{src} §2"),
        Statistic("max_drift_ppm", "largest clock drift of any device", drift, "ppm",
                  "crystals +-10-20 ppm", 0.0, 20.0, f"{src} §4"),
        Statistic("collision_share", "receptions lost to collisions, per reception delivered",
                  collided / received if received else math.nan, "", "no figure (capture keeps the "
                  "stronger frame)", 0.0, 1.0, f"{src} §5"),
        _thesis_rate("p2p_rate_hz", "P2P frames received per second at the tag",
                     p2p_received / static.seconds, THESIS_P2P_HZ, thesis_like),
        Statistic("p2p_loss_share", "P2P frames sent to the tag that it lost",
                  1.0 - p2p_received / p2p_offered if p2p_offered else 0.0, "", "no figure", 0.0, 1.0,
                  "thesis §3.6.2"),
        _thesis_rate("uwb_rx_hz", "UWB frames received per second at the tag (its receive events)",
                     uwb_received / static.seconds, THESIS_UWB_HZ, thesis_like),
    ]


def _thesis_rate(key: str, label: str, value: float, thesis: float, comparable: bool) -> Statistic:
    """A rate the thesis measured (Fig. 3.10), checked only for a scenario like the thesis's."""
    if not comparable:
        return Statistic(key, label, value, "1/s", f"about {thesis:g}/s, thesis P2P policy and 3 neighbours "
                         "only (not compared)", 0.0, math.inf, "thesis §3.6.2, Fig. 3.10")
    return Statistic(key, label, value, "1/s", f"about {thesis:g}/s with 3 neighbours",
                     (1.0 - THESIS_TOLERANCE) * thesis, (1.0 + THESIS_TOLERANCE) * thesis,
                     "thesis §3.6.2, Fig. 3.10")


def format_report(scenario: Scenario, rows: list[Statistic], seconds: float, anchors_only: bool) -> str:
    """The report as a plain-text table."""
    label = f"{scenario.name}/{scenario.variant or 'base'}"
    traffic = ("anchors only (the neighbours' radios off)" if anchors_only
               else "with the scenario's P2P traffic")
    lines = [f"channel of {label}, seed {scenario.seed}: {seconds:g} s static + {seconds:g} s flight, "
             f"{traffic}"]
    width = max(len(r.label) for r in rows)
    for r in rows:
        value = f"{r.value * 100:.2f} %" if r.unit == "" else f"{r.value:.4g} {r.unit}"
        mark = "ok" if r.ok else "OUTSIDE"
        lines.append(f"  {r.label:<{width}}  {value:>12}  published: {r.published} ({r.source})  {mark}")
    return "\n".join(lines)


__all__ = ["Statistic", "format_report", "report"]

# SPDX-License-Identifier: GPL-3.0-or-later
"""Scenarios: one TOML file per experiment (``fixtures/scenarios/<name>.toml``), validated on load.

Schema (every key is checked; unknown keys are errors):

``name``, ``description`` (strings); ``seed`` (int >= 0); ``duration_s`` (> 0);
``anchors`` (anchor layout name); ``formation`` (formation name);
``starts`` = one [x, y, z] per formation agent, in formation order (metres, world frame);
``agents`` (optional) = the formation indices present in the world, the DUT included (default:
all). Agents left out are not emulated on the radio: they never transmit and nobody hears them.

``[dut]``: ``agent`` (formation index, or radio id as "0x26"), ``start`` (optional [x, y, z],
replaces ``starts[agent]``), ``mode`` ("p2p" | "hybrid": when the DUT firmware runs the control
law), ``ral`` (bool), ``missing_timeout_s`` (>= 0, 0 = only the manual ``fc.missingDrone``),
``missing_agent`` and ``missing_from_s`` (optional, together: the neighbour the bench declares
missing with ``fc.missingDrone`` from that time, as the thesis's RAL experiment does),
``positioning`` ("uwb" | "ideal"), ``body_rate_hz`` (> 0, default 100: how often the bench sends the
DUT its body state for the IMU, PLANT_STATE of firmware/LINK_FRAMES.md §4).

``[neighbours]``: the :class:`emulator.neighbours.SwarmParams` fields (all optional, defaults of
SwarmParams) - the emulated agents' dynamics (with the ideal plant: their velocity lag).

``[swarm]``: ``plant`` ("flying", the default: every drone a Crazyflie rigid body flown by Bitcraze's
controller, :mod:`emulator.flight`; "ideal": the first-order velocity tracker), ``feedback``
("position", the default: the controllers fly on estimated positions and true velocities, the DUT's
body on the DUT's own estimate and the emulated agents on the measured
:data:`emulator.neighbours.LPS_ESTIMATE_ERROR`, which then fills the ``[neighbours]`` estimate fields
a file leaves out; "estimate": the DUT's body on its estimated velocity too; "true": on the true
state; :data:`emulator.flight.FEEDBACKS` says why "position" is the default) and the
:class:`emulator.flight.Disturbance` fields (all optional).

``[p2p]``: how emulated agents broadcast: ``policy`` "rate" (every ``1 / rate_hz`` s, each period
drawn uniformly within +-``jitter_s``) or "thesis" (like the fork: try on every radio event,
docs/lps_tdoa3.md §6.3).

``[channel]``: :meth:`emulator.channel.ChannelParams.from_table`. ``[clocks]``:
:class:`emulator.clock.ClockParams` fields, and ``drift_ppm`` (optional table: device name
("A3", "0x26") = its drift in ppm, within +-max_drift_ppm; emulator.faults).

``[[obstacle]]`` (the calibrated channel's geometry, :mod:`emulator.propagation`): ``name`` (string),
``min`` and ``max`` (opposite corners [x, y, z] of an axis-aligned box, metres, min < max on every
axis), ``material`` (a name of ``emulator.propagation.MATERIALS``: metal, wood, plastic, cardboard,
foam), ``blocking`` (optional bool: the box blocks the direct path completely, a metal plate).

``[[event]]``: ``t_s`` (within [0, duration_s]), ``agent`` (index or "0xNN" of an emulated, present
agent), ``kind`` ("drift" | "silent" | "resume"), ``velocity`` ([vx, vy, vz] m/s, drift only).
Fault kinds (emulator.faults): "anchor_off" | "anchor_on" with ``anchor`` (an id of the layout;
per anchor the two alternate, and an anchor whose first is "anchor_on" is off from the start),
and "p2p_loss" with ``duration_s`` (> 0, ending within the run), ``probability`` (0 < p <= 1) and
an optional ``agent`` (the one receiver hit; default every receiver). Events are in time order.

``[variant.<name>]``: named overrides, each run separately. Tables merge key by key into the base
document, any other value (arrays included) replaces it; then the result is validated like the
base. Errors in a variant name the field as ``variant.<name>.<field>``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, TypeVar, cast

from emulator.anchors import AnchorLayout, load_anchor_layout
from emulator.channel import ChannelParams
from emulator.clock import ClockParams
from emulator.device import DeviceId, agent_name
from emulator.errors import FixtureError
from emulator.faults import FAULT_KINDS, AnchorPower, AnchorPowerKind, Faults, P2pLoss
from emulator.fixture import check_keys, integer, number, read_fixture, text, vector
from emulator.flight import FEEDBACKS, PLANT_KINDS, Disturbance, Feedback, PlantKind
from emulator.formation import Formation, load_formation
from emulator.neighbours import LPS_ESTIMATE_ERROR, AgentEvent, EventKind, SwarmParams
from emulator.propagation import MATERIALS, Obstacle
from emulator.types import Vec3

Mode = Literal["p2p", "hybrid"]
Positioning = Literal["uwb", "ideal"]
P2pPolicy = Literal["rate", "thesis"]
EVENT_KINDS = ("drift", "silent", "resume")
_TOP_REQUIRED = ("name", "description", "seed", "duration_s", "anchors", "formation", "starts", "dut")
_TOP_OPTIONAL = ("agents", "neighbours", "swarm", "p2p", "channel", "clocks", "event", "variant", "obstacle")
MAX_SEED = 2**63 - 1
T = TypeVar("T")


@dataclass(frozen=True)
class DutSpec:
    """The drone under test: which agent it is, where it starts, how its firmware is configured."""

    index: int
    radio_id: int
    start: Vec3
    mode: Mode = "p2p"
    ral: bool = False
    missing_timeout_s: float = 0.0
    positioning: Positioning = "uwb"
    missing_agent: int | None = None
    missing_from_s: float | None = None
    body_rate_hz: float = 100.0
    """PLANT_STATE frames per second to a DUT that takes them (its IMU's source)."""

    @property
    def name(self) -> str:
        """Device name, ``"0x26"``."""
        return agent_name(self.radio_id)


@dataclass(frozen=True)
class P2pSpec:
    """How the emulated agents schedule their P2P broadcasts."""

    policy: P2pPolicy = "rate"
    rate_hz: float = 100.0
    jitter_s: float = 0.002


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (one variant of it, or the base when ``variant`` is None)."""

    name: str
    description: str
    path: str
    variant: str | None
    variants: tuple[str, ...]
    seed: int
    duration_s: float
    anchors: AnchorLayout
    formation: Formation
    starts: tuple[Vec3, ...]
    present: tuple[int, ...]
    dut: DutSpec
    swarm: SwarmParams
    p2p: P2pSpec
    channel: ChannelParams
    clocks: ClockParams
    events: tuple[AgentEvent, ...]
    faults: Faults = dataclasses.field(default_factory=Faults)
    obstacles: tuple[Obstacle, ...] = ()
    """``[[obstacle]]``: boxes of a named material in the cage (:func:`_obstacles`)."""
    plant: PlantKind = "flying"
    """How every drone's body moves: "flying" (Crazyflie rigid bodies flown by Bitcraze's controller,
    emulator.flight) or "ideal" (the first-order velocity tracker, for fast unit tests)."""
    disturbance: Disturbance = dataclasses.field(default_factory=Disturbance)
    """The flying plant's seeded disturbances."""
    feedback: Feedback = "position"
    """What the controllers fly on (emulator.flight.FEEDBACKS)."""

    def agent_name(self, index: int) -> str:
        """Device name of formation agent ``index``."""
        return agent_name(self.formation.ids[index])

    @property
    def emulated(self) -> tuple[int, ...]:
        """Indices of the present agents other than the DUT: the ones the world runs."""
        return tuple(i for i in self.present if i != self.dut.index)


def load_scenario(name_or_path: str | Path, variant: str | None = None) -> Scenario:
    """Load and validate a scenario and all its variants; return the base or the named variant."""
    path, data = read_fixture("scenarios", name_or_path)
    variants_table = data.get("variant", {})
    if not isinstance(variants_table, dict) or not all(isinstance(v, dict) for v in variants_table.values()):
        raise FixtureError(path, "variant", "must be a table of [variant.<name>] tables")
    names = tuple(variants_table)
    base = _build(data, path, None, names)
    chosen = base
    for name in names:
        overrides = variants_table[name]
        if "name" in overrides or "variant" in overrides or "seed" in overrides:
            key = next(k for k in ("name", "variant", "seed") if k in overrides)
            raise FixtureError(path, f"variant.{name}.{key}", "cannot be overridden by a variant")
        merged = _merge(data, overrides)
        try:
            built = _build(merged, path, name, names)
        except FixtureError as error:
            if _defined_in(overrides, error.field):
                raise FixtureError(path, f"variant.{name}.{error.field}", error.reason) from None
            raise FixtureError(path, f"variant.{name}: {error.field}", error.reason) from None
        if name == variant:
            chosen = built
    if variant is not None and variant not in names:
        known = ", ".join(names) or "none"
        raise FixtureError(path, "variant", f"no variant {variant!r} (variants: {known})")
    return chosen


def _merge(base: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    merged = {k: v for k, v in base.items() if k != "variant"}
    for key, value in overrides.items():
        current = merged.get(key)
        if isinstance(current, dict) and isinstance(value, dict):
            merged[key] = _merge(current, value)
        else:
            merged[key] = value
    return merged


def _defined_in(table: Mapping[str, Any], dotted: str) -> bool:
    node: Any = table
    for part in dotted.replace("[", ".[").split("."):
        if part.startswith("[") and isinstance(node, list):
            index = int(part[1:-1])
            if index >= len(node):
                return False
            node = node[index]
        elif isinstance(node, dict) and part in node:
            node = node[part]
        else:
            return False
    return True


def _build(data: Mapping[str, Any], path: str, variant: str | None, names: tuple[str, ...]) -> Scenario:
    check_keys(data, path, "", _TOP_REQUIRED, _TOP_OPTIONAL)
    name = text(data["name"], path, "name")
    description = text(data["description"], path, "description")
    seed = integer(data["seed"], path, "seed", 0, MAX_SEED)
    duration = _positive(data["duration_s"], path, "duration_s")
    anchors = _load_named(load_anchor_layout, data["anchors"], path, "anchors")
    formation = _load_named(load_formation, data["formation"], path, "formation")
    count = len(formation.ids)
    starts = _starts(data["starts"], path, count)
    dut = _dut(_table(data["dut"], path, "dut"), path, formation, starts, duration)
    starts = tuple(dut.start if i == dut.index else p for i, p in enumerate(starts))
    present = _present(data.get("agents"), path, formation, dut.index)
    plant, feedback, disturbance = _plant(_table(data.get("swarm", {}), path, "swarm"), path)
    swarm = _swarm(_table(data.get("neighbours", {}), path, "neighbours"), path, feedback)
    p2p = _p2p(_table(data.get("p2p", {}), path, "p2p"), path)
    channel = ChannelParams.from_table(_table(data.get("channel", {}), path, "channel"), path)
    clocks_table = dict(_table(data.get("clocks", {}), path, "clocks"))
    pinned = clocks_table.pop("drift_ppm", {})
    clocks = _clocks(clocks_table, path)
    events, faults = _events(data.get("event", []), path, formation, dut.index, present, duration, anchors)
    faults = dataclasses.replace(faults, clock_drift_ppm=_pinned_drifts(pinned, path, clocks, anchors,
                                                                        formation, present))
    obstacles = _obstacles(data.get("obstacle", []), path)
    return Scenario(name, description, path, variant, names, seed, duration, anchors, formation, starts,
                    present, dut, swarm, p2p, channel, clocks, events, faults, obstacles, plant, disturbance,
                    feedback)


def _load_named(loader: Any, value: object, path: str, where: str) -> Any:
    fixture = text(value, path, where)
    if "/" in fixture or fixture.endswith(".toml"):
        raise FixtureError(path, where, "must be the name of a shipped fixture, not a path")
    try:
        return loader(fixture)
    except FixtureError as error:
        raise FixtureError(path, where, f"{fixture!r}: {error}") from None


def _table(value: object, path: str, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise FixtureError(path, where, f"must be a table, got {type(value).__name__}")
    return value


def _positive(value: object, path: str, where: str) -> float:
    result = number(value, path, where)
    if result <= 0.0:
        raise FixtureError(path, where, f"must be > 0, got {result}")
    return result


def _non_negative(value: object, path: str, where: str) -> float:
    result = number(value, path, where)
    if result < 0.0:
        raise FixtureError(path, where, f"must be >= 0, got {result}")
    return result


def _boolean(value: object, path: str, where: str) -> bool:
    if not isinstance(value, bool):
        raise FixtureError(path, where, f"must be true or false, got {type(value).__name__}")
    return value


def _choice(value: object, path: str, where: str, options: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in options:
        allowed = ", ".join(repr(o) for o in options)
        raise FixtureError(path, where, f"must be one of {allowed}, got {value!r}")
    return value


def _position(value: object, path: str, where: str) -> Vec3:
    x, y, z = vector(value, path, where, 3)
    return (x, y, z)


def _starts(value: object, path: str, count: int) -> tuple[Vec3, ...]:
    if not isinstance(value, list) or len(value) != count:
        got = f"{len(value)} entries" if isinstance(value, list) else type(value).__name__
        raise FixtureError(path, "starts", f"must list one [x, y, z] per formation agent ({count}), "
                                           f"got {got}")
    return tuple(_position(item, path, f"starts[{k}]") for k, item in enumerate(value))


def _agent(value: object, path: str, where: str, formation: Formation) -> int:
    """A formation index given as an int index or as a radio id string "0xNN"."""
    count = len(formation.ids)
    if isinstance(value, str):
        try:
            device = DeviceId.parse(value)
        except ValueError:
            device = None
        if device is None or device.kind != "agent" or device.id not in formation.ids:
            ids = ", ".join(agent_name(i) for i in formation.ids)
            raise FixtureError(path, where, f"{value!r} is not a radio id of formation {formation.name!r} "
                                            f"({ids})")
        return formation.ids.index(device.id)
    return integer(value, path, where, 0, count - 1)


def _dut(table: dict[str, Any], path: str, formation: Formation,
         starts: tuple[Vec3, ...], duration: float) -> DutSpec:
    check_keys(table, path, "dut", ("agent",), ("start", "mode", "ral", "missing_timeout_s", "positioning",
                                                "missing_agent", "missing_from_s", "body_rate_hz"))
    index = _agent(table["agent"], path, "dut.agent", formation)
    start = _position(table["start"], path, "dut.start") if "start" in table else starts[index]
    mode = cast(Mode, _choice(table.get("mode", "p2p"), path, "dut.mode", ("p2p", "hybrid")))
    ral = _boolean(table.get("ral", False), path, "dut.ral")
    timeout = _non_negative(table.get("missing_timeout_s", 0.0), path, "dut.missing_timeout_s")
    positioning = cast(Positioning, _choice(table.get("positioning", "uwb"), path, "dut.positioning",
                                            ("uwb", "ideal")))
    missing_agent: int | None = None
    missing_from: float | None = None
    if ("missing_agent" in table) != ("missing_from_s" in table):
        absent = "missing_from_s" if "missing_agent" in table else "missing_agent"
        raise FixtureError(path, f"dut.{absent}", "missing_agent and missing_from_s go together")
    if "missing_agent" in table:
        missing_agent = _agent(table["missing_agent"], path, "dut.missing_agent", formation)
        if missing_agent == index:
            raise FixtureError(path, "dut.missing_agent", "is the DUT itself")
        missing_from = number(table["missing_from_s"], path, "dut.missing_from_s")
        if not 0.0 <= missing_from <= duration:
            raise FixtureError(path, "dut.missing_from_s",
                               f"must be within [0, duration_s] = [0, {duration}]")
    body_rate = _positive(table.get("body_rate_hz", 100.0), path, "dut.body_rate_hz")
    return DutSpec(index, formation.ids[index], start, mode, ral, timeout, positioning, missing_agent,
                   missing_from, body_rate)


def _present(value: object, path: str, formation: Formation, dut_index: int) -> tuple[int, ...]:
    if value is None:
        return tuple(range(len(formation.ids)))
    if not isinstance(value, list) or not value:
        raise FixtureError(path, "agents", "must be a non-empty list of formation indices or radio ids")
    present: list[int] = []
    for k, item in enumerate(value):
        index = _agent(item, path, f"agents[{k}]", formation)
        if index in present:
            raise FixtureError(path, f"agents[{k}]", f"agent {index} is listed twice")
        present.append(index)
    if dut_index not in present:
        raise FixtureError(path, "agents", f"must include the DUT (agent {dut_index})")
    return tuple(sorted(present))


def _swarm(table: dict[str, Any], path: str, feedback: Feedback) -> SwarmParams:
    """``[neighbours]``; unless feedback is "true", the estimate fields it leaves out are the measured
    LPS_ESTIMATE_ERROR."""
    defaults = {} if feedback == "true" else LPS_ESTIMATE_ERROR
    return _numbers_dataclass(SwarmParams, {**defaults, **table}, path, "neighbours")


def _plant(table: dict[str, Any], path: str) -> tuple[PlantKind, Feedback, Disturbance]:
    rest = dict(table)
    plant = cast(PlantKind, _choice(rest.pop("plant", "flying"), path, "swarm.plant", PLANT_KINDS))
    feedback = cast(Feedback, _choice(rest.pop("feedback", "position"), path, "swarm.feedback", FEEDBACKS))
    return plant, feedback, _numbers_dataclass(Disturbance, rest, path, "swarm")


def _p2p(table: dict[str, Any], path: str) -> P2pSpec:
    check_keys(table, path, "p2p", (), ("policy", "rate_hz", "jitter_s"))
    policy = cast(P2pPolicy, _choice(table.get("policy", "rate"), path, "p2p.policy", ("rate", "thesis")))
    rate = _positive(table.get("rate_hz", P2pSpec.rate_hz), path, "p2p.rate_hz")
    jitter = _non_negative(table.get("jitter_s", P2pSpec.jitter_s), path, "p2p.jitter_s")
    if jitter >= 1.0 / rate:
        raise FixtureError(path, "p2p.jitter_s", f"must be below the period 1 / rate_hz = {1.0 / rate:.6g} s")
    return P2pSpec(policy, rate, jitter)


def _clocks(table: dict[str, Any], path: str) -> ClockParams:
    return _numbers_dataclass(ClockParams, table, path, "clocks")


def _numbers_dataclass(cls: type[T], table: dict[str, Any], path: str, where: str) -> T:
    """A dataclass whose fields are all numbers, from a table; its own ValueError names the field."""
    fields = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
    check_keys(table, path, where, (), fields)
    values = {key: number(value, path, f"{where}.{key}") for key, value in table.items()}
    try:
        return cls(**values)
    except ValueError as error:
        field_name, _, reason = str(error).partition(": ")
        raise FixtureError(path, f"{where}.{field_name}", reason or str(error)) from None


def _events(value: object, path: str, formation: Formation, dut_index: int, present: tuple[int, ...],
            duration: float, anchors: AnchorLayout) -> tuple[tuple[AgentEvent, ...], Faults]:
    if not isinstance(value, list):
        raise FixtureError(path, "event", "must be an array of [[event]] tables")
    events: list[AgentEvent] = []
    power: list[AnchorPower] = []
    losses: list[P2pLoss] = []
    last_t = 0.0
    for k, item in enumerate(value):
        where = f"event[{k}]"
        table = _table(item, path, where)
        if "kind" not in table:
            raise FixtureError(path, f"{where}.kind", "missing")
        if _choice(table["kind"], path, f"{where}.kind", EVENT_KINDS + FAULT_KINDS) in FAULT_KINDS:
            fault = _fault_event(table, path, where, formation, present, duration, anchors, power)
            if isinstance(fault, AnchorPower):
                power.append(fault)
            else:
                losses.append(fault)
            t_s = fault.t_s
        else:
            event = _agent_event(table, path, where, formation, dut_index, present, duration)
            events.append(event)
            t_s = event.t_s
        if t_s < last_t:
            raise FixtureError(path, f"{where}.t_s", "events must be in time order")
        last_t = t_s
    return tuple(events), Faults(tuple(power), tuple(losses))


def _event_time(table: dict[str, Any], path: str, where: str, duration: float) -> float:
    t_s = number(table["t_s"], path, f"{where}.t_s")
    if not 0.0 <= t_s <= duration:
        raise FixtureError(path, f"{where}.t_s", f"must be within [0, duration_s] = [0, {duration}], "
                                                 f"got {t_s}")
    return t_s


def _agent_event(table: dict[str, Any], path: str, where: str, formation: Formation, dut_index: int,
                 present: tuple[int, ...], duration: float) -> AgentEvent:
    check_keys(table, path, where, ("t_s", "agent", "kind"), ("velocity",))
    t_s = _event_time(table, path, where, duration)
    agent = _agent(table["agent"], path, f"{where}.agent", formation)
    if agent == dut_index:
        raise FixtureError(path, f"{where}.agent", "is the DUT, whose motion comes from its own firmware")
    if agent not in present:
        raise FixtureError(path, f"{where}.agent",
                           f"agent {agent} is not in the world (agents = {list(present)})")
    kind = table["kind"]
    velocity = (0.0, 0.0, 0.0)
    if kind == "drift":
        if "velocity" not in table:
            raise FixtureError(path, f"{where}.velocity", "missing (a drift needs [vx, vy, vz] in m/s)")
        velocity = _position(table["velocity"], path, f"{where}.velocity")
        if math.hypot(*velocity) > 5.0:
            raise FixtureError(path, f"{where}.velocity", "faster than 5 m/s is not a drift")
    elif "velocity" in table:
        raise FixtureError(path, f"{where}.velocity", f"only a drift has a velocity, not {kind!r}")
    return AgentEvent(t_s, agent, cast(EventKind, kind), velocity)


def _fault_event(table: dict[str, Any], path: str, where: str, formation: Formation, present: tuple[int, ...],
                 duration: float, anchors: AnchorLayout, power: list[AnchorPower]) -> AnchorPower | P2pLoss:
    """An anchor_off / anchor_on / p2p_loss event (emulator.faults); ``power``: the anchor events so far."""
    kind = table["kind"]
    if kind == "p2p_loss":
        check_keys(table, path, where, ("t_s", "kind", "duration_s", "probability"), ("agent",))
        t_s = _event_time(table, path, where, duration)
        length = _positive(table["duration_s"], path, f"{where}.duration_s")
        if t_s + length > duration + 1e-9:
            ends = f"the burst ends at {t_s + length:g} s, after the run's duration_s = {duration:g}"
            raise FixtureError(path, f"{where}.duration_s", ends)
        probability = number(table["probability"], path, f"{where}.probability")
        if not 0.0 < probability <= 1.0:
            raise FixtureError(path, f"{where}.probability", f"must be in (0, 1], got {probability}")
        receiver = None
        if "agent" in table:
            index = _agent(table["agent"], path, f"{where}.agent", formation)
            if index not in present:
                raise FixtureError(path, f"{where}.agent",
                                   f"agent {index} is not in the world (agents = {list(present)})")
            receiver = agent_name(formation.ids[index])
        return P2pLoss(t_s, length, probability, receiver)
    check_keys(table, path, where, ("t_s", "kind", "anchor"), ())
    t_s = _event_time(table, path, where, duration)
    ids = [a.id for a in anchors.anchors]
    anchor = table["anchor"]
    if not isinstance(anchor, int) or isinstance(anchor, bool) or anchor not in ids:
        raise FixtureError(path, f"{where}.anchor", f"must be an anchor id of layout {anchors.name!r} "
                                                    f"({', '.join(map(str, ids))}), got {anchor!r}")
    previous = [e.kind for e in power if e.anchor == anchor]
    if previous and previous[-1] == kind:
        state = "off" if kind == "anchor_off" else "on"
        raise FixtureError(path, f"{where}.kind", f"anchor {anchor} is already switched {state} "
                                                  "(anchor_off and anchor_on alternate per anchor)")
    return AnchorPower(t_s, anchor, cast(AnchorPowerKind, kind))


def _pinned_drifts(value: object, path: str, clocks: ClockParams, anchors: AnchorLayout, formation: Formation,
                   present: tuple[int, ...]) -> tuple[tuple[str, float], ...]:
    """``[clocks] drift_ppm``: device name = drift (ppm), each a device of the world, within the range."""
    table = _table(value, path, "clocks.drift_ppm")
    devices = [DeviceId("anchor", a.id).name for a in anchors.anchors]
    devices += [agent_name(formation.ids[i]) for i in present]
    pinned: list[tuple[str, float]] = []
    for key, ppm in table.items():
        where = f"clocks.drift_ppm.{key}"
        try:
            name = DeviceId.parse(key).name
        except ValueError:
            name = key
        if name not in devices:
            raise FixtureError(path, where, f"is not a device of this world ({', '.join(devices)})")
        drift = number(ppm, path, where)
        if abs(drift) > clocks.max_drift_ppm:
            raise FixtureError(path, where, f"{drift:g} ppm is beyond clocks.max_drift_ppm = "
                                            f"{clocks.max_drift_ppm:g}")
        pinned.append((name, drift))
    return tuple(pinned)


# -- obstacles (the calibrated channel, docs/uwb_realism.md §3) ----------------------------------

def _obstacles(value: object, path: str) -> tuple[Obstacle, ...]:
    if not isinstance(value, list):
        raise FixtureError(path, "obstacle", "must be an array of [[obstacle]] tables")
    obstacles: list[Obstacle] = []
    for k, item in enumerate(value):
        where = f"obstacle[{k}]"
        table = _table(item, path, where)
        check_keys(table, path, where, ("name", "min", "max", "material"), ("blocking",))
        name = text(table["name"], path, f"{where}.name")
        lo = _position(table["min"], path, f"{where}.min")
        hi = _position(table["max"], path, f"{where}.max")
        for axis, (a, b) in zip("xyz", zip(lo, hi, strict=True), strict=True):
            if not a < b:
                raise FixtureError(path, f"{where}.max",
                                   f"must be above min on every axis ({axis}: {a} >= {b})")
        material = _choice(table["material"], path, f"{where}.material", tuple(MATERIALS))
        blocking = _boolean(table.get("blocking", False), path, f"{where}.blocking")
        obstacles.append(Obstacle(name, lo, hi, material, blocking))
    return tuple(obstacles)


__all__ = ["DutSpec", "P2pSpec", "Scenario", "load_scenario"]

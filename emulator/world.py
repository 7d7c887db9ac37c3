# SPDX-License-Identifier: GPL-3.0-or-later
"""The emulated UWB world around one drone under test: anchors, neighbours, channel, clocks.

A discrete-event simulation in true (virtual) seconds. Two kinds of event, taken in time order:

- *setup*: a device switches its radio to TX and fixes the frame's content (anchors: per their
  firmware, ``anchor_radio``; emulated agents: a P2P frame with ``Swarm.broadcast``). The frame
  is built byte-exact with the codecs, each listener's arrival time is taken from the geometry
  of that instant, and the frame is put on the air (``channel.AirSpace``), which marks collisions
  and half-duplex losses.
- *settle*: the frame has left the air everywhere, so no later frame can change its fate. Each
  listener's link draws its loss (every link moves on by one frame, lost or not); each listener
  that kept the frame gets its RX stamp (clock at the arrival + K + the link's timing error) and
  the frame (anchors: ``AnchorRadio.receive``; agents: ``Swarm.hear``; observed receivers: a
  :class:`Reception`). A link's draws come in the order of its frames whichever event takes them.
  A frame whose preamble reaches an agent while it is still re-arming after the frame it delivered
  before (``rx_turnaround_s`` after a TDoA3 or other frame, ``p2p_rx_turnaround_s`` after a P2P frame;
  anchors ``anchor_rx_turnaround_s``) is lost there as ``busy``. ``stats.at`` counts every listener's
  frames by kind, received and lost by cause.

The calibrated channel (docs/uwb_realism.md §7): an RX stamp's error is the link's random part
(``Link.error_ticks``: white noise of a sigma from the distance and the obstacles crossed, AR(1),
outliers) plus its geometric bias (:mod:`emulator.propagation`: both ends' antenna patterns towards
each other, both antenna-delay errors, the obstacles crossed), taken from the positions at the
frame's setup and, for the DUT, the attitude ``dut_attitude`` reports (level without it). The
anchors broadcast their positions with the survey error (``AnchorRadio.reported``); everything else,
the truth included, uses the true ones. Collisions spare the frame that is ``capture_ratio_db``
stronger at a receiver, and the one whose preamble reached it first when it is at least
``locked_capture_ratio_db`` stronger than the later one.

Anchors start ``WARMUP_S`` before t = 0 (they are always on), so that at t = 0 they already report
remotes with distances; the drones start at t = 0.

Listeners: a TDoA3 frame is processed by the anchors and the observed receivers, a P2P frame by
the emulated agents and the observed receivers (real anchors ignore 0xF1, but every frame occupies
air time at every device, so it still destroys what it overlaps). RX stamps:
``receiver_clock(t_tx + d/c) + K + noise`` with K = ANTENNA_DELAY_TICKS for every device, so the
anchors' ToF, their remote RX stamps and the tag's stamps all carry the same K (docs/lps_tdoa3.md §4.3).

P2P policies of the emulated agents: ``rate`` (period ``1 / rate_hz`` +- uniform jitter, first
TX at a random phase) and ``thesis`` (the fork: on every radio event - a frame arriving while
the radio listens, or its own TX done - transmit if ``nextTxTick < now`` in ms; then
``nextTxTick = now + (rand() % 10 - 5)``, whose negative half means "due at once", docs/lps_tdoa3.md §6.3).
Both set up at the event and transmit 500 us later (system time + 500 us).

Faults (:mod:`emulator.faults`, from the scenario): anchors switched off and on (their radios stop
transmitting and receiving, and boot afresh), bursts of P2P loss (drawn at each P2P listener after
its link's own loss draw, so the channel's draws do not change), and clocks with a pinned drift.

Frames the DUT sends (:meth:`World.inject_tx`) are put on the air at the time given. One given
for a time the world has already passed still reaches the neighbours and still collides with
frames that have not settled, but cannot undo a reception already delivered: such frames are
counted in ``stats.late_injections``.

The hot modules may run compiled (emulator/build.mk, mypyc, from these same sources); a compiled
module older than its source makes the package refuse to import (``emulator.check_native_fresh``), so
that an edit is never shadowed by old compiled code.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Final, cast

import numpy as np

from emulator.anchor_radio import AnchorRadio
from emulator.channel import (
    LOSS_PRIORITY,
    AirFrame,
    AirSpace,
    Channel,
    ChannelParams,
    Draws,
    Link,
    Purpose,
    generator,
)
from emulator.clock import ClockState, Dw1000Clock, round_half_even
from emulator.codecs import decode_frame
from emulator.codecs.p2p import P2pFrame
from emulator.codecs.pack import Remote, pack_p2p_frame
from emulator.codecs.tdoa3 import Tdoa3Packet
from emulator.constants import ANTENNA_DELAY_TICKS, MASK40, SPEED_OF_LIGHT
from emulator.device import DeviceId, agent_name
from emulator.faults import P2pBursts
from emulator.neighbours import Swarm
from emulator.propagation import Device, power_db
from emulator.scenario import Scenario
from emulator.types import Vec3

WARMUP_S: Final = 3.0
"""Anchors run this long before t = 0: list updates (1 s), clock correction and ToF need it."""
P2P_TX_DELAY_S: Final = 500e-6
"""TX_DELAY_TIME of the fork's sendPosition (and of the hybrid-mode CF)."""
MAX_RANGE_M: Final = 100.0
"""Bound on any device-to-device distance, for the air-time margins (UWB does not reach further)."""
LOSS_CAUSES: Final = tuple(sorted(LOSS_PRIORITY, key=LOSS_PRIORITY.__getitem__))
FRAME_KINDS: Final = ("tdoa3", "p2p", "other")
"""The kinds of frame :attr:`WorldStats.at` counts apart (TDoA3 anchor frames, P2P frames, the rest)."""
_FAULT: Final = len(LOSS_CAUSES)
"""Index of the scenario's P2P-burst losses in a listener's loss counts (after LOSS_CAUSES)."""
_THESIS_DELAY_MS: Final = 10
# Module attributes the event loop uses for every event, bound once: compiled, a Final name is a
# static of the module, where ``math.dist`` would be an attribute lookup at every call.
_DIST: Final = math.dist
_INF: Final = math.inf


class Reception:
    """One frame received by an observed receiver (immutable; a plain class, not a dataclass, because
    the compiled world makes tens of thousands of them per run)."""

    __slots__ = ("frame", "receiver", "rx_ticks", "sender", "t_s")

    def __init__(self, t_s: float, receiver: str, sender: str, rx_ticks: int, frame: bytes) -> None:
        self.t_s: Final = t_s
        """True arrival time (virtual seconds) of the frame's RMARKER, the instant its stamp refers to."""
        self.receiver: Final = receiver
        """``"0x26"`` (agent) or ``"A3"`` (anchor)."""
        self.sender: Final = sender
        self.rx_ticks: Final = rx_ticks
        """40-bit DW1000 RX stamp in the receiver's clock, antenna-delay constant and noise included."""
        self.frame: Final = frame
        """The exact frame bytes (MAC header + payload, no FCS)."""

    def _key(self) -> tuple[float, str, str, int, bytes]:
        return (self.t_s, self.receiver, self.sender, self.rx_ticks, self.frame)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Reception) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __repr__(self) -> str:
        return (f"Reception(t_s={self.t_s!r}, receiver={self.receiver!r}, sender={self.sender!r}, "
                f"rx_ticks={self.rx_ticks!r}, frame={self.frame!r})")


@dataclass(frozen=True)
class Truth:
    """Ground truth at ``t_s``: true positions and each device's clock state."""

    t_s: float
    agents: dict[str, Vec3]
    anchors: dict[str, Vec3]
    clocks: dict[str, ClockState]


@dataclass
class WorldStats:
    """Counters since the world was made (warm-up included)."""

    frames_sent: dict[str, int] = field(default_factory=dict)
    """Per device."""
    received: dict[str, int] = field(default_factory=dict)
    """Frames delivered, per listening device."""
    losses: dict[str, int] = field(default_factory=lambda: dict.fromkeys(LOSS_CAUSES, 0))
    """Receptions lost at listeners, by cause: bernoulli, burst, busy, collision, half_duplex."""
    late_injections: int = 0
    """DUT frames injected for a time the world had already passed."""
    p2p_burst_losses: int = 0
    """P2P receptions lost to the scenario's ``p2p_loss`` bursts (emulator.faults), besides ``losses``."""
    at: dict[str, dict[str, dict[str, int]]] = field(default_factory=dict)
    """Per listening device and frame kind (FRAME_KINDS: ``"tdoa3"``, ``"p2p"``, ``"other"``): frames
    ``"received"``, and the receptions lost by cause (LOSS_CAUSES, and ``"fault"`` for the scenario's
    P2P bursts); a device and kind appear once a frame of that kind reached the device's link."""

    @property
    def receptions(self) -> int:
        """Frames delivered at all listeners."""
        return sum(self.received.values())


class _Device:
    """One anchor or present agent as the event loop sees it: where it is, what it sends, and who
    listens to it (the attributes the hot paths read instead of looking the name up in dicts)."""

    __slots__ = ("agent", "jitter", "listeners", "name", "position", "radio", "rx_free_s", "sent", "thesis")

    def __init__(self, name: str, position: Vec3, radio: AnchorRadio | None, agent: int) -> None:
        self.name = name
        self.position: tuple[float, ...] = position
        """True position (anchors: fixed; agents: as of the latest refresh, the DUT's at its latest use).
        Typed as a variable-length tuple so that the compiled module keeps the tuple object: a fixed
        (x, y, z) would be unboxed and boxed again for every ``math.dist``."""
        self.radio = radio
        """The anchor radio of an anchor, else None."""
        self.agent = agent
        """The agent index of an agent, else -1."""
        self.jitter: Draws | None = None
        """An emulated agent's P2P period jitter under the ``rate`` policy."""
        self.thesis: _ThesisAgent | None = None
        """An emulated agent's trigger state under the ``thesis`` policy."""
        self.listeners: list[tuple[list[_Listener], tuple[str, ...]] | None] = [None, None, None]
        """Per frame kind, who processes this device's frames and their names (made on first use)."""
        self.sent = 0
        """Frames sent since :attr:`World.stats` last took the count."""
        self.rx_free_s = -_INF
        """When its receiver is armed again after the last frame it delivered (``rx_turnaround_s``)."""


class _Listener:
    """A device that processes frames of one kind from one sender, with what it needs for that."""

    __slots__ = ("agent", "clock", "device", "kind", "link", "lost", "name", "observed", "pair", "radio",
                 "received", "rx_dev", "stamped", "static_bias_ticks", "static_prop_s", "static_sigma_ticks",
                 "tx_dev")

    def __init__(self, device: _Device, link: Link, clock: Dw1000Clock, static_prop_s: float,
                 radio: AnchorRadio | None, agent: int, observed: bool, tx_dev: Device, rx_dev: Device,
                 pair: tuple[str, str], kind: int) -> None:
        self.device = device
        self.kind = kind
        """The frame kind (_TDOA3, _P2P, _OTHER) this listener processes."""
        self.name = device.name
        self.link = link
        self.clock = clock
        self.static_prop_s = static_prop_s
        """Propagation delay when both ends are fixed anchors, else -1 (taken from the positions)."""
        self.tx_dev = tx_dev
        self.rx_dev = rx_dev
        """The drawn constants (antenna pattern, antenna delay) of the sender and of this receiver."""
        self.pair = pair
        """Both device names, sorted (the key of the pair's obstacle biases)."""
        self.static_bias_ticks = 0.0
        self.static_sigma_ticks = 0.0
        """The geometric bias and white-noise sigma when both ends are fixed anchors (else computed
        per frame, :meth:`World._stamp_terms`)."""
        self.radio = radio
        """The anchor radio that processes the frame (TDoA3 frames at anchors), if any."""
        self.agent = agent
        """The emulated agent index that hears the frame (P2P frames at emulated agents), or -1."""
        self.observed = observed
        self.stamped = radio is not None or observed
        self.received = 0
        """Frames delivered since :attr:`World.stats` last took the count (a native int in the hot loop)."""
        self.lost = [0] * (len(LOSS_CAUSES) + 1)
        """Receptions lost since :attr:`World.stats` last took the count, per LOSS_CAUSES index, then the
        scenario's P2P bursts (_FAULT)."""


class _OnAir:
    """A frame between its setup and its settle: what its listeners need from it at the settle."""

    __slots__ = ("air", "arrivals", "frame", "listeners", "origin", "position", "remotes", "sender_id",
                 "sender_index", "seq", "tx_time")

    def __init__(self, air: AirFrame, frame: bytes, listeners: list[_Listener],
                 arrivals: list[float], origin: tuple[float, ...]) -> None:
        self.air = air
        self.origin = origin
        """The sender's true position at the setup (the geometry of the frame's links)."""
        self.frame = frame
        self.listeners = listeners
        self.arrivals = arrivals
        """Each listener's RMARKER arrival time, true seconds (geometry at the setup)."""
        self.sender_id = 0
        self.seq = 0
        self.tx_time = 0
        self.remotes: tuple[Remote, ...] = ()
        """A TDoA3 frame's remote entries (each receiving anchor reads the one about itself)."""
        self.position: Vec3 | None = None
        """A P2P frame's position, for the emulated agents."""
        self.sender_index = -1
        """The sender's agent index when it is an agent, else -1."""

    def set_tdoa3(self, sender_id: int, seq: int, tx_time: int, remotes: tuple[Remote, ...]) -> None:
        """What the receiving anchors read from a TDoA3 frame."""
        self.sender_id, self.seq, self.tx_time, self.remotes = sender_id, seq, tx_time, remotes


_TDOA3: Final = 0
_P2P: Final = 1
_OTHER: Final = 2
_CAUSE_INDEX: Final = {cause: k for k, cause in enumerate(LOSS_CAUSES)}


class _ThesisAgent:
    """The fork's P2P trigger state of one emulated agent."""

    __slots__ = ("boot_s", "delays", "next_tx_tick", "pending")

    def __init__(self, rng: np.random.Generator) -> None:
        self.boot_s = -float(rng.uniform(0.0, 1e-3))
        self.delays = Draws(lambda n: rng.integers(0, _THESIS_DELAY_MS, n) - _THESIS_DELAY_MS // 2)
        self.next_tx_tick = 0
        self.pending = False


class World:
    """The world of one scenario run. See the module docstring for the model."""

    def __init__(self, scenario: Scenario, *, seed: int | None = None, channel: ChannelParams | None = None,
                 observe: Sequence[str] | None = None,
                 dut_position: Callable[[float], Sequence[float]] | None = None,
                 dut_attitude: Callable[[float], Sequence[float]] | None = None) -> None:
        self.scenario = scenario
        self.seed = scenario.seed if seed is None else seed
        self.params = scenario.channel if channel is None else channel
        self.channel = Channel(self.params, self.seed, scenario.obstacles)
        self._stats = WorldStats()
        self.dut_name = scenario.dut.name
        start = scenario.dut.start
        self._dut_position = dut_position if dut_position is not None else (lambda _t: start)
        self._now = 0.0
        self._max_prop = MAX_RANGE_M / SPEED_OF_LIGHT
        self._air = AirSpace(self._max_prop, self.params.collisions, self.params.capture_ratio_db,
                             self.params.locked_capture_ratio_db)
        self._prop_s: Callable[[str, str], float] = self._prop
        self._power_db: Callable[[str, str], float] = self._power
        """The bound methods, made once (the air space asks for them with every frame)."""
        self._dut_attitude = dut_attitude
        self._turnaround = self.params.rx_turnaround_s
        self._p2p_turnaround = self.params.p2p_rx_turnaround_s
        self._anchor_turnaround = self.params.anchor_rx_turnaround_s
        # The pending events of each kind, sorted by time and, at the same time, in the order they were
        # made (a new event goes after those at its time, _place): the times apart from the events, so
        # that finding the place compares floats only (a dozen events of each kind are pending at a time).
        self._setup_times: list[float] = []
        self._setup_devices: list[_Device] = []
        self._settle_times: list[float] = []
        self._settle_frames: list[_OnAir] = []
        self._pending_out: list[Reception] = []
        self._returned_until = 0.0
        self._device: dict[str, _Device] = {}
        self._clocks: dict[str, Dw1000Clock] = {}
        self._anchors: dict[str, AnchorRadio] = {}
        self._build_anchors()
        self._build_agents()
        self._devices = (*self._anchors, *self._agent_index)
        self._observed = self._check_observed(observe)
        self._tdoa3_listeners = tuple(dict.fromkeys((*self._anchors, *self._observed)))
        self._p2p_listeners = tuple(dict.fromkeys((*self._emulated_names, *self._observed)))
        self._other_listeners = tuple(dict.fromkeys((*self._anchors, *self._emulated_names, *self._observed)))
        self._shr = self.params.shr_s
        self._dut_moves = dut_position is not None
        self._dut_set: Vec3 | None = None
        for name in self._clocks:
            self._stats.received[name] = 0
        self._lost_bernoulli = self._lost_burst = self._lost_collision = self._lost_half_duplex = 0
        self._lost_busy = 0
        """Receptions lost since :attr:`stats` last took the count, by cause (native ints in the hot loop)."""
        losses = scenario.faults.p2p_losses
        self._bursts = P2pBursts(losses, self.seed) if losses else None
        """The scenario's bursts of P2P loss (emulator.faults), if any."""
        self._refresh_period = scenario.swarm.dt_s
        self._next_refresh = 0.0
        self._loop_time = -WARMUP_S
        self._swarm_time = 0.0
        self._refresh_agents(0.0)

    # -- construction ----------------------------------------------------------------------------
    def _build_anchors(self) -> None:
        clocks = self.scenario.clocks
        for spec in self.scenario.anchors.anchors:
            identity = DeviceId("anchor", spec.id)
            name, code = identity.name, identity.code
            clock = Dw1000Clock.draw(generator(self.seed, Purpose.CLOCK, code), clocks, start_s=-WARMUP_S,
                                     drift_ppm=self.scenario.faults.pinned_drift(name))
            boot = -WARMUP_S + float(generator(self.seed, Purpose.ANCHOR_SCHEDULE, code, 0).uniform(0.0, 1.0))
            radio = AnchorRadio(spec.id, spec.position, clock, boot,
                                generator(self.seed, Purpose.ANCHOR_SCHEDULE, code),
                                generator(self.seed, Purpose.ANCHOR_LISTS, code),
                                self.scenario.faults.outages(spec.id),
                                reported=self._surveyed(name, spec.position))
            self._anchors[name] = radio
            self._clocks[name] = clock
            device = self._device[name] = _Device(name, spec.position, radio, -1)
            self._stats.frames_sent[name] = 0
            if radio.next_setup_s < _INF:
                self._push_setup(radio.next_setup_s, device)

    def _build_agents(self) -> None:
        sc = self.scenario
        self.swarm = Swarm(sc.formation, np.array(sc.starts), sc.dut.index, sc.swarm, sc.events,
                           generator(self.seed, Purpose.SWARM),
                           sc.disturbance if sc.plant == "flying" else None)
        self._radio_ids = sc.formation.ids
        self._agent_index = {agent_name(self._radio_ids[i]): i for i in sc.present}
        self._emulated_names = tuple(sc.agent_name(i) for i in sc.emulated)
        self._thesis: list[tuple[_Device, _ThesisAgent]] = []
        self._agents: list[_Device] = []
        for name, index in self._agent_index.items():
            code = DeviceId("agent", self._radio_ids[index]).code
            self._clocks[name] = Dw1000Clock.draw(generator(self.seed, Purpose.CLOCK, code), sc.clocks,
                                                  start_s=-WARMUP_S, drift_ppm=sc.faults.pinned_drift(name),
                                                  warm_up=True)
            self._agents.append(_Device(name, sc.starts[index], None, index))
            self._device[name] = self._agents[-1]
            self._stats.frames_sent[name] = 0
        self._p2p_period = 1.0 / sc.p2p.rate_hz
        jitter_s = sc.p2p.jitter_s
        for name in self._emulated_names:
            device = self._device[name]
            rng = generator(self.seed, Purpose.P2P_SCHEDULE, DeviceId.parse(name).code)
            if sc.p2p.policy == "thesis":
                device.thesis = _ThesisAgent(rng)
                self._thesis.append((device, device.thesis))
            else:
                self._push_setup(float(rng.uniform(0.0, self._p2p_period)), device)
                device.jitter = _uniform_draws(rng, jitter_s)

    def _check_observed(self, observe: Sequence[str] | None) -> tuple[str, ...]:
        names = tuple(observe) if observe is not None else (self.dut_name,)
        for name in names:
            if name not in self._clocks:
                known = ", ".join(self._devices)
                raise ValueError(f"observe: {name!r} is not a device of this world (devices: {known})")
        return names

    # -- public API -------------------------------------------------------------------------------
    @property
    def stats(self) -> WorldStats:
        """Counters since the world was made (warm-up included)."""
        received, sent, losses = self._stats.received, self._stats.frames_sent, self._stats.losses
        losses["bernoulli"] += self._lost_bernoulli
        losses["burst"] += self._lost_burst
        losses["collision"] += self._lost_collision
        losses["half_duplex"] += self._lost_half_duplex
        losses["busy"] += self._lost_busy
        self._lost_bernoulli = self._lost_burst = self._lost_collision = self._lost_half_duplex = 0
        self._lost_busy = 0
        at = self._stats.at
        names = (*LOSS_CAUSES, "fault")
        for device in self._device.values():
            sent[device.name] += device.sent
            device.sent = 0
            for found in device.listeners:
                for spec in found[0] if found is not None else ():
                    received[spec.name] += spec.received
                    counts = at.setdefault(spec.name, {}).setdefault(
                        FRAME_KINDS[spec.kind], dict.fromkeys(("received", *names), 0))
                    counts["received"] += spec.received
                    spec.received = 0
                    for k, n in enumerate(spec.lost):
                        counts[names[k]] += n
                    spec.lost = [0] * len(names)
        return self._stats

    @property
    def now_s(self) -> float:
        """Virtual time up to which :meth:`advance` has returned receptions."""
        return self._now

    def clock(self, name: str) -> Dw1000Clock:
        """The DW1000 clock of device ``name`` (anchor ``"A3"`` or present agent ``"0x26"``)."""
        try:
            return self._clocks[name]
        except KeyError:
            raise ValueError(f"name: {name!r} is not a device of this world") from None

    def truth(self) -> Truth:
        """True positions and clock states at :attr:`now_s`."""
        t = self._now
        anchors = {name: radio.position for name, radio in self._anchors.items()}
        clocks = {name: clock.state(t) for name, clock in self._clocks.items()}
        return Truth(t, self.agent_positions(), anchors, clocks)

    def agent_positions(self) -> dict[str, Vec3]:
        """True positions of the agents at :attr:`now_s` (``truth().agents``, without the clock states)."""
        self._refresh_agents(self._now)
        return {device.name: cast(Vec3, device.position) for device in self._agents}

    def advance(self, t_end_s: float) -> list[Reception]:
        """Run the world to ``t_end_s``; the observed receptions with t_s in (now, t_end], in time order."""
        if not (math.isfinite(t_end_s) and t_end_s >= self._now):
            raise ValueError(f"t_end_s: must be a finite time >= now ({self._now}), got {t_end_s}")
        horizon = t_end_s + self.params.after_rmarker_s(127) + 2 * self._max_prop
        self._run(horizon)
        ready = [r for r in self._pending_out if r.t_s <= t_end_s]
        self._pending_out = [r for r in self._pending_out if r.t_s > t_end_s]
        ready.sort(key=lambda r: r.t_s)
        self._now = t_end_s
        self._returned_until = t_end_s
        return ready

    def inject_tx(self, t_s: float, sender: str, frame: bytes | bytearray | memoryview) -> None:
        """A frame the DUT transmitted with its RMARKER at ``t_s``: to the neighbours, on the air."""
        if sender != self.dut_name:
            raise ValueError(f"sender: {sender!r} is not the DUT ({self.dut_name}); emulated devices "
                             "transmit by themselves")
        if not (math.isfinite(t_s) and t_s >= 0.0):
            raise ValueError(f"t_s: must be a finite time >= 0, got {t_s}")
        data = bytes(frame)
        body = decode_frame(data).body
        setup = t_s - P2P_TX_DELAY_S
        if setup < self._loop_time:
            self._stats.late_injections += 1
        device = self._device[sender]
        device.position = _xyz(self._dut_position(t_s))
        if isinstance(body, Tdoa3Packet):
            remotes = tuple((e.anchor_id, e.seq, e.rx_time, e.tof) for e in body.remotes)
            on_air = self._put_on_air(device, setup, t_s, data, _TDOA3)
            on_air.set_tdoa3(data[13], body.seq, body.tx_time, remotes)
        elif isinstance(body, P2pFrame):
            self._put_on_air(device, setup, t_s, data, _P2P).position = body.position
        else:
            self._put_on_air(device, setup, t_s, data, _OTHER)

    # -- event loop --------------------------------------------------------------------------------
    def _push_setup(self, t_s: float, device: _Device) -> None:
        at = _place(self._setup_times, t_s)
        self._setup_times.insert(at, t_s)
        self._setup_devices.insert(at, device)

    def _run(self, horizon: float) -> None:
        setup_times, settle_times = self._setup_times, self._settle_times
        while True:
            next_setup = setup_times[0] if setup_times else _INF
            next_settle = settle_times[0] if settle_times else _INF
            if next_settle <= next_setup:
                if next_settle > horizon:
                    return
                self._loop_time = next_settle
                del settle_times[0]
                self._settle(self._settle_frames.pop(0), next_settle)
            else:
                if next_setup > horizon:
                    return
                self._loop_time = next_setup
                del setup_times[0]
                device = self._setup_devices.pop(0)
                self._air.release(next_setup)
                radio = device.radio
                if radio is not None:
                    self._anchor_setup(device, radio)
                else:
                    self._agent_setup(device, next_setup)

    def _anchor_setup(self, device: _Device, radio: AnchorRadio) -> None:
        tx = radio.transmit()
        if radio.next_setup_s < _INF:  # inf: switched off for good (emulator.faults)
            self._push_setup(radio.next_setup_s, device)
        on_air = self._put_on_air(device, tx.setup_s, tx.tx_s, tx.frame, _TDOA3)
        on_air.set_tdoa3(radio.anchor_id, tx.seq, tx.tx_time, tx.remotes)

    def _agent_setup(self, device: _Device, t_s: float) -> None:
        index = device.agent
        jitter = device.jitter
        if jitter is not None:
            self._push_setup(t_s + self._p2p_period + jitter.next(), device)
        tx_s = t_s + P2P_TX_DELAY_S
        self._refresh_agents(t_s, force=False)
        position = self.swarm.broadcast(index, tx_s)
        if position is None:
            thesis = device.thesis
            if thesis is not None:
                thesis.pending = False
            return
        frame = pack_p2p_frame(self._radio_ids[index], position)
        self._put_on_air(device, t_s, tx_s, frame, _P2P).position = position

    def _refresh_agents(self, t_s: float, force: bool = True) -> None:
        """Step the swarm to ``t_s`` and take the agents' positions (at most every dt_s unless forced)."""
        if t_s < 0.0 or (not force and t_s < self._next_refresh):
            return
        self._next_refresh = t_s + self._refresh_period
        self.swarm.step_to(max(t_s, self._swarm_time))
        self._swarm_time = max(t_s, self._swarm_time)
        dut = _xyz(self._dut_position(self._swarm_time))
        if dut != self._dut_set:
            # Unchanged, it needs no new set: the swarm never moves the DUT's row by itself.
            self.swarm.set_dut_position(dut)
            self._dut_set = dut
        for device in self._agents:
            device.position = self.swarm.position(device.agent) if device.name != self.dut_name else dut

    def _put_on_air(self, sender: _Device, setup_s: float, tx_s: float, frame: bytes, kind: int) -> _OnAir:
        """Put a frame on the air: its air time, collisions, each listener's arrival; settle it later."""
        end_s = tx_s + self.params.after_rmarker_s(len(frame))
        air = AirFrame(sender.name, setup_s, tx_s - self._shr, tx_s, end_s)
        if tx_s >= 0.0 and self._dut_moves:
            self._device[self.dut_name].position = _xyz(self._dut_position(tx_s))
        here = sender.position
        c = SPEED_OF_LIGHT
        dist = _DIST
        found = sender.listeners[kind]
        if found is None:
            found = sender.listeners[kind] = self._listeners(sender.name, kind)
        listeners, receivers = found
        arrivals = [tx_s + (spec.static_prop_s if spec.static_prop_s >= 0.0
                            else dist(here, spec.device.position) / c) for spec in listeners]
        self._air.add(air, receivers, self._prop_s, self._power_db)
        sender.sent += 1
        on_air = _OnAir(air, frame, listeners, arrivals, here)
        on_air.sender_index = sender.agent
        settle_s = end_s + self._max_prop
        at = _place(self._settle_times, settle_s)
        self._settle_times.insert(at, settle_s)
        self._settle_frames.insert(at, on_air)
        return on_air

    def _listeners(self, sender: str, kind: int) -> tuple[list[_Listener], tuple[str, ...]]:
        """Who processes a frame of this kind from this sender, with what each needs, and their names
        (the sender's device keeps them)."""
        names = (self._tdoa3_listeners if kind == _TDOA3 else self._p2p_listeners if kind == _P2P
                 else self._other_listeners)
        listeners = []
        for rx in names:
            if rx == sender:
                continue
            radio = self._anchors.get(rx) if kind == _TDOA3 else None
            static = sender in self._anchors and rx in self._anchors
            prop = self._prop(sender, rx) if static else -1.0
            agent = self._agent_index.get(rx, -1) if kind == _P2P and rx in self._emulated_names else -1
            observed = rx in self._observed
            link = self.channel.link(sender, rx)
            device = self._device[rx]
            pair = (sender, rx) if sender < rx else (rx, sender)
            spec = _Listener(device, link, self._clocks[rx], prop, radio, agent, observed,
                             self.channel.device(sender), self.channel.device(rx), pair, kind)
            if static:
                spec.static_bias_ticks, spec.static_sigma_ticks = self.channel.geometry.terms(
                    spec.tx_dev, spec.rx_dev, pair, self._device[sender].position, device.position, None,
                    None)
            listeners.append(spec)
        return listeners, tuple(spec.name for spec in listeners)

    def _prop(self, tx: str, rx: str) -> float:
        return _DIST(self._device[tx].position, self._device[rx].position) / SPEED_OF_LIGHT

    # -- the calibrated channel's geometry (docs/uwb_realism.md; emulator.propagation) ---------------
    def _power(self, tx: str, rx: str) -> float:
        """Received power of tx's frame at rx, dB relative to 1 m (capture)."""
        return power_db(self._device[tx].position, self._device[rx].position)

    def _surveyed(self, name: str, position: Vec3) -> Vec3:
        """The position anchor ``name`` broadcasts: the truth plus its survey error."""
        dx, dy, dz = self.channel.survey_offset(name)
        return (position[0] + dx, position[1] + dy, position[2] + dz)

    def _attitude(self, name: str, t_s: float) -> tuple[float, ...] | None:
        """A device's body-to-world quaternion (w, x, y, z) when its body reports one, else None (level)."""
        if name != self.dut_name or self._dut_attitude is None:
            return None
        q = tuple(float(v) for v in self._dut_attitude(t_s))
        if len(q) != 4:
            raise ValueError(f"dut_attitude: must return (w, x, y, z), got {q!r}")
        return q

    def _stamp_terms(self, spec: _Listener, sender: str, origin: tuple[float, ...],
                     t_s: float) -> tuple[float, float]:
        """(bias, white-noise sigma) in ticks of ``spec``'s RX stamp of a frame sent from ``origin``."""
        if spec.static_prop_s >= 0.0:
            return spec.static_bias_ticks, spec.static_sigma_ticks
        return self.channel.geometry.terms(spec.tx_dev, spec.rx_dev, spec.pair, origin, spec.device.position,
                                           self._attitude(sender, t_s), self._attitude(spec.name, t_s))

    def _settle(self, on_air: _OnAir, t_s: float) -> None:
        """The frame has left the air everywhere: draw each listener's link loss and RX stamp, deliver."""
        air = on_air.air
        lost = air.lost
        tail = air.end_s - air.rmarker_s
        k = ANTENNA_DELAY_TICKS
        mask = MASK40
        arrivals = on_air.arrivals
        sender_id, seq, tx_time, remotes = on_air.sender_id, on_air.seq, on_air.tx_time, on_air.remotes
        position = on_air.position
        # The sender's agent index when the emulated agents may hear its position, else -1.
        heard_from = on_air.sender_index if position is not None else -1
        returned_until = self._returned_until
        bursts = self._bursts if position is not None else None
        shr = self._shr
        turnaround = self._p2p_turnaround if position is not None else self._turnaround
        anchor_turnaround = self._anchor_turnaround
        for i, spec in enumerate(on_air.listeners):
            link = spec.link
            cause = link.loss()  # every listener's link moves on by one frame, lost or not
            t_arr = arrivals[i]
            device = spec.device
            if t_arr - shr < device.rx_free_s:
                cause = "busy"
            if lost:
                cause = lost.get(spec.name, cause)
            if cause is not None:
                self._count_loss(cause)
                spec.lost[_CAUSE_INDEX[cause]] += 1
                continue
            rearm = turnaround if device.radio is None else anchor_turnaround
            if rearm > 0.0:
                device.rx_free_s = t_arr + tail + rearm
            # A burst corrupts the frame after the receiver locked on to it: it is busy all the same.
            if bursts is not None and bursts.lost(spec.name, air.rmarker_s):
                self._stats.p2p_burst_losses += 1
                spec.lost[_FAULT] += 1
                continue
            spec.received += 1
            stamp = -1
            if spec.stamped:
                bias, sigma = self._stamp_terms(spec, air.sender, on_air.origin, t_arr)
                stamp = round_half_even(spec.clock.ticks(t_arr) + k + bias + link.error_ticks(sigma)) & mask
            radio = spec.radio
            if radio is not None:
                radio.receive(t_arr + tail, stamp, sender_id, seq, tx_time, remotes)
            if spec.agent >= 0 and heard_from >= 0 and position is not None:
                self.swarm.hear(spec.agent, heard_from, position, air.rmarker_s)
            if spec.observed and t_arr > returned_until:
                self._pending_out.append(Reception(t_arr, spec.name, air.sender, stamp, on_air.frame))
        if self._thesis:
            self._thesis_events(air, t_s)

    def _count_loss(self, cause: str) -> None:
        """One reception lost, by cause (one of LOSS_CAUSES; the most frequent are tested first)."""
        if cause == "collision":
            self._lost_collision += 1
        elif cause == "half_duplex":
            self._lost_half_duplex += 1
        elif cause == "bernoulli":
            self._lost_bernoulli += 1
        elif cause == "busy":
            self._lost_busy += 1
        else:
            assert cause == "burst", cause
            self._lost_burst += 1

    def _thesis_events(self, air: AirFrame, t_s: float) -> None:
        for device, agent in self._thesis:
            if device.name == air.sender:
                agent.pending = False
            elif air.lost.get(device.name) == "half_duplex":
                continue
            self._thesis_try(device, agent, t_s)

    def _thesis_try(self, device: _Device, agent: _ThesisAgent, t_s: float) -> None:
        if agent.pending or t_s < 0.0:
            return
        now_ms = math.floor((t_s - agent.boot_s) * 1000.0)
        if agent.next_tx_tick < now_ms:
            agent.pending = True
            agent.next_tx_tick = now_ms + int(agent.delays.next())
            self._push_setup(t_s, device)


def _place(times: list[float], t_s: float) -> int:
    """Where ``t_s`` goes in the sorted ``times``: after every time <= t_s (``bisect_right``), searched
    from the end, where a new event almost always goes."""
    at = len(times)
    while at > 0 and times[at - 1] > t_s:
        at -= 1
    return at


def _uniform_draws(rng: np.random.Generator, half_width: float) -> Draws:
    """Uniform draws in [-half_width, +half_width] from ``rng``."""
    return Draws(lambda n: rng.uniform(-half_width, half_width, n))


def _xyz(position: Sequence[float]) -> Vec3:
    if len(position) != 3:
        raise ValueError(f"dut_position: must return (x, y, z), got {position!r}")
    return (float(position[0]), float(position[1]), float(position[2]))


__all__ = [
    "FRAME_KINDS",
    "LOSS_CAUSES",
    "P2P_TX_DELAY_S",
    "WARMUP_S",
    "Reception",
    "Truth",
    "World",
    "WorldStats",
]

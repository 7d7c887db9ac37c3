# SPDX-License-Identifier: GPL-3.0-or-later
"""UWB channel model: its named, seeded parameters, the per-link effects and air-time collisions.

Devices are named as :mod:`emulator.device` writes them: anchors ``"A3"``, agents (emulated drones
and the DUT) their radio id, ``"0x26"``.

Per directed link (:class:`Link`): Bernoulli loss, Gilbert-Elliott burst loss, Gaussian white
RX-stamp noise (its sigma from the link's geometry, :mod:`emulator.propagation`), a correlated AR(1)
error, rare heavy-tailed (Student-t) timing outliers and a constant per-link NLOS bias. Every effect
draws from its own pre-drawn block of a Generator seeded by (seed, effect, sender, receiver), so
switching one effect on or off, or adding a device, leaves the draws of every other effect and
link unchanged. Per device (:class:`Channel`): an antenna pattern, an antenna-delay error and, for an
anchor, the survey error of the position it broadcasts, each from its own Generator. Per receiver
(:class:`AirSpace`): frames whose air time overlaps at a receiver are lost there unless one is
``capture_ratio_db`` stronger (capture), or the one that reached the receiver first is at least
``locked_capture_ratio_db`` stronger than the later one (the receiver locked on to it); a device
hears nothing from the moment it sets up a transmission until its frame has left the antenna (half
duplex).

Every default cites its source (docs/uwb_realism.md; ``hil channel-report`` prints what the default
channel gives beside the published figures).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from emulator.constants import METERS_PER_TICK
from emulator.device import DeviceId
from emulator.errors import FixtureError
from emulator.fixture import number
from emulator.propagation import MATERIALS, AntennaPattern, Device, Geometry, Obstacle

SFD_SYMBOLS: Final = 8
"""Start-of-frame delimiter length in symbols (6.8 Mbit/s mode)."""
PHR_S: Final = 21 / 850e3
"""The PHY header is sent at 850 kbit/s in the 6.8 Mbit/s mode."""


@dataclass(frozen=True)
class NlosLink:
    """A constant extra path length on one directed link (non-line-of-sight bias)."""

    tx: str
    rx: str
    bias_m: float


@dataclass(frozen=True)
class ChannelParams:
    """Every effect of the channel, each a named parameter with a realistic default.

    Defaults give a few centimetres of line-of-sight ranging error and keep RX-stamp jitter far
    below the tag's 0.03 ppm clock-correction gate (38 ticks over 20 ms, docs/lps_tdoa3.md §4.3).
    """

    rx_noise_ticks: float = 5.0
    """Standard deviation of the white noise on every RX timestamp at ``noise_ref_distance_m``, DW1000
    ticks (1 tick = 4.69 mm). Calibrated with ``hil channel-report`` so that the tag's TDoA noise is the
    robust sigma of 4-6 cm of docs/uwb_realism.md §2."""
    noise_ref_distance_m: float = 3.0
    """Distance at which the white noise is ``rx_noise_ticks`` (about the middle of the cage's links)."""
    noise_distance_exponent: float = 0.5
    """The white noise grows as (d / noise_ref_distance_m) ** exponent (d floored at 0.5 m): weaker
    signal, later first-path detection. 0.5 spans "a few centimetres to about 0.1 m" of
    docs/uwb_realism.md §2 over the cage's 0.5-6 m."""
    correlated_noise_ticks: float = 4.0
    """Stationary standard deviation of the correlated (AR(1)) error of each link, ticks: "successive
    errors are correlated", docs/uwb_realism.md §2."""
    correlation: float = 0.9
    """AR(1) coefficient from one frame of a link to the next (0.9: about 10 frames, 0.2 s for an anchor),
    docs/uwb_realism.md §2."""
    pattern_bias_m: float = 0.028
    """Standard deviation over directions of each device's antenna-pattern bias, metres. Sized with
    ``hil channel-report`` on the static offsets of docs/uwb_realism.md §2 ("a constant offset of up to
    about +-0.1 m"): over 5 seeds 90 % of the static per-pair offsets lie within 0.097 m (0.118 m
    with the 0.035 m sized before on the flight spread alone, whose largest pair per seed reached
    0.12-0.20 m); the flight spread of the level test circle is then 0.05-0.08 m against the
    published roughly 0.1 m (docs/uwb_realism.md §7)."""
    antenna_delay_error_m: float = 0.015
    """Standard deviation of each device's antenna-delay error (true delay minus the nominal K),
    metres: part of the constant static offset of docs/uwb_realism.md §2."""
    survey_error_m: float = 0.015
    """Standard deviation per axis of the error of the anchor positions the anchors broadcast (LPP)
    against the true ones the ranging uses, metres: a tape-measured cage, inside the static offset
    budget of docs/uwb_realism.md §2."""
    capture_ratio_db: float = 6.0
    """Of two frames overlapping at a receiver, the one whose power (free-space path loss) is at least
    this much above the other's is still received (capture, docs/uwb_realism.md §5); closer to each
    other both are lost."""
    locked_capture_ratio_db: float = 0.0
    """Of two frames overlapping at a receiver, the one whose preamble reached it first is still
    received when its power is at least this much above the later one's: the DW1000 locks on to the
    first preamble it detects and demodulates that frame to its end without searching for another
    (DW1000 User Manual §4.1, the receive sequence), so a later frame that is not stronger is lost
    there but does not destroy the first (docs/uwb_realism.md §5: destroying both overstates the
    losses). 0 dB is calibrated with the thesis's P2P rate: ``rates_p2p_vs_hybrid`` n4_p2p gives 446
    P2P frames/s (thesis ≈425/s, Fig. 3.10), against 262/s at 6 dB (``capture_ratio_db``, the
    symmetric rule alone) and 291/s at 3 dB."""
    rx_turnaround_s: float = 0.0012
    """After a tag's receiver delivered a TDoA3 anchor frame (or a frame of another kind) it hears
    nothing for this long: the MCU reads the frame and its stamp, runs the engine and only then re-arms
    the receiver (docs/crazyflie.md §3, step 4; docs/lps_tdoa3.md §7). Calibrated with
    ``hil channel-report`` on the tag's rate of about 200 TDoA/s with 8 anchors, docs/uwb_realism.md §2."""
    p2p_rx_turnaround_s: float = 0.0002
    """The same after a P2P frame: the thesis firmware reads the frame and stores the 12-byte position
    (and in p2p mode runs the law, about 800 instructions), with no TDoA engine, LPP or estimator work
    (docs/lps_tdoa3.md §6.2). Calibrated with the thesis's P2P rate (Fig. 3.10, ≈425/s with 3
    neighbours): ``rates_p2p_vs_hybrid`` n4_p2p gives 452, 446 and 456 P2P frames/s at 0.1, 0.2 and
    0.3 ms, 269/s at 0.6 ms and 212/s at the TDoA3 frame's 1.2 ms."""
    anchor_rx_turnaround_s: float = 0.0
    """The same for an anchor (its node firmware only stores the packet's stamps before re-arming).
    0 by default: no published figure; an anchor's turnaround makes its losses coincide with the
    tag's (both re-arm after the same frame), which the real gross-error share rules out
    (docs/uwb_realism.md §2, well under 1 %)."""
    outlier_probability: float = 0.002
    """Probability that one reception carries a heavy-tailed (Student-t) timing outlier."""
    outlier_scale_m: float = 0.3
    """Scale of the Student-t outlier, metres of extra path."""
    outlier_dof: float = 2.0
    """Degrees of freedom of the Student-t outlier (small = heavier tail)."""
    loss_probability: float = 0.01
    """Independent (Bernoulli) loss probability per reception."""
    burst_enter_probability: float = 0.0
    """Gilbert-Elliott: per-reception probability that a link goes from the good to the bad state."""
    burst_exit_probability: float = 0.25
    """Gilbert-Elliott: per-reception probability that a link in the bad state recovers."""
    burst_loss_probability: float = 0.9
    """Gilbert-Elliott: loss probability while a link is in the bad state."""
    nlos: tuple[NlosLink, ...] = ()
    """Per-link non-line-of-sight biases."""
    collisions: bool = True
    """Frames overlapping in air time at a receiver are lost there (unless one captures the receiver,
    ``capture_ratio_db``); a transmitter cannot receive."""
    bitrate_bps: float = 6.8e6
    """PHY data rate (DW1000 mode SHORTDATA_FAST_ACCURACY)."""
    preamble_symbols: int = 128
    """Preamble length in symbols."""
    symbol_ns: float = 1017.63
    """Preamble symbol duration at 64 MHz PRF, ns."""

    @classmethod
    def from_table(cls, table: Mapping[str, Any], path: str, prefix: str = "channel") -> ChannelParams:
        """Build from a scenario's ``[channel]`` table, naming the file and field on any error."""
        known = {f.name: f for f in dataclasses.fields(cls)}
        values: dict[str, Any] = {}
        for key, value in table.items():
            where = f"{prefix}.{key}"
            if key not in known:
                names = ", ".join(sorted(known))
                raise FixtureError(path, where, f"unknown channel parameter (known: {names})")
            if key == "nlos":
                values[key] = _nlos_links(value, path, where)
            elif key == "collisions":
                if not isinstance(value, bool):
                    raise FixtureError(path, where, "must be true or false")
                values[key] = value
            elif key == "preamble_symbols":
                if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
                    raise FixtureError(path, where, "must be a positive integer")
                values[key] = value
            else:
                values[key] = number(value, path, where)
        params = cls(**values)
        params.validate(path, prefix)
        return params

    def validate(self, path: str, prefix: str = "channel") -> None:
        """Reject physically meaningless values, naming the field and its allowed range."""
        for name in ("outlier_probability", "loss_probability", "burst_enter_probability",
                     "burst_exit_probability", "burst_loss_probability"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise FixtureError(path, f"{prefix}.{name}", f"must be a probability in [0, 1], got {value}")
        for name in ("outlier_dof", "bitrate_bps", "symbol_ns"):
            if getattr(self, name) <= 0.0:
                raise FixtureError(path, f"{prefix}.{name}", "must be positive")
        for name, high in _RANGES.items():
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value <= high):
                raise FixtureError(path, f"{prefix}.{name}", f"must be within [0, {high:g}], got {value}")
        if not 0.0 <= self.correlation < 1.0:
            raise FixtureError(path, f"{prefix}.correlation",
                               f"must be within [0, 1), got {self.correlation}")
        if not (math.isfinite(self.noise_ref_distance_m) and self.noise_ref_distance_m > 0.0):
            raise FixtureError(path, f"{prefix}.noise_ref_distance_m", "must be positive")

    def airtime_s(self, frame_len: int) -> float:
        """Air time of a frame of ``frame_len`` MAC bytes (FCS added here): preamble + SFD + PHR + data."""
        return self.shr_s + self.after_rmarker_s(frame_len)

    @property
    def shr_s(self) -> float:
        """Synchronisation header (preamble + SFD): the part of a frame before its RMARKER."""
        return (self.preamble_symbols + SFD_SYMBOLS) * self.symbol_ns * 1e-9

    def after_rmarker_s(self, frame_len: int) -> float:
        """PHR + data (+ FCS): the part of a frame after the RMARKER that the timestamps refer to."""
        return PHR_S + (frame_len + 2) * 8 / self.bitrate_bps


_RANGES: Final = {
    "rx_noise_ticks": 30.0,  # beyond, the tag's 0.03 ppm clock-correction gate rejects most samples
    "correlated_noise_ticks": 30.0,
    "noise_distance_exponent": 3.0,
    "pattern_bias_m": 1.0,
    "antenna_delay_error_m": 1.0,
    "survey_error_m": 1.0,
    "capture_ratio_db": 60.0,
    "locked_capture_ratio_db": 60.0,
    "rx_turnaround_s": 0.01,
    "p2p_rx_turnaround_s": 0.01,
    "anchor_rx_turnaround_s": 0.01,
    "outlier_scale_m": 100.0,
}
"""Upper bounds of the non-negative parameters (their lower bound is 0)."""


NOISE_FREE: Final = ChannelParams(
    rx_noise_ticks=0.0,
    correlated_noise_ticks=0.0,
    pattern_bias_m=0.0,
    antenna_delay_error_m=0.0,
    survey_error_m=0.0,
    rx_turnaround_s=0.0,
    p2p_rx_turnaround_s=0.0,
    outlier_probability=0.0,
    loss_probability=0.0,
    burst_enter_probability=0.0,
    collisions=False,
)
"""A channel with no noise, bias, loss or collisions: only geometry, clocks and timestamp quantisation."""


def _nlos_links(value: object, path: str, where: str) -> tuple[NlosLink, ...]:
    if not isinstance(value, list):
        raise FixtureError(path, where, "must be an array of {tx, rx, bias_m} tables")
    links: list[NlosLink] = []
    for i, item in enumerate(value):
        at = f"{where}[{i}]"
        if not isinstance(item, dict) or set(item) != {"tx", "rx", "bias_m"}:
            raise FixtureError(path, at, "must be a table with exactly tx, rx and bias_m")
        tx, rx = (_device_name(item[key], path, f"{at}.{key}") for key in ("tx", "rx"))
        links.append(NlosLink(tx, rx, number(item["bias_m"], path, f"{at}.bias_m")))
    return tuple(links)


def _device_name(value: object, path: str, where: str) -> str:
    """A device name as the world spells it (``"0x2a"`` is read as ``"0x2A"``)."""
    if isinstance(value, str):
        with contextlib.suppress(ValueError):
            return DeviceId.parse(value).name
    raise FixtureError(path, where, "must be a device name like \"A3\" or \"0x26\"")


# -- seeded draws -------------------------------------------------------------------------------

class Purpose:
    """First word of every spawn key: what a Generator is for (never reuse a value)."""

    LOSS: Final = 1
    BURST: Final = 2
    NOISE: Final = 3
    OUTLIER: Final = 4
    OUTLIER_SIZE: Final = 5
    CORRELATED: Final = 6
    PATTERN: Final = 7
    ANTENNA_DELAY: Final = 8
    OBSTACLE: Final = 9
    CLOCK: Final = 10
    ANCHOR_SCHEDULE: Final = 11
    ANCHOR_LISTS: Final = 12
    P2P_SCHEDULE: Final = 13
    SWARM: Final = 14
    SURVEY: Final = 15


def generator(seed: int, purpose: int, *keys: int) -> np.random.Generator:
    """The Generator for one purpose (and device or link), independent of every other one."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(purpose, *keys))))


_BLOCK: Final = 512


class Draws:
    """A pre-drawn block of one distribution, refilled from its own Generator as it runs out."""

    __slots__ = ("_draw", "_i", "_values")

    def __init__(self, draw: Callable[[int], np.ndarray]) -> None:
        self._draw = draw
        self._values: list[float] = []
        self._i = 0

    def next(self) -> float:
        """The next value of the stream."""
        i = self._i
        if i == len(self._values):
            self._values = self._draw(_BLOCK).tolist()
            i = 0
        self._i = i + 1
        return self._values[i]


# -- per-link effects -----------------------------------------------------------------------------

class Link:
    """One directed link tx -> rx: its loss causes and RX-stamp errors, drawn a block at a time.

    Each effect has its own Generator (spawn key: effect, sender, receiver), made when the effect
    first draws (a link that never stamps a frame needs no timing generators); a block of 512 draws
    of every active effect is combined in numpy, so the hot path only indexes two lists.
    """

    __slots__ = (
        "_ar",
        "_ar_started",
        "_bad",
        "_causes",
        "_ci",
        "_ei",
        "_errors",
        "_generators",
        "_keys",
        "_params",
        "_seed",
        "_white",
        "bias_ticks",
        "rx",
        "tx",
    )

    def __init__(self, params: ChannelParams, seed: int, tx: str, rx: str) -> None:
        self.tx = tx
        self.rx = rx
        self._params = params
        self._seed = seed
        self._keys = (DeviceId.parse(tx).code, DeviceId.parse(rx).code)
        self.bias_ticks = sum(n.bias_m for n in params.nlos if n.tx == tx and n.rx == rx) / METERS_PER_TICK
        """The constant NLOS bias of this link, ticks."""
        self._bad = False
        self._generators: dict[int, np.random.Generator] = {}
        self._causes: list[str | None] = []
        self._errors: list[float] = []
        self._white: list[float] = []
        self._ar = 0.0
        self._ar_started = False
        self._ci = 0
        self._ei = 0

    def loss(self) -> str | None:
        """Advance the link by one frame: ``"burst"``, ``"bernoulli"`` or None (received)."""
        i = self._ci
        if i == len(self._causes):
            self._causes = self._loss_block()
            i = 0
        self._ci = i + 1
        return self._causes[i]

    def error_ticks(self, sigma_ticks: float) -> float:
        """Random timing error of one RX stamp on this link, ticks: white noise of ``sigma_ticks`` (the
        caller's, from the link's geometry) + the link's correlated error + outlier + NLOS bias."""
        i = self._ei
        if i == len(self._errors):
            self._errors, self._white = self._error_block()
            i = 0
        self._ei = i + 1
        return self._errors[i] + sigma_ticks * self._white[i]

    def _generator(self, purpose: int) -> np.random.Generator:
        """The Generator of one effect of this link (a :class:`Purpose`), made on first use."""
        found = self._generators.get(purpose)
        if found is None:
            found = self._generators[purpose] = generator(self._seed, purpose, *self._keys)
        return found

    def _loss_block(self) -> list[str | None]:
        p = self._params
        causes: list[str | None] = [None] * _BLOCK
        if p.burst_enter_probability > 0.0:
            # Gilbert-Elliott: per frame a state transition, then a loss draw while bad.
            draws = self._generator(Purpose.BURST).random((_BLOCK, 2)).tolist()
            bad = self._bad
            for k, (move, lose) in enumerate(draws):
                bad = (move >= p.burst_exit_probability) if bad else (move < p.burst_enter_probability)
                if bad and lose < p.burst_loss_probability:
                    causes[k] = "burst"
            self._bad = bad
        if p.loss_probability > 0.0:
            uniform = self._generator(Purpose.LOSS).random(_BLOCK)
            for k in np.flatnonzero(uniform < p.loss_probability).tolist():
                if causes[k] is None:
                    causes[k] = "bernoulli"
        return causes

    def _error_block(self) -> tuple[list[float], list[float]]:
        """The next block: (bias + correlated + outlier, standard-normal white draws)."""
        p = self._params
        errors = np.full(_BLOCK, self.bias_ticks)
        white = (self._generator(Purpose.NOISE).standard_normal(_BLOCK) if p.rx_noise_ticks > 0.0
                 else np.zeros(_BLOCK))
        if p.correlated_noise_ticks > 0.0:
            # AR(1) per frame: x_k = rho x_(k-1) + sqrt(1 - rho^2) sigma w_k, stationary from the first frame.
            rho = p.correlation
            steps = self._generator(Purpose.CORRELATED).standard_normal(_BLOCK).tolist()
            kick = p.correlated_noise_ticks * math.sqrt(1.0 - rho * rho)
            x = self._ar
            started = self._ar_started
            values = [0.0] * _BLOCK
            for k in range(_BLOCK):
                x = rho * x + kick * steps[k] if started else p.correlated_noise_ticks * steps[k]
                started = True
                values[k] = x
            self._ar = x
            self._ar_started = True
            errors += np.array(values)
        if p.outlier_probability > 0.0:
            # Sizes are drawn for the hits only: most blocks have none or one.
            hits = np.flatnonzero(self._generator(Purpose.OUTLIER).random(_BLOCK) < p.outlier_probability)
            if len(hits):
                sizes = self._generator(Purpose.OUTLIER_SIZE).standard_t(p.outlier_dof, len(hits))
                errors[hits] += sizes * (p.outlier_scale_m / METERS_PER_TICK)
        values_out: list[float] = errors.tolist()
        white_out: list[float] = white.tolist()
        return values_out, white_out


class Channel:
    """All links of one world, and the drawn constants of its devices, created on first use."""

    def __init__(self, params: ChannelParams, seed: int, obstacles: tuple[Obstacle, ...] = ()) -> None:
        self.params = params
        self.seed = seed
        self.obstacles = obstacles
        self._links: dict[tuple[str, str], Link] = {}
        self._devices: dict[str, Device] = {}
        self._obstacle_bias: dict[tuple[str, str, int], float] = {}
        self.geometry = Geometry(params.rx_noise_ticks, params.noise_ref_distance_m,
                                 params.noise_distance_exponent, obstacles, self._obstacle_bias)

    def link(self, tx: str, rx: str) -> Link:
        """The directed link tx -> rx."""
        key = (tx, rx)
        found = self._links.get(key)
        if found is None:
            found = self._links[key] = Link(self.params, self.seed, tx, rx)
            self.device(tx)
            self.device(rx)
            self._draw_obstacle_biases(tx, rx)
        return found

    def device(self, name: str) -> Device:
        """The antenna pattern and antenna-delay error of device ``name``, drawn on first use."""
        found = self._devices.get(name)
        if found is None:
            code = DeviceId.parse(name).code
            p = self.params
            pattern = AntennaPattern(generator(self.seed, Purpose.PATTERN, code), p.pattern_bias_m)
            delay = p.antenna_delay_error_m * float(generator(self.seed, Purpose.ANTENNA_DELAY, code)
                                                    .standard_normal())
            found = self._devices[name] = Device(pattern, delay)
        return found

    def survey_offset(self, name: str) -> tuple[float, float, float]:
        """How far the position anchor ``name`` broadcasts is from its true one (metres per axis)."""
        drawn = generator(self.seed, Purpose.SURVEY, DeviceId.parse(name).code).standard_normal(3)
        x, y, z = (self.params.survey_error_m * drawn).tolist()
        return (x, y, z)

    def _draw_obstacle_biases(self, tx: str, rx: str) -> None:
        a, b = sorted((tx, rx))
        codes = (DeviceId.parse(a).code, DeviceId.parse(b).code)
        for k, obstacle in enumerate(self.obstacles):
            if (a, b, k) not in self._obstacle_bias:
                material = MATERIALS[obstacle.material]
                rng = generator(self.seed, Purpose.OBSTACLE, *codes, k)
                self._obstacle_bias[(a, b, k)] = float(rng.uniform(material.bias_min_m, material.bias_max_m))


# -- air time ------------------------------------------------------------------------------------

LOSS_PRIORITY: Final = {"half_duplex": 4, "collision": 3, "busy": 2, "burst": 1, "bernoulli": 0}
"""When several causes apply, the reception is counted under the physically first one (``busy``: the
receiver was still re-arming after the frame it delivered before, ``rx_turnaround_s``)."""


class AirFrame:
    """A frame on the air, in true seconds at its sender.

    The sender is deaf from ``setup_s`` (radio switched to TX) to ``end_s``; the frame occupies the
    air from ``start_s`` (first preamble symbol) to ``end_s``; ``rmarker_s`` is the instant the
    timestamps refer to. ``lost`` collects, per receiver, collisions and half-duplex losses.
    """

    __slots__ = ("end_s", "lost", "rmarker_s", "sender", "setup_s", "start_s")

    def __init__(self, sender: str, setup_s: float, start_s: float, rmarker_s: float, end_s: float) -> None:
        self.sender: Final = sender
        self.setup_s: Final = setup_s
        self.start_s: Final = start_s
        self.rmarker_s: Final = rmarker_s
        self.end_s: Final = end_s
        self.lost: dict[str, str] = {}

    def mark(self, receiver: str, cause: str) -> None:
        """Record a loss at ``receiver`` unless a physically earlier cause is already there."""
        current = self.lost.get(receiver)
        if current is None or LOSS_PRIORITY[cause] > LOSS_PRIORITY[current]:
            self.lost[receiver] = cause


class AirSpace:
    """Frames that may still overlap a new one, and the pairwise collision and half-duplex checks.

    ``prop_s(tx, rx)`` gives the propagation delay between two devices; ``max_prop_s`` bounds it;
    ``power_db(tx, rx)`` the received power (path loss): of two frames overlapping at a receiver, one
    at least ``capture_db`` stronger survives there (capture), and so does the one that arrived first
    when it is at least ``locked_db`` stronger than the later one; otherwise both are lost.
    Frames are added in the order their senders set them up, each with the receivers that listen
    for it (a collision is marked only there; half-duplex losses at any sender); a frame stays
    until ``release`` says no frame set up later can reach it.
    """

    def __init__(self, max_prop_s: float, enabled: bool, capture_db: float = math.inf,
                 locked_db: float = math.inf) -> None:
        self.max_prop_s = max_prop_s
        self.enabled = enabled
        self.capture_db = capture_db
        self.locked_db = locked_db
        self._recent: list[tuple[AirFrame, Sequence[str]]] = []

    def add(self, frame: AirFrame, receivers: Sequence[str], prop_s: Callable[[str, str], float],
            power_db: Callable[[str, str], float] | None = None) -> None:
        """Put ``frame`` on the air and mark what it destroys (and what destroys it) at each receiver."""
        if not self.enabled:
            return
        margin = self.max_prop_s
        setup_s, end_s, sender = frame.setup_s, frame.end_s, frame.sender
        for other, others in self._recent:
            if other.end_s + margin <= setup_s or end_s + margin <= other.setup_s:
                continue
            if other.sender != sender:
                _check_pair(frame, receivers, other, others, prop_s, margin, power_db,
                            self.capture_db if power_db is not None else math.inf,
                            self.locked_db if power_db is not None else math.inf)
        self._recent.append((frame, receivers))

    def release(self, now_s: float) -> None:
        """Forget frames that no frame set up at ``now_s`` or later can overlap."""
        margin = self.max_prop_s
        recent = self._recent
        if recent and recent[0][0].end_s + margin <= now_s:
            self._recent = [entry for entry in recent if entry[0].end_s + margin > now_s]


def _check_pair(a: AirFrame, a_receivers: Sequence[str], b: AirFrame, b_receivers: Sequence[str],
                prop_s: Callable[[str, str], float], margin: float,
                power_db: Callable[[str, str], float] | None, capture_db: float, locked_db: float) -> None:
    # Half duplex: each sender is deaf for its own [setup, end].
    pa = prop_s(a.sender, b.sender)
    if a.start_s + pa < b.end_s and a.end_s + pa > b.setup_s:
        a.mark(b.sender, "half_duplex")
    if b.start_s + pa < a.end_s and b.end_s + pa > a.setup_s:
        b.mark(a.sender, "half_duplex")
    # Collisions: both frames on the air at a third receiver at the same time.
    if a.start_s - margin >= b.end_s + margin or b.start_s - margin >= a.end_s + margin:
        return
    # Overlapping by more than any propagation delay, they collide at every receiver.
    certain = a.start_s + margin < b.end_s and b.start_s + margin < a.end_s
    _mark_collisions(a, a_receivers, b, certain, prop_s, power_db, capture_db, locked_db)
    _mark_collisions(b, b_receivers, a, certain, prop_s, power_db, capture_db, locked_db)


def _mark_collisions(frame: AirFrame, receivers: Sequence[str], other: AirFrame, certain: bool,
                     prop_s: Callable[[str, str], float], power_db: Callable[[str, str], float] | None,
                     capture_db: float, locked_db: float) -> None:
    """Mark ``frame`` lost at each of its receivers where ``other`` overlaps it in air time, unless it
    is at least ``capture_db`` stronger there, or at least ``locked_db`` stronger and first there."""
    locking = locked_db < capture_db
    for rx in receivers:
        if rx in (frame.sender, other.sender):
            continue
        df = do = 0.0
        if not certain or locking:
            df = prop_s(frame.sender, rx)
            do = prop_s(other.sender, rx)
            if not (frame.start_s + df < other.end_s + do and other.start_s + do < frame.end_s + df):
                continue
        if power_db is not None and capture_db < math.inf:
            above = power_db(frame.sender, rx) - power_db(other.sender, rx)
            if above >= capture_db or (locking and above >= locked_db
                                       and frame.start_s + df < other.start_s + do):
                continue
        frame.mark(rx, "collision")


__all__ = [
    "LOSS_PRIORITY",
    "NOISE_FREE",
    "PHR_S",
    "SFD_SYMBOLS",
    "AirFrame",
    "AirSpace",
    "Channel",
    "ChannelParams",
    "Draws",
    "Link",
    "NlosLink",
    "Purpose",
    "generator",
]

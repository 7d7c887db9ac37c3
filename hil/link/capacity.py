# SPDX-License-Identifier: GPL-3.0-or-later
"""Link capacity: does a scenario fit the chosen link? CRTP packets per second needed against what
the link carries (``firmware/LINK_FRAMES.md`` §7). Each DUT kind names its link
(:data:`hil.dut.registry.KINDS`). A run that cannot fit is refused before it starts, with
the numbers, because a real-time link that falls behind corrupts every timing figure.

Needed, per second (upper estimates: every frame on the air is assumed received):

- down: TDoA3 anchor frames (each anchor at 400 / (n + 1) Hz clamped to 20-50 Hz), in as many
  packets as the link encoder makes of each: version 2, the longest frame of the layout (n - 1
  remote entries of 8 bytes and its position: 2 packets for 4 anchors, 3 for 8); version 3
  (§3.2, delta-coded, on every link but UDP), the mean packets per frame *measured* on the
  scenario's own emulated frames (:func:`measured_anchor_packets`: about 1.2 for 4 anchors, 2.4
  for 8); one packet per P2P frame of each emulated neighbour, an ADVANCE per lockstep window,
  IDEAL_POS per window, a PLANT_STATE (2 packets, :data:`PLANT_STATE_COST`) per body state at the
  scenario's ``dut.body_rate_hz`` (counted for every DUT, also one that does not take them);
- up: an ACK per lockstep window, one packet per log-block sample, a SETPOINT per law run (p2p
  mode: per P2P frame received; hybrid: per UWB event), a UWB_TX per DUT transmission.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

from emulator.anchor_radio import tx_frequency_hz
from emulator.codecs.tdoa3 import REMOTE_MAX_COUNT, pack_frame
from emulator.scenario import Scenario
from emulator.world import World
from hil.link.frames import (
    LEVEL_STATE,
    LINK_VERSION,
    LINK_VERSION_COMPACT,
    Form,
    Sender,
    UwbRx,
    encode,
    frame_form,
)

MEASURE_S = 3.0
"""Seconds of the emulated world whose frames :func:`measured_anchor_packets` encodes."""

THESIS_P2P_HZ = 500.0
"""P2P frames/s of one agent under the fork's "on every radio event" policy (the emulator measures
370-430/s per agent with 2-4 drones; rounded up)."""


@dataclass(frozen=True)
class Link:
    """A link a DUT is reached through, and the CRTP packets/s it carries, both directions
    together (None: no figure, the run is not checked)."""

    name: str
    capacity: float | None


UDP = Link("udp", 10_000.0)
"""cflib's UDP driver to cf-sitl (LINK_FRAMES.md §7: about 10^4)."""
RADIO = Link("radio", 500.0)
"""A Crazyradio 2M (500-1000: the low end)."""
USB = Link("usb", 1_000.0)
"""The Crazyflie's USB (> 1000)."""
SERIAL = Link("serial", None)
"""A serial port: no figure, not checked."""
RTT = Link("rtt", 8_000.0)
"""SEGGER RTT over SWD through OpenOCD (LINK_FRAMES.md §10, docs/crazyflie.md §6), assumed, not
measured: a probe's memory access over SWD runs at some hundreds of KB/s (an ST-Link/V2 at 4 MHz
about 200-300 KB/s, an ST-Link/V3 or J-Link at a higher clock about 1 MB/s); taking 500 KB/s and
half of it for RTT's own polling (each poll reads the descriptors and writes an offset), 250 KB/s
of stream carry 8 000 packets of 31 bytes (30 + the length byte) per second, both directions
together. The heaviest shipped scenario (profile's n5_hybrid_a8_thesis, 6 710/s) fits; on an
ST-Link/V2 it may not."""


class LinkCapacityError(ValueError):
    """The scenario needs more packets per second than the link carries."""


@dataclass(frozen=True)
class LinkLoad:
    """Packets per second a run needs, and what its link carries (None: no figure); ``bytes_down`` /
    ``bytes_up``: app-channel payload bytes per second; ``version``: of the link frames."""

    link: str
    down: float
    up: float
    capacity: float | None
    bytes_down: float = 0.0
    bytes_up: float = 0.0
    version: int = LINK_VERSION

    @property
    def total(self) -> float:
        return self.down + self.up

    @property
    def fits(self) -> bool | None:
        return None if self.capacity is None else self.total <= self.capacity

    def describe(self) -> str:
        """One line with the numbers (recordings keep it as the bench metadata ``link_budget``)."""
        have = "no capacity figure" if self.capacity is None else f"carries about {self.capacity:.0f}"
        frames = f", link frames v{self.version}" if self.version != LINK_VERSION else ""
        return (f"link budget ({self.link}{frames}): needs {self.total:.0f} CRTP packets/s "
                f"(down {self.down:.0f}, up {self.up:.0f}); the link {have}")


def anchor_packets(anchors: int) -> int:
    """Version-2 link packets of the longest TDoA3 frame of a layout with ``anchors`` anchors: an
    entry with distance for each other anchor (at most 8) and the position."""
    return len(encode(UwbRx(_longest_frame(anchors), 0, 0), 0))


@dataclass(frozen=True)
class AnchorCost:
    """What one TDoA3 anchor frame costs on the link: packets and payload bytes (means)."""

    packets: float
    bytes: float


def _frame_cost(packets: list[bytes]) -> AnchorCost:
    return AnchorCost(float(len(packets)), float(sum(len(p) for p in packets)))


PLANT_STATE_COST = _frame_cost(encode(LEVEL_STATE, 0))
"""One PLANT_STATE: 2 packets, 43 payload bytes (fixed length)."""


def _longest_frame(anchors: int) -> bytes:
    remotes = [(i, 0, 0, 0) for i in range(1, min(anchors - 1, REMOTE_MAX_COUNT) + 1)]
    return pack_frame(0, 0, 0, remotes, (0.0, 0.0, 0.0))


@functools.cache
def measured_anchor_packets(scenario: Scenario, version: int = LINK_VERSION_COMPACT) -> AnchorCost:
    """Mean link cost of the TDoA3 frames the DUT receives in the first MEASURE_S seconds of the
    scenario's emulated world, encoded in ``version`` by the bench's own encoder (deterministic:
    the world is seeded). Falls back to the longest frame's cost if no frame was received."""
    world, sender = World(scenario), Sender(compact=version >= LINK_VERSION_COMPACT)
    total, frames, nbytes = 0, 0, 0
    for k in range(1, round(MEASURE_S / 0.01) + 1):
        for r in world.advance(k * 0.01):
            if frame_form(r.frame) is Form.TDOA3:
                packets = sender.uwb_rx(r.frame, r.rx_ticks, 0)
                frames, total = frames + 1, total + len(packets)
                nbytes += sum(len(p) for p in packets)
    if frames == 0:
        return _frame_cost(encode(UwbRx(_longest_frame(len(scenario.anchors.anchors)), 0, 0), 0))
    return AnchorCost(total / frames, nbytes / frames)


def dut_tx_hz(scenario: Scenario) -> float:
    """The DUT's own P2P transmissions per second (the bench sets fc.p2pTxRate to the scenario's rate,
    or 0 for the thesis's unthrottled gate)."""
    return scenario.p2p.rate_hz if scenario.p2p.policy == "rate" else THESIS_P2P_HZ


def link_version(link: Link) -> int:
    """The link-frame version the bench speaks on ``link`` (hil.link.cflib_transport.AppLink asks
    for version 3 on every link but UDP, where cf-sitl keeps version 2)."""
    return LINK_VERSION if link.name == UDP.name else LINK_VERSION_COMPACT


_P2P_PACKET = 26
"""UWB_RX of a thesis P2P frame (form 2, body 15)."""
_PACKET_BYTES = {"advance": 10, "ideal": 29, "ack": 30, "log": 30, "setpoint": 30, "uwb_tx": 28}
"""Payload bytes of the other packets (LINK_FRAMES.md §2; a log-block sample counted full)."""


def needed(scenario: Scenario, link: Link, window_s: float | None, log_hz: float,
           dut_tx_hz: float, version: int | None = None) -> LinkLoad:
    """Packets/s of ``scenario`` on ``link`` (``log_hz``: log-block samples per second);
    ``window_s`` None = real time (no ADVANCE/ACK); ``version`` None: :func:`link_version`."""
    version = link_version(link) if version is None else version
    n = len(scenario.anchors.anchors)
    anchor_hz = tx_frequency_hz(n - 1)  # each anchor hears the n - 1 others
    neighbour_hz = THESIS_P2P_HZ if scenario.p2p.policy == "thesis" else scenario.p2p.rate_hz
    p2p = neighbour_hz * len(scenario.emulated)
    anchors = anchor_hz * n
    windows = 0.0 if window_s is None else 1.0 / window_s
    ideal = (1.0 / (window_s or 0.01)) if scenario.dut.positioning == "ideal" else 0.0
    cost = (measured_anchor_packets(scenario, version) if version >= LINK_VERSION_COMPACT
            else _frame_cost(encode(UwbRx(_longest_frame(n), 0, 0), 0)))
    bodies = scenario.dut.body_rate_hz
    down = anchors * cost.packets + p2p + windows + ideal + bodies * PLANT_STATE_COST.packets
    law = p2p if scenario.dut.mode == "p2p" else p2p + anchors + dut_tx_hz
    up = windows + log_hz + law + dut_tx_hz
    b = _PACKET_BYTES
    bytes_down = (anchors * cost.bytes + p2p * _P2P_PACKET + windows * b["advance"] + ideal * b["ideal"]
                  + bodies * PLANT_STATE_COST.bytes)
    bytes_up = windows * b["ack"] + log_hz * b["log"] + law * b["setpoint"] + dut_tx_hz * b["uwb_tx"]
    return LinkLoad(link.name, down, up, link.capacity, bytes_down, bytes_up, version)


def check(load: LinkLoad) -> None:
    """Refuse a run that cannot fit its link (LinkCapacityError with the numbers)."""
    if load.fits is False:
        raise LinkCapacityError(f"{load.describe()}: the scenario cannot fit; lower the anchor or P2P "
                                "rates, throttle fc.p2pTxRate, or use a faster link")


__all__ = ["PLANT_STATE_COST", "RADIO", "RTT", "SERIAL", "UDP", "USB", "AnchorCost", "Link",
           "LinkCapacityError", "LinkLoad", "anchor_packets", "check", "dut_tx_hz", "link_version",
           "measured_anchor_packets", "needed"]

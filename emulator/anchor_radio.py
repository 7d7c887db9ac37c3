# SPDX-License-Identifier: GPL-3.0-or-later
"""A TDoA3 anchor's radio behaviour, as ``bitcraze/lps-node-firmware:src/uwb_tdoa_anchor3.c`` does it.

Facts used (docs/lps_tdoa3.md §2.1, §3, §4 step 4, §5):

- The MCU clock ticks in ms (FreeRTOS). Every event, once ``now > nextAnchorListUpdate``, the anchor
  updates its lists (then again 1000 ms later): the distinct ids heard since the last update (n)
  give ``freq = 400 / (n + 1)`` clamped to [20, 50] Hz and ``averageTxDelay = int(1000 / freq)`` ms;
  up to 16 heard ids (picked in random order) keep a context and the first 8 of them are reported;
  contexts whose distance is older than 2 s lose distance and clock correction (uint32 arithmetic:
  during the first 2 s after boot every update purges everything).
- TX: when ``nextTxTick < now`` the anchor sets up a packet and draws the next delay
  ``averageTxDelay + rand() % 10 - 5`` ms. With the strict comparison and 1 ms ticks the setup lands
  on the first tick after ``nextTxTick``, so the mean period is ``averageTxDelay + 0.5`` ms
  (48.8 Hz at n = 7) - inference from the code. TX time = (system time, whose 9 LSBs are 0) + 1 us
  guard + 128-symbol preamble + 300 us, 9 LSBs cleared, + 512: on the delayed-TX grid.
  seq = (seq + 1) & 0x7F before each TX.
- RX of a TDoA3 packet from an id with a context: clock-correction candidate
  ``trunc32(rx - rx_prev) / trunc32(tx - tx_prev)``; accepted when within 0.03 ppm of the filtered
  value (then ``cc = 0.9 cc + 0.1 candidate``, bucket up to 4); otherwise the bucket is emptied one
  step, and once empty a candidate within +-20 ppm replaces cc. Only with an accepted sample is
  the remote "good for transmission" and the ToF computed: if the remote's packet reports this
  anchor's latest seq, ``tof = (trunc32(rx - own_tx) - trunc32(remote_tx - remote_rx) * cc) / 2``
  (sender ticks, antenna delay included because every stamp includes it), kept if > 32951.36.
- A packet reports each listed remote whose latest sample was accepted: its seq, its RX stamp and,
  when a ToF is stored, the ToF (hasDistance). The LPP position is appended to every packet.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Final

import numpy as np

from emulator.channel import Draws
from emulator.clock import Dw1000Clock
from emulator.clock_correction import ANCHOR_WEIGHTS, ClockCorrection
from emulator.codecs.lpp import pack_position
from emulator.codecs.mac import anchor_header_bytes
from emulator.codecs.pack import Remote, pack_tdoa3_payload
from emulator.codecs.tdoa3 import RemoteEntry, Tdoa3Packet
from emulator.constants import ANTENNA_DELAY_TICKS, DW_TICK_HZ, MASK32
from emulator.types import Vec3

SYSTEM_TX_FREQ_HZ: Final = 400.0
"""SYSTEM_TX_FREQ_HIGH_BITRATE (200 in the low-bitrate mode, not modelled)."""
ANCHOR_MAX_TX_FREQ_HZ: Final = 50.0
ANCHOR_MIN_TX_FREQ_HZ: Final = 20.0
DELAY_RANDOM_INTERVAL_MS: Final = 10
LIST_UPDATE_INTERVAL_MS: Final = 1000
STORAGE_COUNT: Final = 16
REMOTE_TX_MAX_COUNT: Final = 8
DISTANCE_VALIDITY_MS: Final = 2000
MIN_TOF: Final = ANTENNA_DELAY_TICKS

GUARD_TICKS: Final = int(1e-6 * DW_TICK_HZ)
PREAMBLE_TICKS: Final = int(128 * 1017.63e-9 * DW_TICK_HZ)
EXTRA_TICKS: Final = int(300e-6 * DW_TICK_HZ)
TX_LEAD_TICKS: Final = GUARD_TICKS + PREAMBLE_TICKS + EXTRA_TICKS
"""Added to the system time before rounding to the 512-tick grid (about 431.3 us)."""
SYSTEM_TIME_GRID: Final = 512
"""The DW1000 system-time counter and the delayed-TX time both have their 9 LSBs at zero."""
_UINT32: Final = 1 << 32


def tx_frequency_hz(heard: int) -> float:
    """An anchor's TX rate when it hears ``heard`` other anchors: 400 / (heard + 1), clamped to 20..50 Hz."""
    return min(max(SYSTEM_TX_FREQ_HZ / (heard + 1), ANCHOR_MIN_TX_FREQ_HZ), ANCHOR_MAX_TX_FREQ_HZ)


@dataclass
class RemoteContext:
    """What an anchor keeps about one remote anchor (``anchorContext_t``)."""

    anchor_id: int
    seq: int = 0
    rx_time: int = 0
    tx_time: int = 0
    distance: int = 0
    distance_update_ms: int = 0
    good: bool = False
    cc: ClockCorrection = field(default_factory=lambda: ClockCorrection(weights=ANCHOR_WEIGHTS))
    """The anchor's clock correction for this remote: remote ticks to own ticks, 0.9 old + 0.1 new."""


class AnchorTx:
    """One transmission: when it was set up, its TX time (unwrapped ticks and true seconds), its content."""

    __slots__ = ("frame", "position", "remotes", "seq", "setup_s", "tx_s", "tx_ticks", "tx_time")

    def __init__(self, setup_s: float, tx_ticks: int, tx_s: float, seq: int, tx_time: int,
                 remotes: tuple[Remote, ...], position: Vec3, frame: bytes) -> None:
        self.setup_s: Final = setup_s
        self.tx_ticks: Final = tx_ticks
        self.tx_s: Final = tx_s
        self.seq: Final = seq
        self.tx_time: Final = tx_time
        """Low 32 bits of ``tx_ticks``."""
        self.remotes: Final = remotes
        """The remote entries, ``(anchor_id, seq, rx_time, tof or None)``."""
        self.position: Final = position
        self.frame: Final = frame

    @property
    def packet(self) -> Tdoa3Packet:
        """The packet as the codec's dataclass (for inspection; ``frame`` holds its bytes)."""
        remotes = tuple(RemoteEntry(*remote) for remote in self.remotes)
        return Tdoa3Packet(self.seq, self.tx_time, remotes, self.position)


class AnchorRadio:
    """One anchor: its schedule, its view of the other anchors, and the packets it sends."""

    def __init__(self, anchor_id: int, position: Vec3, clock: Dw1000Clock,
                 boot_s: float, schedule_rng: np.random.Generator, lists_rng: np.random.Generator,
                 outages: Sequence[tuple[float, float]] = ()) -> None:
        self.anchor_id = anchor_id
        self.position = position
        self.clock = clock
        # A frame is the MAC header, the payload and the position LPP (``tdoa3.pack_frame``): the
        # first and the last are the same in every packet of this anchor, so they are packed once.
        self._header = anchor_header_bytes(anchor_id)
        self._position_lpp = pack_position(position, "tdoa3.position")
        self._delays = Draws(lambda n: schedule_rng.integers(0, DELAY_RANDOM_INTERVAL_MS, n))
        self._lists_rng = lists_rng
        self._outages = sorted(outages)
        """Power-off intervals [off_s, on_s) still ahead (emulator.faults)."""
        self._down: tuple[float, float] | None = None
        """The outage the anchor is in, or is about to enter before its next TX setup."""
        for off_s, on_s in list(self._outages):
            if off_s <= boot_s:  # off before it would have booted: it boots when switched on
                self._outages.remove((off_s, on_s))
                boot_s = max(boot_s, on_s)
        self._boot(boot_s)

    def _boot(self, boot_s: float) -> None:
        """Power-up at ``boot_s``: the firmware's state as ``tdoa3Init`` leaves it."""
        self.boot_s = boot_s
        self._down = None
        self.seq = 0
        self.tx_time = 0
        """Low 32 bits of the latest TX time."""
        self.average_tx_delay_ms = int(1000.0 / ANCHOR_MIN_TX_FREQ_HZ)
        self._next_tx_tick = 0
        self._next_list_update = 0
        self._heard: set[int] = set()
        """The ids heard since the last list update (the firmware counts them; only the ids matter)."""
        self._contexts: dict[int, RemoteContext] = {}
        self._remote_tx: list[RemoteContext] = []
        """The contexts of the remotes a packet reports, in order (the first 8 picked)."""
        self.next_setup_s = self._tick_time(1) if math.isfinite(boot_s) else math.inf
        """True time of the next TX setup: the first tick with ``nextTxTick < now`` (inf: never)."""
        self._enter_outage()

    def _enter_outage(self) -> None:
        """If the next outage starts before the next TX setup, the anchor goes down first: its next
        setup is then the first one after it is switched on again."""
        if self._outages and self._outages[0][0] <= self.next_setup_s:
            self._down = self._outages.pop(0)
            on_s = self._down[1]
            self.next_setup_s = on_s + 1e-3 if math.isfinite(on_s) else math.inf

    def _powered(self, t_s: float) -> bool:
        """Whether the anchor is on at ``t_s`` (booting it first if it was switched on by then)."""
        down = self._down
        if down is None or t_s < down[0]:
            return True
        if t_s < down[1]:
            return False
        self._boot(down[1])
        return True

    # -- MCU time --------------------------------------------------------------------------------
    def _now_ms(self, t_s: float) -> int:
        return math.floor((t_s - self.boot_s) * 1000.0 + 1e-9)

    def _tick_time(self, tick: int) -> float:
        return self.boot_s + tick / 1000.0

    def _event(self, now_ms: int) -> None:
        """The part of every radio event that does not depend on the event: the list update."""
        if now_ms > self._next_list_update:
            self._update_lists(now_ms)
            self._next_list_update = now_ms + LIST_UPDATE_INTERVAL_MS

    def _update_lists(self, now_ms: int) -> None:
        available = sorted(self._heard)
        count = len(available)
        used = [False] * count
        picked: list[int] = []
        if count:
            starts = self._lists_rng.integers(0, count, STORAGE_COUNT).tolist()
            for start in starts:
                for j in range(start, start + count):
                    index = j % count
                    if not used[index]:
                        used[index] = True
                        picked.append(available[index])
                        break
        keep = set(picked)
        for anchor_id in [i for i in self._contexts if i not in keep]:
            del self._contexts[anchor_id]
        for anchor_id in picked:
            if anchor_id not in self._contexts:
                self._contexts[anchor_id] = RemoteContext(anchor_id)
        self._remote_tx = [self._contexts[anchor_id] for anchor_id in picked[:REMOTE_TX_MAX_COUNT]]
        self._heard.clear()
        self.average_tx_delay_ms = int(1000.0 / tx_frequency_hz(count))
        accepted = (now_ms - DISTANCE_VALIDITY_MS) % _UINT32
        for ctx in self._contexts.values():
            if ctx.distance_update_ms < accepted:
                ctx.distance = 0
                ctx.cc = ClockCorrection(weights=ANCHOR_WEIGHTS)

    # -- RX ------------------------------------------------------------------------------------
    def receive(self, t_s: float, rx40: int, sender_id: int, seq: int, tx_time: int,
                remotes: tuple[Remote, ...]) -> None:
        """A TDoA3 packet received at true time ``t_s`` (RX-done event) with RX stamp ``rx40``.

        ``remotes`` are the packet's remote entries; the anchor reads the one about itself, if any.
        """
        if self._down is not None and not self._powered(t_s):
            return
        now_ms = math.floor((t_s - self.boot_s) * 1000.0 + 1e-9)
        self._heard.add(sender_id)
        ctx = self._contexts.get(sender_id)
        if ctx is not None:
            mask = MASK32
            rx = rx40 & mask
            remote_ticks = (tx_time - ctx.tx_time) & mask
            local_ticks = (rx - ctx.rx_time) & mask
            candidate = local_ticks / remote_ticks if remote_ticks else 0.0
            if ctx.cc.update(candidate):
                ctx.good = True
                for anchor_id, remote_seq, remote_rx, _ in remotes:
                    if anchor_id == self.anchor_id:
                        distance = self._distance(ctx, remote_seq, tx_time, remote_rx, rx)
                        if distance > MIN_TOF:
                            ctx.distance = distance
                            ctx.distance_update_ms = now_ms
                        break
            else:
                ctx.good = False
            ctx.rx_time = rx
            ctx.seq = seq
            ctx.tx_time = tx_time
        if now_ms > self._next_list_update:
            self._event(now_ms)

    def _distance(self, ctx: RemoteContext, remote_rx_seq: int, remote_tx: int, remote_rx: int,
                  rx: int) -> int:
        cc = ctx.cc.value
        if remote_rx_seq != self.seq or cc <= 0.0:
            return 0
        mask = MASK32
        local_time = (rx - self.tx_time) & mask
        remote_time = int(((remote_tx - remote_rx) & mask) * cc) & mask
        return (((local_time - remote_time) & mask) // 2) & 0xFFFF

    # -- TX ------------------------------------------------------------------------------------
    def transmit(self) -> AnchorTx:
        """Set up the next packet at ``next_setup_s``; schedules the one after."""
        setup_s = self.next_setup_s
        if self._down is not None:
            self._powered(setup_s)  # the setup after an outage: the anchor boots first
        now_ms = self._now_ms(setup_s)
        self._event(now_ms)
        delay = self.average_tx_delay_ms + int(self._delays.next()) - DELAY_RANDOM_INTERVAL_MS // 2
        self._next_tx_tick = now_ms + delay
        self.next_setup_s = self._tick_time(self._next_tx_tick + 1)
        self._enter_outage()
        system_time = math.floor(self.clock.ticks(setup_s)) & ~(SYSTEM_TIME_GRID - 1)
        tx_ticks = ((system_time + TX_LEAD_TICKS) & ~(SYSTEM_TIME_GRID - 1)) + SYSTEM_TIME_GRID
        tx_time = self.tx_time = tx_ticks & MASK32
        seq = self.seq = (self.seq + 1) & 0x7F
        remotes = self._remote_entries()
        frame = self._header + pack_tdoa3_payload(seq, tx_time, remotes, None) + self._position_lpp
        return AnchorTx(setup_s, tx_ticks, self.clock.time_of(tx_ticks), seq, tx_time, remotes, self.position,
                        frame)

    def _remote_entries(self) -> tuple[Remote, ...]:
        entries: list[Remote] = []
        for ctx in self._remote_tx:
            if ctx.good:
                entries.append((ctx.anchor_id, ctx.seq, ctx.rx_time, ctx.distance or None))
        return tuple(entries)

    # -- inspection ----------------------------------------------------------------------------
    def context(self, anchor_id: int) -> RemoteContext | None:
        """The context kept for a remote anchor, if any (for tests and diagnostics)."""
        return self._contexts.get(anchor_id)


__all__ = ["AnchorRadio", "AnchorTx", "RemoteContext", "tx_frequency_hz"]

# SPDX-License-Identifier: GPL-3.0-or-later
"""Reference tag-side TDoA engine: the oracle for emulated packets (docs/lps_tdoa3.md §4).

Behaves like bitcraze's ``tdoaEngine.c`` with ``lpsTdoa3Tag.c`` (and ``lpsTdoa2Tag.c``) around it,
per packet from anchor An:

1. count stRx; get or create An's slot (stHit / stMiss);
2. store An's remote entries: RX stamp + 7-bit seq (if the stamp is not 0), ToF (if not 0);
3. clock correction from the previous packet of An (:mod:`emulator.clock_correction`); only a
   reliable sample goes on (stTime);
4. if An's clock correction is > 0, pick Ar among An's valid remote rows: An's reported seq
   for Ar must equal the seq of the last Ar packet the tag stored, and An must hold a valid ToF
   for Ar. "random" starts at an offset incremented on every call (uint8) and takes the first
   match; "youngest" takes the match whose slot was updated last. A looked-up candidate without
   a slot gets one (stFound on success);
5. TDoA in tag ticks = trunc32(rx_An^T - rx_Ar^T) - cc * (tof_ArAn + trunc32(tx_An - rx_Ar^An)),
   converted to int64 like the C (truncation toward zero), then distanceDiff = c * TDoA / F =
   d(T, An) - d(T, Ar);
6. enqueue only if both positions were stored within 2 s (stEst); then store An's RX/TX/seq and
   the appended LPP position.

Two later upstream rejections (docs/lps_tdoa3.md §4.4) can be switched on (both in
``bitcraze/crazyflie-firmware`` tdoaEngine.c since 2026): ``reject_stale_remote`` (PR #1705) skips a
candidate Ar whose packet reached the tag a full 32-bit wrap (minus a 2^20-tick margin) or more
before An's; without it the engine aliases such pairs into errors of 2^32 * (cc - 1) ticks, about
20 m per ppm. ``geometry_limit`` (PR #1650, upstream 0.85; random matching only) skips a candidate
whose |distanceDiff| is not below that fraction of the anchors' separation (computed in float32),
or whose positions are unknown. Skipped candidates are counted and the walk goes on.

Everything is in the object, time is the caller's ``now_ms`` (the tag's millisecond tick) and the
tag's own RX stamps are 40-bit ticks. Not modelled: the hybrid-mode exclusion of the CF's own id
(it is off unless the tag itself transmits) and the estimator-side outlier filter.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from emulator.clock_correction import candidate_ratio
from emulator.codecs import Frame
from emulator.codecs.mac import anchor_address
from emulator.codecs.tdoa2 import ANCHOR_COUNT, Tdoa2Packet
from emulator.codecs.tdoa3 import Tdoa3Packet
from emulator.constants import DW_TICK_HZ, MASK32, MASK40, SPEED_OF_LIGHT
from emulator.tdoa_storage import AnchorSlot, AnchorStorage
from emulator.types import Vec3

MEASUREMENT_NOISE_STD = 0.15
"""``TDOA_ENGINE_MEASUREMENT_NOISE_STD`` and the default of the ``tdoa3.stddev`` param, metres."""
UPSTREAM_GEOMETRY_LIMIT = 0.85
"""``TDOA_ENGINE_DEFAULT_DISTANCE_RATIO_LIMIT`` of PR #1650."""
REMOTE_RX_MAX_AGE_MARGIN = 0x0010_0000
"""``TDOA_ENGINE_REMOTE_RX_MAX_AGE_MARGIN`` of PR #1705, ticks."""


@dataclass(frozen=True)
class TdoaMeasurement:
    """What the engine hands to the estimator (``tdoaMeasurement_t``), float32 values as floats.

    Index 0 is Ar, index 1 is An (the sender of the packet just processed).
    """

    anchor_ids: tuple[int, int]
    anchor_positions: tuple[Vec3, Vec3]
    distance_diff: float
    """d(T, An) - d(T, Ar), metres."""
    std_dev: float


@dataclass
class TdoaStats:
    """The ``tdoaEngine.st*`` events as plain counts (the firmware logs them as rates)."""

    st_rx: int = 0
    """Packets received, of any type."""
    st_est: int = 0
    """Measurements sent to the estimator."""
    st_time: int = 0
    """Reliable clock-correction samples."""
    st_found: int = 0
    """Packets for which a matching Ar was found."""
    st_cc: int = 0
    """Reliable clock-correction samples of the anchor ``log_id``."""
    st_hit: int = 0
    """Packets whose sender already had a slot."""
    st_miss: int = 0
    """Packets whose sender needed a new slot."""
    remote_rx_wrap_rejected: int = 0
    """Candidates skipped by ``reject_stale_remote`` (upstream ``remoteRxWrapRejected``)."""
    geometry_rejected: int = 0
    """Candidates skipped by ``geometry_limit`` (upstream ``geometryRejected``)."""


class TdoaEngine:
    """One tag's TDoA engine. ``match``: "random" (TDoA3 default) or "youngest" (TDoA2 default).

    ``reject_stale_remote`` and ``geometry_limit`` switch on the upstream rejections described in
    the module docstring (off by default: the engine of docs/lps_tdoa3.md §4).
    """

    def __init__(
        self,
        match: Literal["random", "youngest"] = "random",
        std_dev: float = MEASUREMENT_NOISE_STD,
        log_id: int = 0,
        *,
        reject_stale_remote: bool = False,
        geometry_limit: float | None = None,
    ) -> None:
        if match not in ("random", "youngest"):
            raise ValueError(f"match: must be 'random' or 'youngest', got {match!r}")
        if geometry_limit is not None and not geometry_limit > 0.0:
            raise ValueError(f"geometry_limit: must be > 0 or None, got {geometry_limit}")
        self.match = match
        self.reject_stale_remote = reject_stale_remote
        self.geometry_limit = geometry_limit
        self.std_dev = float(np.float32(std_dev))
        self.log_id = log_id
        self.storage = AnchorStorage()
        self.stats = TdoaStats()
        self.last_reliable = False
        """Whether the last processed packet gave a reliable clock-correction sample."""
        self._offset = 0

    def process_frame(self, rx_ticks: int, frame: Frame, now_ms: int) -> TdoaMeasurement | None:
        """The TDoA3 tag's receive callback: every frame counts in stRx, only TDoA3 is processed."""
        self.stats.st_rx += 1
        self.last_reliable = False
        if isinstance(frame.body, Tdoa3Packet):
            return self._tdoa3(rx_ticks, frame.header.source_id, frame.body, now_ms)
        return None

    def process_tdoa3(
        self, rx_ticks: int, source_id: int, packet: Tdoa3Packet, now_ms: int
    ) -> TdoaMeasurement | None:
        """Process a TDoA3 packet from anchor ``source_id`` received at tag stamp ``rx_ticks``."""
        self.stats.st_rx += 1
        self.last_reliable = False
        return self._tdoa3(rx_ticks, source_id, packet, now_ms)

    def process_tdoa2(
        self, rx_ticks: int, source_address: int, packet: Tdoa2Packet, now_ms: int
    ) -> TdoaMeasurement | None:
        """Process a TDoA2 packet as ``lpsTdoa2Tag.c`` does; needs the full 64-bit source address.

        Only anchor ids 0..7 are processed, and the appended position is taken only if the source
        address is exactly 0xBCCF00000000000N.
        """
        self.stats.st_rx += 1
        self.last_reliable = False
        _check_inputs(rx_ticks, now_ms)
        anchor = source_address & 0xFF
        if anchor >= ANCHOR_COUNT:
            return None
        slot = self._slot_for_packet(anchor, now_ms)
        for remote in range(ANCHOR_COUNT):
            if remote == anchor:
                continue
            if packet.timestamps[remote] != 0:
                slot.set_remote_rx(remote, packet.timestamps[remote], packet.seqs[remote] & 0x7F, now_ms)
            if packet.distances[remote] != 0:
                slot.set_tof(remote, packet.distances[remote], now_ms)
        tx_time = packet.timestamps[anchor]
        measurement = self._process(slot, tx_time, rx_ticks, now_ms)
        slot.set_rx_tx(rx_ticks, tx_time, packet.seqs[anchor] & 0x7F, now_ms)
        if packet.position is not None and source_address == anchor_address(anchor):
            slot.set_position(packet.position, now_ms)
        return measurement

    # -- the engine ----------------------------------------------------------------------------
    def _tdoa3(
        self, rx_ticks: int, source_id: int, packet: Tdoa3Packet, now_ms: int
    ) -> TdoaMeasurement | None:
        _check_inputs(rx_ticks, now_ms)
        if not 0 <= source_id <= 0xFF:
            raise ValueError(f"source_id: must be an anchor id 0..255, got {source_id}")
        slot = self._slot_for_packet(source_id, now_ms)
        for entry in packet.remotes:
            if entry.rx_time != 0:
                slot.set_remote_rx(entry.anchor_id, entry.rx_time, entry.seq & 0x7F, now_ms)
            if entry.tof:
                slot.set_tof(entry.anchor_id, entry.tof, now_ms)
        measurement = self._process(slot, packet.tx_time, rx_ticks, now_ms)
        slot.set_rx_tx(rx_ticks, packet.tx_time, packet.seq & 0x7F, now_ms)
        if packet.position is not None:
            slot.set_position(packet.position, now_ms)
        return measurement

    def _slot_for_packet(self, anchor_id: int, now_ms: int) -> AnchorSlot:
        slot, existed = self.storage.get_create(anchor_id, now_ms)
        if existed:
            self.stats.st_hit += 1
        else:
            self.stats.st_miss += 1
        return slot

    def _process(self, slot: AnchorSlot, tx_an: int, rx_an: int, now_ms: int) -> TdoaMeasurement | None:
        if slot.rx_time == 0 or slot.tx_time == 0:
            return None
        reliable = slot.clock.update(candidate_ratio(rx_an, slot.rx_time, tx_an, slot.tx_time))
        self.last_reliable = reliable
        if not reliable:
            return None
        self.stats.st_time += 1
        if slot.anchor_id == self.log_id:
            self.stats.st_cc += 1
        if slot.clock.value <= 0.0:
            return None
        if self.match == "random":
            found = self._match_random(slot, tx_an, rx_an, now_ms)
        else:
            found = self._match_youngest(slot, tx_an, rx_an, now_ms)
        if found is None:
            return None
        other, distance_diff = found
        self.stats.st_found += 1
        position_ar = other.position_at(now_ms)
        position_an = slot.position_at(now_ms)
        if position_ar is None or position_an is None:
            return None
        self.stats.st_est += 1
        return TdoaMeasurement(
            (other.anchor_id, slot.anchor_id),
            (position_ar, position_an),
            float(np.float32(distance_diff)),
            self.std_dev,
        )

    def _match_random(
        self, slot: AnchorSlot, tx_an: int, rx_an: int, now_ms: int
    ) -> tuple[AnchorSlot, float] | None:
        self._offset = (self._offset + 1) & 0xFF
        candidates = slot.remote_seqs(now_ms)
        count = len(candidates)
        for i in range(self._offset, self._offset + count):
            remote_id, seq = candidates[i % count]
            other, existed = self.storage.get_create(remote_id, now_ms)
            if not (existed and seq == other.seq and slot.tof(remote_id, now_ms)):
                continue
            if self._is_stale(other, rx_an):
                continue
            distance_diff = self._distance_diff(other, slot, tx_an, rx_an, now_ms)
            limit = self.geometry_limit
            if limit is not None and not _geometry_ok(slot, other, distance_diff, limit, now_ms):
                self.stats.geometry_rejected += 1
                continue
            return other, distance_diff
        return None

    def _match_youngest(
        self, slot: AnchorSlot, tx_an: int, rx_an: int, now_ms: int
    ) -> tuple[AnchorSlot, float] | None:
        youngest_ms = 0
        best: int | None = None
        for remote_id, seq in slot.remote_seqs(now_ms):
            if not slot.tof(remote_id, now_ms):
                continue
            other, existed = self.storage.get_create(remote_id, now_ms)
            if existed and other.last_update_ms > youngest_ms and seq == other.seq:
                if self._is_stale(other, rx_an):
                    continue
                youngest_ms = other.last_update_ms
                best = remote_id
        if best is None:
            return None
        other = self.storage.get_create(best, now_ms)[0]
        return other, self._distance_diff(other, slot, tx_an, rx_an, now_ms)

    def _is_stale(self, other: AnchorSlot, rx_an: int) -> bool:
        """PR #1705: Ar's packet reached the tag too long before An's for 32-bit stamps."""
        if not self.reject_stale_remote:
            return False
        if (rx_an - other.rx_time) & MASK40 < MASK32 - REMOTE_RX_MAX_AGE_MARGIN:
            return False
        self.stats.remote_rx_wrap_rejected += 1
        return True

    @staticmethod
    def _distance_diff(other: AnchorSlot, slot: AnchorSlot, tx_an: int, rx_an: int, now_ms: int) -> float:
        tof_ar_an = slot.tof(other.anchor_id, now_ms)
        rx_ar_by_an = slot.remote_rx_time(other.anchor_id, now_ms)
        delta_tx_ar_to_tx_an = tof_ar_an + ((tx_an - rx_ar_by_an) & MASK32)
        tdoa_ticks = int(((rx_an - other.rx_time) & MASK32) - delta_tx_ar_to_tx_an * slot.clock.value)
        return SPEED_OF_LIGHT * tdoa_ticks / DW_TICK_HZ


def _geometry_ok(slot: AnchorSlot, other: AnchorSlot, distance_diff: float, limit: float,
                 now_ms: int) -> bool:
    """PR #1650: |distanceDiff| / |p_An - p_Ar| below ``limit``, in float32 like the original."""
    position_an = slot.position_at(now_ms)
    position_ar = other.position_at(now_ms)
    if position_an is None or position_ar is None:
        return False
    separation = np.float32(0.0)
    for a, b in zip(position_an, position_ar, strict=True):
        separation += np.square(np.float32(a) - np.float32(b))
    if separation <= 0.0:
        return False
    ratio = np.square(np.float32(distance_diff)) / separation
    return bool(ratio < np.square(np.float32(limit)))


def _check_inputs(rx_ticks: int, now_ms: int) -> None:
    if not 0 <= rx_ticks <= MASK40:
        raise ValueError(f"rx_ticks: must be a 40-bit DW1000 stamp, got {rx_ticks}")
    if now_ms < 0:
        raise ValueError(f"now_ms: must be >= 0, got {now_ms}")

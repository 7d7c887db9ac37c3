# SPDX-License-Identifier: GPL-3.0-or-later
"""The tag's per-anchor storage (docs/lps_tdoa3.md §4 steps 2, 3 and 8).

Behaves like bitcraze's ``tdoaStorage.c``: 16 anchor slots; when none is free the slot with the
oldest last-update time is wiped and reused. Each slot keeps the anchor's last RX/TX stamps and
seq, its clock correction, its position with the time it was stored, and two 16-row tables of
what the anchor reported about others: RX stamp + 7-bit seq (valid 30 ms) and ToF (valid 2 s).
A row is valid while ``end_of_life > now``; a new id takes the row with the earliest end of life.
Lookups stop at the first row with the id, valid or not, as the original does.

Slots are wiped *in place*, so a caller holding a slot that gets reused sees the new anchor,
exactly as the C code's pointer into its static array would.
"""

from __future__ import annotations

from dataclasses import dataclass

from emulator.clock_correction import ClockCorrection
from emulator.types import Vec3

ANCHOR_STORAGE_COUNT = 16
REMOTE_ANCHOR_DATA_COUNT = 16
TOF_PER_ANCHOR_COUNT = 16
REMOTE_DATA_VALIDITY_MS = 30
TOF_VALIDITY_MS = 2000
POSITION_VALIDITY_MS = 2000
_NEVER = 0xFFFFFFFF


@dataclass
class _Row:
    """One row of a remote table: the remote anchor's id, the value, its seq, and end of life."""

    remote_id: int = 0
    value: int = 0
    seq: int = 0
    end_of_life_ms: int = 0


def _row_to_update(table: list[_Row], remote_id: int) -> _Row:
    """The row holding ``remote_id``, else the one that expires first (row 0 if all equal)."""
    chosen = table[0]
    oldest = _NEVER
    for row in table:
        if row.remote_id == remote_id:
            return row
        if row.end_of_life_ms < oldest:
            oldest = row.end_of_life_ms
            chosen = row
    return chosen


def _valid_row(table: list[_Row], remote_id: int, now_ms: int) -> _Row | None:
    for row in table:
        if row.remote_id == remote_id:
            return row if row.end_of_life_ms > now_ms else None
    return None


class AnchorSlot:
    """Everything the tag remembers about one anchor."""

    def __init__(self) -> None:
        self.wipe(0)
        self.initialized = False

    def wipe(self, anchor_id: int) -> None:
        """Zero the slot and give it to ``anchor_id``."""
        self.initialized = True
        self.anchor_id = anchor_id
        self.rx_time = 0
        self.tx_time = 0
        self.seq = 0
        self.last_update_ms = 0
        self.clock = ClockCorrection()
        self.position: Vec3 = (0.0, 0.0, 0.0)
        self.position_ms = 0
        self.remote_rx = [_Row() for _ in range(REMOTE_ANCHOR_DATA_COUNT)]
        self.remote_tof = [_Row() for _ in range(TOF_PER_ANCHOR_COUNT)]

    def set_rx_tx(self, rx_time: int, tx_time: int, seq: int, now_ms: int) -> None:
        """Store this packet's tag RX stamp (40-bit), the anchor's TX stamp, its seq, the time."""
        self.rx_time = rx_time
        self.tx_time = tx_time
        self.seq = seq
        self.last_update_ms = now_ms

    def set_remote_rx(self, remote_id: int, rx_time: int, seq: int, now_ms: int) -> None:
        row = _row_to_update(self.remote_rx, remote_id)
        row.remote_id, row.value, row.seq = remote_id, rx_time, seq
        row.end_of_life_ms = now_ms + REMOTE_DATA_VALIDITY_MS

    def remote_rx_time(self, remote_id: int, now_ms: int) -> int:
        """The anchor's RX stamp of ``remote_id``'s last packet, 0 if none is valid."""
        row = _valid_row(self.remote_rx, remote_id, now_ms)
        return 0 if row is None else row.value

    def remote_seqs(self, now_ms: int) -> list[tuple[int, int]]:
        """(remote id, seq) of every valid remote RX row, in table order."""
        return [(row.remote_id, row.seq) for row in self.remote_rx if row.end_of_life_ms > now_ms]

    def set_tof(self, remote_id: int, tof: int, now_ms: int) -> None:
        row = _row_to_update(self.remote_tof, remote_id)
        row.remote_id, row.value = remote_id, tof
        row.end_of_life_ms = now_ms + TOF_VALIDITY_MS

    def tof(self, remote_id: int, now_ms: int) -> int:
        """The anchor's ToF to ``remote_id`` in its own ticks, 0 if none is valid."""
        row = _valid_row(self.remote_tof, remote_id, now_ms)
        return 0 if row is None else row.value

    def set_position(self, position: Vec3, now_ms: int) -> None:
        self.position = position
        self.position_ms = now_ms

    def position_at(self, now_ms: int) -> Vec3 | None:
        """The position if stored less than 2 s ago, else None.

        Like the original's signed comparison, a never-set position (time 0) counts as fresh
        during the first 2 s after start.
        """
        return self.position if self.position_ms > now_ms - POSITION_VALIDITY_MS else None


class AnchorStorage:
    """The 16 anchor slots."""

    def __init__(self) -> None:
        self.slots = [AnchorSlot() for _ in range(ANCHOR_STORAGE_COUNT)]

    def get_create(self, anchor_id: int, now_ms: int) -> tuple[AnchorSlot, bool]:
        """The slot of ``anchor_id`` and True; or a new (free or oldest) wiped slot and False."""
        oldest_time = now_ms
        oldest: AnchorSlot = self.slots[0]
        free: AnchorSlot | None = None
        for slot in self.slots:
            if slot.initialized:
                if slot.anchor_id == anchor_id:
                    return slot, True
                if slot.last_update_ms < oldest_time:
                    oldest_time = slot.last_update_ms
                    oldest = slot
            elif free is None:
                free = slot
        chosen = oldest if free is None else free
        chosen.wipe(anchor_id)
        return chosen, False

# SPDX-License-Identifier: GPL-3.0-or-later
"""The formation-table blob of ``firmware/core/FORMATION_TABLE.md`` (version 1), bench side.

:func:`encode_table` writes the blob the DUT's core validates with ``fc_table_upload``; the
bench uploads it with a TABLE link frame (``firmware/LINK_FRAMES.md`` §4). Every field is checked
here first, so a bad formation is refused before a run starts, naming the field.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

from emulator.formation import Formation

MAGIC = b"FCTB"
VERSION = 1
MAX_AGENTS = 16
HEADER_LEN = 24
CRC_LEN = 4


class TableError(ValueError):
    """A formation that cannot be encoded; ``field`` names the offending part."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"formation table {field}: {reason}")
        self.field = field
        self.reason = reason


def table_length(n: int, d: int, leaders: int) -> int:
    """Bytes of a table with n agents, dimension d and that many leaders, CRC included."""
    return HEADER_LEN + 2 * n + 4 * (n * n + n * d + leaders * d) + CRC_LEN


def _floats(values: np.ndarray) -> bytes:
    flat = np.asarray(values, dtype=np.float64).ravel()
    return struct.pack(f"<{flat.size}f", *flat.tolist())


def encode_table(formation: Formation) -> bytes:
    """The table blob of ``formation``: ids, roles, stress entries, nominal shape, the leaders'
    set-points in increasing agent index, altitude (d = 2; 0 for d = 3), gain and speed limit.

    A Formation's ids, d and values are already checked (one-byte ids, finite entries); what is
    left is the firmware's fixed maximum of agents."""
    n, d = len(formation.ids), formation.d
    if not 1 <= n <= MAX_AGENTS:
        raise TableError("n", f"{n} agents, the firmware's table holds 1..{MAX_AGENTS}")
    order = sorted(range(len(formation.leaders)), key=lambda k: formation.leaders[k])
    leaders = [formation.leaders[k] for k in order]
    targets = np.asarray(formation.leader_targets, dtype=np.float64)[order]
    altitude = formation.altitude if d == 2 else 0.0
    speed_limit = 0.0 if formation.speed_limit is None else formation.speed_limit
    total = table_length(n, d, len(leaders))
    roles = bytes(1 if i in leaders else 0 for i in range(n))
    blob = (MAGIC + bytes([VERSION, n, d, 0])
            + struct.pack("<HHfff", total, 0, altitude, formation.gain, speed_limit)
            + bytes(formation.ids) + roles
            + _floats(formation.weights) + _floats(formation.nominal) + _floats(targets))
    return blob + struct.pack("<I", zlib.crc32(blob))


__all__ = ["TableError", "encode_table", "table_length"]

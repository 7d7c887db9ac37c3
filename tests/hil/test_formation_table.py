# SPDX-License-Identifier: GPL-3.0-or-later
"""The formation-table encoder against firmware/core/FORMATION_TABLE.md's golden vector."""

from __future__ import annotations

import re
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest

from emulator.formation import Formation, load_formation
from hil.link.formation_table import TableError, encode_table, table_length

SPEC = Path(__file__).resolve().parents[2] / "firmware" / "core" / "FORMATION_TABLE.md"


def golden_bytes() -> bytes:
    text = SPEC.read_text(encoding="utf-8")
    block = text.split("## Example (golden vector)", 1)[1].split("```", 2)[1]
    return bytes.fromhex(" ".join(re.findall(r"\b[0-9a-f]{2}\b", block)))


def test_golden_vector_of_the_spec() -> None:
    v = np.array([1.0, -1.0, 1.0, -1.0])
    square = Formation(
        name="golden", d=2, ids=(0x18, 0x19, 0x20, 0x26), leaders=(0, 1, 3),
        nominal=np.array([[-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0], [1.0, 1.0]]),
        leader_targets=np.array([[-0.75, 0.75], [-0.75, -0.75], [0.75, 0.75]]),
        weights=np.outer(v, v), altitude=1.5, gain=1.0)
    blob = encode_table(square)
    expected = golden_bytes()
    assert len(expected) == 156
    assert blob == expected
    assert struct.unpack_from("<I", blob, len(blob) - 4)[0] == 0xB367E45D


def test_five_drone_table_layout() -> None:
    five = load_formation("five")
    blob = encode_table(five)
    n, d, leaders = 5, 2, 3
    assert len(blob) == table_length(n, d, leaders) == struct.unpack_from("<H", blob, 8)[0]
    assert blob[:8] == b"FCTB" + bytes([1, n, d, 0])
    assert blob[24:29] == bytes(five.ids)
    assert blob[29:34] == bytes([1, 1, 1, 0, 0])
    weights = np.array(struct.unpack_from(f"<{n * n}f", blob, 34)).reshape(n, n)
    assert np.allclose(weights, five.weights, rtol=1e-7, atol=0)
    assert struct.unpack_from("<I", blob, len(blob) - 4)[0] == zlib.crc32(blob[:-4])


def test_leader_targets_are_written_in_increasing_agent_index() -> None:
    five = load_formation("five")
    reordered = Formation(name="r", d=2, ids=five.ids, leaders=(2, 0, 1), nominal=five.nominal,
                          leader_targets=five.leader_targets[[2, 0, 1]], weights=five.weights,
                          altitude=five.altitude)
    assert encode_table(reordered) == encode_table(five)


def test_more_agents_than_the_firmware_holds_are_refused() -> None:
    n = 17
    nominal = np.column_stack([np.arange(n, dtype=float), np.arange(n, dtype=float) ** 2])
    big = Formation(name="big", d=2, ids=tuple(range(1, n + 1)), leaders=(0, 1, 2), nominal=nominal,
                    leader_targets=nominal[:3], weights=np.zeros((n, n)), altitude=1.0)
    with pytest.raises(TableError, match="table n: 17 agents"):
        encode_table(big)

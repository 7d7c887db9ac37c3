# SPDX-License-Identifier: GPL-3.0-or-later
"""Device identities: the names the emulator writes, what they parse back to, and the codes that seed
each device's random streams (which must never change: every recording depends on them)."""

from __future__ import annotations

import pytest

from emulator.device import MAX_RADIO_ID, DeviceId, agent_name, anchor_name


def test_names_are_the_recorded_spellings() -> None:
    assert anchor_name(3) == "A3" and DeviceId("anchor", 3).name == "A3"
    assert agent_name(0x26) == "0x26" and agent_name(0x2A) == "0x2A" and agent_name(7) == "0x07"
    assert DeviceId("agent", 0x2A).name == "0x2A"


@pytest.mark.parametrize(("name", "device"), [
    ("A0", DeviceId("anchor", 0)),
    ("A7", DeviceId("anchor", 7)),
    ("A255", DeviceId("anchor", MAX_RADIO_ID)),
    ("0x26", DeviceId("agent", 0x26)),
    ("0x2A", DeviceId("agent", 0x2A)),
    ("0xFF", DeviceId("agent", 0xFF)),
])
def test_every_written_name_parses_back(name: str, device: DeviceId) -> None:
    assert DeviceId.parse(name) == device
    assert device.name == name


@pytest.mark.parametrize(("name", "canonical"), [("0x2a", "0x2A"), ("0X26", "0x26"), ("0x7", "0x07"),
                                                 ("A03", "A3")])
def test_other_spellings_parse_to_the_written_name(name: str, canonical: str) -> None:
    assert DeviceId.parse(name).name == canonical


@pytest.mark.parametrize("name", ["", "A", "a3", "B3", "A-1", "A256", "A1000", "A3 ", "0x", "0x123", "0xG1",
                                  "26", "x26", " 0x26", "A٣"])
def test_anything_else_is_refused(name: str) -> None:
    with pytest.raises(ValueError, match="neither an anchor"):
        DeviceId.parse(name)


def test_ids_are_one_byte() -> None:
    with pytest.raises(ValueError, match="device id"):
        DeviceId("agent", MAX_RADIO_ID + 1)
    with pytest.raises(ValueError, match="device id"):
        DeviceId("anchor", -1)


def test_codes_tell_anchors_from_agents() -> None:
    assert DeviceId.parse("A3").code == 3
    assert DeviceId.parse("0x26").code == 0x126
    codes = {DeviceId(kind, i).code for kind in ("anchor", "agent") for i in range(MAX_RADIO_ID + 1)}
    assert len(codes) == 2 * (MAX_RADIO_ID + 1)

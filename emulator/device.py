# SPDX-License-Identifier: GPL-3.0-or-later
"""Device identities: anchors ``"A3"``, agents (emulated drones and the DUT) ``"0x26"``.

A device is named by a string throughout the emulator and the recordings: the world keys its tables
by it, every reception carries it, and topic names (``/truth/0x26``) and the provenance are written
with it. This module is the one place that writes those names (:func:`anchor_name`,
:func:`agent_name`) and reads them back (:meth:`DeviceId.parse`), so nothing else tells an anchor
from an agent by looking at the string. The event loop keeps the plain strings; names are parsed
where they come in (fixtures, recordings, reports).
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass
from typing import Final, Literal

MAX_RADIO_ID: Final = 0xFF
"""Anchor ids and agent radio ids are one byte on air (TDoA3 anchor id, P2P source address low byte)."""
_AGENT_CODE: Final = 0x100
"""Added to an agent's radio id in :attr:`DeviceId.code`, so that no agent shares a code with an anchor."""

DeviceKind = Literal["anchor", "agent"]
_NAME: Final = re.compile(r"A([0-9]{1,3})|0[xX]([0-9A-Fa-f]{1,2})")


def anchor_name(anchor_id: int) -> str:
    """Device name of an anchor: ``"A3"``."""
    return f"A{anchor_id}"


def agent_name(radio_id: int) -> str:
    """Device name of an agent (emulated drone or DUT), its radio id: ``"0x26"``, ``"0x2A"``."""
    return f"0x{radio_id:02X}"


@dataclass(frozen=True)
class DeviceId:
    """One device: an anchor (by its anchor id) or an agent (by its radio id), both 0-255."""

    kind: DeviceKind
    id: int

    def __post_init__(self) -> None:
        if not 0 <= self.id <= MAX_RADIO_ID:
            raise ValueError(f"device id: {self.id} is not in [0, {MAX_RADIO_ID}]")

    @staticmethod
    def parse(name: str) -> DeviceId:
        """The device a name stands for: ``"A3"`` (anchor, decimal id) or ``"0x26"`` (agent, one or
        two hex digits, either case); ValueError otherwise. :attr:`name` spells it the one way the
        emulator writes it."""
        return _parse(name)

    @property
    def name(self) -> str:
        """``"A3"`` or ``"0x26"``: the name the emulator and the recordings use."""
        return anchor_name(self.id) if self.kind == "anchor" else agent_name(self.id)

    @property
    def code(self) -> int:
        """A stable integer per device (seeds the device's random streams): anchors their id, agents
        0x100 + their radio id."""
        return self.id if self.kind == "anchor" else _AGENT_CODE + self.id


@functools.lru_cache(maxsize=1024)
def _parse(name: str) -> DeviceId:
    match = _NAME.fullmatch(name)
    if match is not None:
        anchor, agent = match.groups()
        if anchor is None:
            return DeviceId("agent", int(agent, 16))
        if int(anchor) <= MAX_RADIO_ID:
            return DeviceId("anchor", int(anchor))
    raise ValueError(f"device name: {name!r} is neither an anchor \"A<id>\" nor an agent \"0xNN\" "
                     f"(ids 0-{MAX_RADIO_ID})")


__all__ = ["MAX_RADIO_ID", "DeviceId", "DeviceKind", "agent_name", "anchor_name"]

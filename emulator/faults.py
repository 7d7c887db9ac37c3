# SPDX-License-Identifier: GPL-3.0-or-later
"""The fault library's mechanics: anchors that power off and on, bursts of P2P loss, pinned clocks.

A scenario states its faults (``emulator.scenario``: ``[[event]]`` kinds ``anchor_off``,
``anchor_on`` and ``p2p_loss``, and ``[clocks] drift_ppm``); the world applies them
(``emulator.world``, ``emulator.anchor_radio``):

- ``anchor_off`` / ``anchor_on`` (``anchor = <id>``): the anchor is powered off, then on. Off, it
  neither transmits nor receives. On, its firmware starts afresh as at power-up (``tdoa3Init`` of
  ``bitcraze/lps-node-firmware:src/uwb_tdoa_anchor3.c``: sequence number 0, no contexts, 20 Hz
  until its first list update, MCU ticks counted from the power-up). An anchor whose first event
  is ``anchor_on`` is off from the start, the anchors' warm-up included: it joins the running
  system late. Nothing else is done to the other anchors: they keep listing the silent anchor's
  last sequence number and RX stamp (``isDataGoodForTransmission`` stays set) until a list update
  finds it unheard for a whole 1 s period, i.e. for 1 to 2 s, and forget its distance 2 s after
  its last ToF (docs/lps_tdoa3.md §5, §2.1), exactly as the anchor model does for any anchor that
  goes quiet. The anchor's DW1000 clock runs on through the outage (on real hardware the counter
  restarts at power-up): every on-air stamp is taken modulo 2^32 (67.1 ms) and every receiver
  needs two packets less than that apart before it trusts a clock ratio (docs/lps_tdoa3.md §3,
  §4 step 4), so no receiver can tell the two apart across an outage (inference).
- ``p2p_loss`` (``duration_s``, ``probability``, optional ``agent``): from ``t_s`` for
  ``duration_s`` every P2P frame (0xF1, the emulated agents' and the DUT's) is lost at each of its
  receivers with ``probability``, on top of the channel's own losses; with ``agent`` only at that
  receiver. Each receiver draws from its own seeded Generator, one draw per P2P frame arriving
  within a burst, so a burst leaves every other draw of the run unchanged.
- ``[clocks] drift_ppm = { A0 = 20.0, "0x26" = -20.0 }``: those devices' clocks get that drift
  instead of a uniform draw (within ``max_drift_ppm``; the other devices still draw theirs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final, Literal

from emulator.channel import Draws, generator
from emulator.device import DeviceId

AnchorPowerKind = Literal["anchor_off", "anchor_on"]
FAULT_KINDS: Final = ("anchor_off", "anchor_on", "p2p_loss")
"""The ``[[event]]`` kinds that are faults (the others act on emulated agents: emulator.neighbours)."""
P2P_LOSS_PURPOSE: Final = 20
"""Spawn-key purpose of the P2P burst draws (beside emulator.channel.Purpose, whose values are below)."""


@dataclass(frozen=True)
class AnchorPower:
    """Anchor ``anchor`` (its id) is switched off or on at ``t_s``."""

    t_s: float
    anchor: int
    kind: AnchorPowerKind

    def text(self) -> str:
        """As ``/events`` shows it: ``anchor_off A3``."""
        return f"{self.kind} {DeviceId('anchor', self.anchor).name}"


@dataclass(frozen=True)
class P2pLoss:
    """A burst of P2P loss: from ``t_s`` for ``duration_s``, each P2P reception lost with
    ``probability`` at ``receiver`` (a device name such as ``"0x26"``), or at every receiver (None)."""

    t_s: float
    duration_s: float
    probability: float
    receiver: str | None = None

    def text(self) -> str:
        """As ``/events`` shows it: ``p2p_loss 1 s at p = 0.9 (every receiver)``."""
        where = self.receiver if self.receiver is not None else "every receiver"
        return f"p2p_loss {self.duration_s:g} s at p = {self.probability:g} ({where})"


@dataclass(frozen=True)
class Faults:
    """Every fault of one scenario (none by default)."""

    anchor_power: tuple[AnchorPower, ...] = ()
    """In time order."""
    p2p_losses: tuple[P2pLoss, ...] = ()
    """In time order."""
    clock_drift_ppm: tuple[tuple[str, float], ...] = ()
    """Pinned drifts: (device name as ``"A3"`` or ``"0x26"``, ppm)."""

    def pinned_drift(self, device: str) -> float | None:
        """The drift pinned for ``device``, or None (it draws its own)."""
        return dict(self.clock_drift_ppm).get(device)

    def outages(self, anchor: int) -> tuple[tuple[float, float], ...]:
        """The anchor's off intervals [off_s, on_s): -inf when it is off from the start, +inf when it
        never comes back."""
        intervals: list[tuple[float, float]] = []
        off: float | None = None
        for event in self.anchor_power:
            if event.anchor != anchor:
                continue
            if event.kind == "anchor_off":
                off = event.t_s
            else:
                intervals.append((-math.inf if off is None else off, event.t_s))
                off = None
        if off is not None:
            intervals.append((off, math.inf))
        return tuple(intervals)

    def timeline(self) -> list[tuple[float, str]]:
        """(t_s, text) of every fault event, for ``/events``."""
        found = [(e.t_s, e.text()) for e in self.anchor_power] + [(b.t_s, b.text()) for b in self.p2p_losses]
        return sorted(found, key=lambda item: item[0])


class P2pBursts:
    """The P2P bursts of a run: whether one P2P reception is lost to a burst."""

    def __init__(self, losses: tuple[P2pLoss, ...], seed: int) -> None:
        self._losses = losses
        self._seed = seed
        self._draws: dict[str, Draws] = {}

    def lost(self, receiver: str, t_s: float) -> bool:
        """A P2P frame arriving at ``receiver`` at ``t_s``: True if a burst takes it."""
        for burst in self._losses:
            if burst.t_s <= t_s < burst.t_s + burst.duration_s and burst.receiver in (None, receiver):
                return self._uniform(receiver).next() < burst.probability
        return False

    def _uniform(self, receiver: str) -> Draws:
        found = self._draws.get(receiver)
        if found is None:
            rng = generator(self._seed, P2P_LOSS_PURPOSE, DeviceId.parse(receiver).code)
            found = self._draws[receiver] = Draws(rng.random)
        return found


__all__ = ["FAULT_KINDS", "AnchorPower", "AnchorPowerKind", "Faults", "P2pBursts", "P2pLoss"]

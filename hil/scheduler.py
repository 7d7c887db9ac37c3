# SPDX-License-Identifier: GPL-3.0-or-later
"""Moving the DUT through time: lockstep windows (SITL) or wall-clock injection (hardware).

Both schedulers take one window of the world at a time - the frames the DUT receives in
(previous end, ``t_end_s``], with ``positioning = ideal`` its true state, and its body states
for the IMU (PLANT_STATE, sent only to a DUT whose HELLO_ACK announced the capability,
:attr:`_Base.plant_state`) - and return what the DUT sent back in that window (:class:`Window`).

- :class:`LockstepScheduler` sends the window's UWB_RX (and IDEAL_POS) frames, then ADVANCE, and
  waits for the ACK (bounded; a missing ACK or a dead DUT raises
  :class:`~hil.dut.base.DutLinkLostError`). The ACK's ``frames``/``frames_crc`` prove that every
  injected byte arrived as sent; a mismatch, an ERROR frame or a packet the bench could not
  reassemble is a *problem* of the window, which the caller records (the run is INCONCLUSIVE).
- :class:`RealtimeScheduler` sends each frame at its wall-clock time (host monotonic clock from
  the run start) and measures its own send jitter; a window whose jitter exceeds
  ``jitter_limit_us`` is a problem too. At the end, one ADVANCE (answered in real time with
  NOT_LOCKSTEP and an ACK of the counters) proves every byte arrived.

Times: bench time ``t_s`` counts from the HELLO (0 = the DUT time ``now_us`` of HELLO_ACK).
"""

from __future__ import annotations

import time
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TypeVar

from emulator.constants import MASK32
from emulator.types import Vec3
from emulator.world import Reception
from hil.dut.base import DutLinkLostError
from hil.link import frames as lf
from hil.link.port import FrameLink, LinkTimeoutError
from hil.plant import BodyState

ACK_TIMEOUT_S = 10.0
"""Host time an ACK may take before the DUT link counts as lost."""
ACK_POLL_S = 0.25
"""How often the wait for an ACK checks that the DUT is still alive."""
ACK_LATE_S = 1.0
"""An ACK slower than this (host time) is counted late in the bench health."""
LEAD_S = 0.005
"""In real time a window returns this long before its end, so the runner computes the next window's
world while this one's last frames are still due: the next window's first frame is then on time (the
world of a 10 ms window takes 1-2 ms of host time, and more at times on a loaded machine)."""
JITTER_LIMIT_US = 2000.0
"""Real-time send jitter above which the bench fell behind (a 500 us TX delay is the P2P scale)."""
CAPS = int(lf.Cap.TX_MIRROR | lf.Cap.SETPOINT)
"""What the bench needs of every DUT."""
WANTS = int(lf.Cap.PLANT_STATE)
"""What the bench offers besides (the DUT announces it if it takes it)."""

IdealState = tuple[Vec3, Vec3]
"""(position, velocity) of the DUT for IDEAL_POS."""
Alive = Callable[[], str | None]
R = TypeVar("R")


@dataclass
class Window:
    """What one window brought back."""

    t_end_s: float
    events: list[lf.Message | lf.RxError]
    """DUT frames (and local reassembly errors) in arrival order, the ACK excluded."""
    ack: lf.Ack | None
    problems: list[str] = field(default_factory=list)
    """Link problems found in this window (each makes the run INCONCLUSIVE)."""


@dataclass
class Health:
    """The scheduler's own health so far (``/bench/health``)."""

    windows: int = 0
    acks_late: int = 0
    acks_lost: int = 0
    send_jitter_us_max: float = 0.0
    problems: int = 0


def _describe(event: lf.ErrorReport | lf.RxError, side: str) -> str:
    return (f"{side} link error {event.code.name} on type 0x{event.rx_type:02x} "
            f"(expected seq {event.expected_seq}, got {event.rx_seq})")


class _Base:
    def __init__(self, link: FrameLink, alive: Alive) -> None:
        self.link = link
        self.alive = alive
        self.health = Health()
        self.t0_us = 0
        self.radio_id = 0
        self._cursor = 0
        self._sent = 0
        self._crc = 0
        self._errors_seen = 0
        self._now_s = 0.0
        self.plant_state = False
        """The DUT takes PLANT_STATE (HELLO_ACK caps bit 7): the window's body states go to it."""

    def hello(self, lockstep: bool) -> lf.HelloAck:
        """HELLO (TX mirror and setpoint streams); its ack's ``now_us`` is bench time 0 (in real time
        until the first window)."""
        ack = self._wait(lambda: self.link.hello(caps=CAPS | WANTS, lockstep=lockstep, timeout=ACK_POLL_S),
                         0.0)
        if lockstep and not ack.lockstep:
            raise DutLinkLostError(0.0, f"the DUT refused lockstep (HELLO_ACK version {ack.version}, "
                                        f"caps 0x{ack.caps:04x})")
        missing = CAPS & ~ack.caps
        if missing:
            raise DutLinkLostError(0.0, f"the DUT lacks link caps 0x{missing:04x} (has 0x{ack.caps:04x})")
        self.t0_us = ack.now_us
        self.radio_id = ack.radio_id
        self.plant_state = bool(ack.caps & lf.Cap.PLANT_STATE)
        self._cursor = self.link.mark()
        return ack

    @property
    def cursor(self) -> int:
        """Index of the first link event the scheduler has not taken yet (the ones before it are its)."""
        return self._cursor

    def dut_us(self, t_s: float) -> int:
        return self.t0_us + round(t_s * 1e6)

    def bench_s(self, t_us: int) -> float:
        return (t_us - self.t0_us) * 1e-6

    def table(self, blob: bytes) -> lf.TableResult:
        """Upload a formation table and wait for its TABLE_RESULT."""
        at = self.link.mark()
        self.link.send(lf.Table(blob))
        result = self._wait(lambda: self.link.wait_for(lf.TableResult, at, ACK_POLL_S), self._now_s)
        self._cursor = self.link.mark()
        return result

    def _frame_packets(self, frame: bytes, rx_ticks: int, dt_us: int) -> list[bytes]:
        """The packets of one UWB_RX, counted as sent (for the ACK's frames and frames_crc)."""
        self._sent += 1
        self._crc = zlib.crc32(frame, self._crc)
        return self.link.uwb_rx_packets(frame, rx_ticks, dt_us)

    @staticmethod
    def _plant(body: BodyState, dt_us: int) -> lf.PlantState:
        return lf.PlantState(dt_us, body.pos, body.vel, body.acc, body.attitude, body.omega)

    def _wait(self, attempt: Callable[[], R], t_s: float) -> R:
        """Retry ``attempt`` (which times out after ACK_POLL_S) until ACK_TIMEOUT_S, checking the DUT."""
        started = time.monotonic()
        while True:
            try:
                result = attempt()
            except LinkTimeoutError:
                reason = self.alive()
                waited = time.monotonic() - started
                if reason is not None or waited >= ACK_TIMEOUT_S:
                    self.health.acks_lost += 1
                    raise DutLinkLostError(t_s, reason or f"no answer within {ACK_TIMEOUT_S:g} s") from None
                continue
            if time.monotonic() - started > ACK_LATE_S:
                self.health.acks_late += 1
            return result

    def _collect(self, until_ack: bool) -> tuple[list[lf.Message | lf.RxError], lf.Ack | None]:
        events = self.link.since(self._cursor)
        ack: lf.Ack | None = None
        if until_ack:
            index = next(i for i, e in enumerate(events) if isinstance(e, lf.Ack))
            ack = events[index]  # type: ignore[assignment]
            events = events[:index]
            self._cursor += index + 1
        else:
            self._cursor += len(events)
        return events, ack

    def _check(self, window: Window, expected: lf.ErrorCode | None = None) -> None:
        """Collect the window's problems; ERROR frames of the ``expected`` code are not problems."""
        for event in window.events:
            if isinstance(event, lf.ErrorReport):
                self._errors_seen = event.errors
                if event.code != expected:
                    window.problems.append(_describe(event, "DUT"))
            elif isinstance(event, lf.RxError):
                window.problems.append(_describe(event, "bench"))
        ack = window.ack
        if ack is not None:
            if ack.frames != self._sent & MASK32 or ack.frames_crc != self._crc:
                window.problems.append(
                    f"the DUT accepted {ack.frames} frames (crc 0x{ack.frames_crc:08x}), the bench sent "
                    f"{self._sent} (crc 0x{self._crc:08x})")
            if ack.errors != self._errors_seen:
                window.problems.append(f"the DUT counts {ack.errors} link errors, the bench received "
                                       f"ERROR frames up to {self._errors_seen}")
                self._errors_seen = ack.errors
        self.health.windows += 1
        self.health.problems += len(window.problems)


class LockstepScheduler(_Base):
    """Virtual time: a window's frames, then ADVANCE to its end, then the ACK."""

    def start(self) -> lf.HelloAck:
        return self.hello(lockstep=True)

    def window(self, t_end_s: float, frames: Sequence[Reception], ideal: IdealState | None = None,
               bodies: Sequence[BodyState] = ()) -> Window:
        reason = self.alive()
        if reason is not None:
            raise DutLinkLostError(self._now_s, reason)
        base_us = self.dut_us(self._now_s)
        end_us = self.dut_us(t_end_s)
        packets: list[bytes] = []
        for r in frames:
            packets += self._frame_packets(r.frame, r.rx_ticks, max(0, self.dut_us(r.t_s) - base_us))
        self.link.send_packets(packets)
        if ideal is not None:
            self.link.send(lf.IdealPos(0, ideal[0], ideal[1]))
        if self.plant_state:
            for body in bodies:
                self.link.send(self._plant(body, max(0, self.dut_us(body.t_s) - base_us)))
        at = self._cursor
        self.link.send(lf.Advance(end_us))
        self._wait(lambda: self.link.wait_for(lf.Ack, at, ACK_POLL_S), self._now_s)
        events, ack = self._collect(until_ack=True)
        window = Window(t_end_s, events, ack)
        if ack is not None and ack.t_us != end_us:
            window.problems.append(f"ACK at DUT time {ack.t_us} us, advanced to {end_us} us")
        self._check(window)
        self._now_s = t_end_s
        return window


class RealtimeScheduler(_Base):
    """Wall-clock time: each frame at its time from the run start; the DUT runs on its own clock."""

    def __init__(self, link: FrameLink, alive: Alive, jitter_limit_us: float = JITTER_LIMIT_US,
                 clock: Callable[[], float] = time.monotonic) -> None:
        super().__init__(link, alive)
        self.jitter_limit_us = jitter_limit_us
        self._clock = clock
        """The host's monotonic clock, s."""
        self._mono0 = 0.0
        self._begun = False

    def start(self) -> lf.HelloAck:
        ack = self.hello(lockstep=False)
        self._mono0 = self._clock()
        return ack

    def _begin(self) -> None:
        """Bench time 0 is now, when the first window is sent, not at the HELLO: after it came the
        configuration (table, params, log blocks: 0.03-0.12 s over cflib) and the first window's
        world, and counted from the HELLO the first window's frames all went out that late (the run
        INCONCLUSIVE on send jitter before it started). The DUT's clock ran on meanwhile: its time 0
        moves by the same host time (its drift over 0.1 s is below 10 us)."""
        now = self._clock()
        self.t0_us += round((now - self._mono0) * 1e6)
        self._mono0 = now
        self._begun = True

    def host_s(self) -> float:
        """Bench time now (host monotonic clock since the first window, or the HELLO before it)."""
        return self._clock() - self._mono0

    def _until(self, t_s: float) -> float:
        """Wait for bench time ``t_s`` (the scheduler's job: send at wall-clock time); its lateness in us."""
        left = t_s - self.host_s()
        if left > 0:
            time.sleep(left)
        return max(0.0, (self.host_s() - t_s) * 1e6)

    def window(self, t_end_s: float, frames: Sequence[Reception], ideal: IdealState | None = None,
               bodies: Sequence[BodyState] = ()) -> Window:
        if not self._begun:
            self._begin()
        worst = 0.0
        if ideal is not None:
            worst = self._until(self._now_s)
            self.link.send(lf.IdealPos(0, ideal[0], ideal[1]))
        pending = list(bodies) if self.plant_state else []
        for r in frames:
            while pending and pending[0].t_s <= r.t_s:
                worst = max(worst, self._until(pending[0].t_s))
                self.link.send(self._plant(pending.pop(0), 0))  # dt_us: ignored in real time
            worst = max(worst, self._until(r.t_s))
            self.link.send_packets(self._frame_packets(r.frame, r.rx_ticks, 0))
        for body in pending:
            worst = max(worst, self._until(body.t_s))
            self.link.send(self._plant(body, 0))
        self._until(t_end_s - LEAD_S)
        events, _ = self._collect(until_ack=False)
        window = Window(t_end_s, events, None)
        self.health.send_jitter_us_max = max(self.health.send_jitter_us_max, worst)
        if worst > self.jitter_limit_us:
            window.problems.append(f"send jitter {worst:.0f} us over the {self.jitter_limit_us:g} us limit")
        self._check(window)
        self._now_s = t_end_s
        return window

    def finish(self) -> Window:
        """ADVANCE in real time: the DUT answers NOT_LOCKSTEP and an ACK whose counters prove
        that every frame sent arrived (checked like a lockstep ACK)."""
        at = self._cursor
        self.link.send(lf.Advance(self.dut_us(self.host_s())))
        self._wait(lambda: self.link.wait_for(lf.Ack, at, ACK_POLL_S), self._now_s)
        events, ack = self._collect(until_ack=True)
        window = Window(self._now_s, events, ack)
        self._check(window, expected=lf.ErrorCode.NOT_LOCKSTEP)
        return window


__all__ = ["ACK_TIMEOUT_S", "CAPS", "Health", "LockstepScheduler", "RealtimeScheduler", "Window"]

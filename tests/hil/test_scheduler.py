# SPDX-License-Identifier: GPL-3.0-or-later
"""The schedulers against cf-sitl: lockstep windows whose ACKs prove every byte arrived, lost
and reordered link packets reported (never mis-assembled), and the real-time scheduler sending
at wall-clock time and measuring its own jitter."""

from __future__ import annotations

from collections.abc import Sequence

import pytest

from emulator.scenario import load_scenario
from emulator.world import World
from hil.dut.base import Dut
from hil.link import frames as lf
from hil.plant import BodyState
from hil.scheduler import LockstepScheduler, RealtimeScheduler, Window

pytestmark = pytest.mark.sitl
WINDOW_S = 0.01


def windows(scheduler: LockstepScheduler | RealtimeScheduler, world: World, seconds: float) -> list[Window]:
    out = []
    for k in range(1, round(seconds / WINDOW_S) + 1):
        out.append(scheduler.window(k * WINDOW_S, world.advance(k * WINDOW_S)))
    return out


def test_lockstep_windows_are_acknowledged_with_matching_counters(sitl_dut: Dut) -> None:
    world = World(load_scenario("lps_static", "p1"), seed=1)
    scheduler = LockstepScheduler(sitl_dut.link, sitl_dut.alive)
    scheduler.start()
    done = windows(scheduler, world, 1.0)
    assert all(w.ack is not None and not w.problems for w in done)
    last = done[-1].ack
    assert last is not None
    assert last.t_us == scheduler.dut_us(1.0)
    assert last.frames == scheduler._sent > 300
    assert scheduler.health.windows == 100 and scheduler.health.acks_lost == 0


def test_a_lost_fragment_is_reported_and_the_frame_not_counted(
    sitl_dut: Dut, monkeypatch: pytest.MonkeyPatch
) -> None:
    world = World(load_scenario("lps_static", "p1"), seed=1)
    scheduler = LockstepScheduler(sitl_dut.link, sitl_dut.alive)
    scheduler.start()
    link = sitl_dut.link
    send = link.send_packets
    dropped: list[bytes] = []

    def lossy(packets: Sequence[bytes]) -> None:
        if len(packets) > 1 and not dropped:
            dropped.append(packets[1])
            packets = [packets[0], *packets[2:]]
        send(packets)

    monkeypatch.setattr(link, "send_packets", lossy)
    done = windows(scheduler, world, 0.1)
    problems = [p for w in done for p in w.problems]
    assert dropped
    assert any("SEQ_GAP" in p for p in problems), problems
    assert any("the DUT accepted" in p for p in problems), problems


def test_reordered_packets_are_reported_stale(sitl_dut: Dut) -> None:
    scheduler = LockstepScheduler(sitl_dut.link, sitl_dut.alive)
    scheduler.start()
    frame = bytes.fromhex("0000000000000000000000000017cf000000000000f1f10000803f0000004000004040")
    first = sitl_dut.link.uwb_rx_packets(frame, 1, 0)
    second = sitl_dut.link.uwb_rx_packets(frame, 2, 0)
    sitl_dut.link.send_packets([*second, *first])
    window = scheduler.window(WINDOW_S, [])
    assert any("SEQ_STALE" in p for p in window.problems), window.problems
    assert window.ack is not None


def test_realtime_scheduler_sends_on_the_wall_clock_and_measures_its_jitter(sitl_dut: Dut) -> None:
    world = World(load_scenario("lps_static", "p1"), seed=1)
    scheduler = RealtimeScheduler(sitl_dut.link, sitl_dut.alive, jitter_limit_us=1e9)
    scheduler.start()
    done = windows(scheduler, world, 1.0)
    assert all(w.ack is None for w in done)
    assert scheduler.health.send_jitter_us_max > 0.0
    final = scheduler.finish()
    assert final.ack is not None
    assert not final.problems, final.problems
    assert final.ack.frames == scheduler._sent > 300


def spy_sends(dut: Dut, monkeypatch: pytest.MonkeyPatch) -> list[lf.Down]:
    """Every message the bench sends ``dut`` from now on, in order (they still go to it)."""
    sent: list[lf.Down] = []
    send = dut.link.send

    def spy(msg: lf.Down) -> None:
        sent.append(msg)
        send(msg)

    monkeypatch.setattr(dut.link, "send", spy)
    return sent


def test_body_states_go_to_a_dut_that_takes_them(sitl_dut: Dut, monkeypatch: pytest.MonkeyPatch) -> None:
    """cf-sitl announces PLANT_STATE: each window's body states go before its ADVANCE, timed from the
    window base, and cf-sitl takes them without an error; a DUT that does not announce it gets none."""
    scheduler = LockstepScheduler(sitl_dut.link, sitl_dut.alive)
    scheduler.start()
    assert scheduler.plant_state
    sent = spy_sends(sitl_dut, monkeypatch)
    level = (1.0, 0.0, 0.0, 0.0)
    for k in range(1, 11):
        t0 = (k - 1) * WINDOW_S
        bodies = [BodyState(t0 + h, (0.0, 0.0, 0.5), (0.0, 0.0, 0.0), (0.1, 0.0, 0.0), level, (0.0, 0.0, 0.2))
                  for h in (0.0, 0.005)]
        window = scheduler.window(k * WINDOW_S, [], bodies=bodies)
        assert not window.problems and window.ack is not None
    states = [m for m in sent if isinstance(m, lf.PlantState)]
    assert len(states) == 20 and [s.dt_us for s in states[:2]] == [0, 5000]
    assert states[0].acc == (0.1, 0.0, 0.0) and states[0].omega == (0.0, 0.0, 0.2)
    sent.clear()
    scheduler.plant_state = False
    scheduler.window(11 * WINDOW_S, [], bodies=bodies)
    assert not any(isinstance(m, lf.PlantState) for m in sent)


def test_realtime_body_states_carry_no_window_offset(sitl_dut: Dut, monkeypatch: pytest.MonkeyPatch) -> None:
    """In real time the DUT takes a body state on arrival (dt_us ignored, sent as 0): 20 s into a
    run it must not be timed from the run start (that overflowed dt_us's 24 bits after 16.8 s)."""
    scheduler = RealtimeScheduler(sitl_dut.link, sitl_dut.alive, jitter_limit_us=1e9)
    scheduler.start()
    assert scheduler.plant_state
    scheduler._mono0 -= 20.0  # the run started 20 s ago: nothing to wait for
    sent = spy_sends(sitl_dut, monkeypatch)
    body = BodyState(20.0, (0.0, 0.0, 0.5), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0),
                     (0.0, 0.0, 0.0))
    scheduler.window(20.0, [], bodies=[body])
    assert [m.dt_us for m in sent if isinstance(m, lf.PlantState)] == [0]


def test_realtime_time_zero_is_when_the_first_window_is_sent(sitl_dut: Dut) -> None:
    """Counted from the HELLO, the table, params and log blocks (0.03-0.12 s over cflib) and the first
    window's world made its frames all that late: the run was INCONCLUSIVE on send jitter before it
    started (23-122 ms on cfhost)."""
    host = [0.0]
    scheduler = RealtimeScheduler(sitl_dut.link, sitl_dut.alive, clock=lambda: host[0])
    host[0] = 100.0
    ack = scheduler.start()
    assert scheduler.dut_us(0.0) == ack.now_us
    host[0] = 100.12  # configuring and the first window's world took 0.12 s of host time, and of the DUT's
    window = scheduler.window(0.0, [], ideal=((0.0, 0.0, 0.5), (0.0, 0.0, 0.0)))
    assert not window.problems, window.problems  # its first message (IDEAL_POS at t = 0) is on time
    assert scheduler.health.send_jitter_us_max == 0.0
    assert scheduler.host_s() == 0.0
    assert scheduler.dut_us(0.0) == ack.now_us + 120_000

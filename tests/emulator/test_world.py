# SPDX-License-Identifier: GPL-3.0-or-later
"""The emulated world: geometry and clocks in the stamps, anchors' remote data, rates, losses,
neighbours' P2P traffic, scripted drift, determinism and the DUT's own transmissions."""

import dataclasses
import math

import numpy as np
import pytest

from emulator.anchors import AnchorLayout, AnchorSpec
from emulator.channel import NOISE_FREE, ChannelParams
from emulator.clock import Dw1000Clock
from emulator.codecs import decode_frame
from emulator.codecs.p2p import P2pFrame
from emulator.codecs.p2p import encode_frame as encode_p2p
from emulator.codecs.tdoa3 import Tdoa3Packet
from emulator.constants import ANTENNA_DELAY_TICKS, DW_TICK_HZ, MASK32, SPEED_OF_LIGHT
from emulator.device import DeviceId, anchor_name
from emulator.errors import DecodeError
from emulator.neighbours import AgentEvent
from emulator.scenario import Scenario, load_scenario
from emulator.world import Reception, World

WRAP40 = 1 << 40


@pytest.fixture(scope="module")
def ral() -> Scenario:
    return load_scenario("ral_drift", "with_ral")


def _run(world: World, seconds: float, step: float = 0.01) -> list[Reception]:
    out: list[Reception] = []
    for k in range(1, round(seconds / step) + 1):
        out += world.advance(k * step)
    return out


def _unwrap(stamp: int, near: float) -> float:
    return stamp + WRAP40 * round((near - stamp) / WRAP40)


def _anchor_packets(out: list[Reception]) -> list[tuple[Reception, Tdoa3Packet]]:
    result = []
    for r in out:
        body = decode_frame(r.frame).body
        if isinstance(body, Tdoa3Packet):
            result.append((r, body))
    return result


def test_noise_free_stamps_are_geometry_plus_clocks(ral: Scenario) -> None:
    world = World(ral, channel=NOISE_FREE)
    out = _run(world, 1.0)
    packets = _anchor_packets(out)
    assert len(packets) > 300
    dut = world.clock("0x26")
    here = ral.dut.start
    for r, packet in packets:
        anchor = world.clock(r.sender)
        where = world.truth().anchors[r.sender]
        tof_s = math.dist(here, where) / SPEED_OF_LIGHT
        assert r.t_s == pytest.approx(anchor.time_of(_tx_unwrapped(anchor, packet, r)) + tof_s, abs=1e-12)
        # rx - K is the DUT clock at arrival; minus the ToF it is the anchor's TX instant.
        arrival = dut.time_of(_unwrap(r.rx_ticks, dut.ticks(r.t_s)) - ANTENNA_DELAY_TICKS)
        tx_ticks = anchor.ticks(arrival - tof_s)
        assert abs(((round(tx_ticks) - packet.tx_time + (1 << 31)) & MASK32) - (1 << 31)) <= 1


def _tx_unwrapped(anchor: Dw1000Clock, packet: Tdoa3Packet, r: Reception) -> float:
    near = anchor.ticks(r.t_s)
    return packet.tx_time + (1 << 32) * round((near - packet.tx_time) / (1 << 32))


def test_remote_entries_carry_tof_in_sender_ticks_with_k_and_every_packet_its_position(ral: Scenario) -> None:
    world = World(ral, channel=NOISE_FREE)
    packets = _anchor_packets(_run(world, 1.0))
    anchors = world.truth().anchors
    with_tof = 0
    for r, packet in packets:
        assert packet.position == pytest.approx(anchors[r.sender], abs=1e-6)
        rate = DW_TICK_HZ * (1 + world.truth().clocks[r.sender].drift_ppm * 1e-6)
        assert 1 <= len(packet.remotes) <= 7
        for entry in packet.remotes:
            assert anchor_name(entry.anchor_id) != r.sender
            if entry.tof is not None:
                with_tof += 1
                d = math.dist(anchors[r.sender], anchors[anchor_name(entry.anchor_id)])
                assert entry.tof == pytest.approx(d / SPEED_OF_LIGHT * rate + ANTENNA_DELAY_TICKS, abs=2.0)
    assert with_tof > 5 * len(packets)


def _counts(world: World) -> dict[str, int]:
    return {name: n for name, n in world.stats.frames_sent.items() if DeviceId.parse(name).kind == "anchor"}


def _mean_anchor_rate(world: World) -> float:
    """Mean TX rate of the anchors from t = 1 s to 5 s."""
    world.advance(1.0)
    before = _counts(world)
    world.advance(5.0)
    return float(np.mean([(n - before[a]) / 4.0 for a, n in _counts(world).items()]))


def test_eight_anchors_run_at_50_hz_less_the_tick(ral: Scenario) -> None:
    # n = 7 heard -> 400 / 8 = 50 Hz -> 20 ms average delay, sent on the tick after: 1 / 20.5 ms
    assert _mean_anchor_rate(World(ral)) == pytest.approx(1000 / 20.5, abs=1.0)


def test_more_anchors_lower_the_rate(ral: Scenario) -> None:
    grid = [(x, y, z) for x in (-2.0, 0.0, 2.0) for y in (-1.75, 1.75) for z in (0.25, 2.0)][:11]
    layout = AnchorLayout("eleven", tuple(AnchorSpec(i, p) for i, p in enumerate(grid)))
    quiet = dataclasses.replace(ral, anchors=layout, present=(ral.dut.index,))
    world = World(quiet, channel=dataclasses.replace(ChannelParams(), collisions=False, loss_probability=0.0))
    # n = 10 -> 400 / 11 = 36.4 Hz -> int(27.5) = 27 ms, on the tick after: 1 / 27.5 ms
    assert _mean_anchor_rate(world) == pytest.approx(1000 / 27.5, abs=1.0)


def test_loss_and_collision_counters_follow_their_parameters(ral: Scenario) -> None:
    lossy = World(ral, channel=dataclasses.replace(NOISE_FREE, loss_probability=0.3))
    _run(lossy, 1.0, step=0.5)
    stats = lossy.stats
    share = stats.losses["bernoulli"] / (stats.losses["bernoulli"] + stats.receptions)
    assert share == pytest.approx(0.3, abs=0.03)
    assert stats.losses["collision"] == stats.losses["half_duplex"] == 0
    crowded = World(ral, channel=dataclasses.replace(NOISE_FREE, collisions=True))
    _run(crowded, 1.0, step=0.5)
    assert crowded.stats.losses["collision"] > 0 and crowded.stats.losses["half_duplex"] > 0
    assert crowded.stats.losses["bernoulli"] == 0


def test_neighbours_p2p_reaches_the_dut_and_each_other(ral: Scenario) -> None:
    world = World(ral, observe=["0x26", "0x17"])
    out = _run(world, 1.0)
    for receiver in ("0x26", "0x17"):
        senders = {r.sender for r in out if r.receiver == receiver and isinstance(decode_frame(r.frame).body,
                                                                                 P2pFrame)}
        assert senders == {"0x17", "0x18", "0x19", "0x20"} - {receiver}
    for name in ("0x17", "0x18", "0x19", "0x20"):
        assert world.stats.received[name] > 50
    p2p = [r for r in out if r.receiver == "0x26" and r.sender == "0x18"]
    body = decode_frame(p2p[-1].frame).body
    assert isinstance(body, P2pFrame) and body.sender_id == 0x18
    assert math.dist(body.position, world.truth().agents["0x18"]) < 0.5


def test_drift_event_moves_drone_4_at_0_1_m_s(ral: Scenario) -> None:
    early = dataclasses.replace(ral, plant="ideal", events=(AgentEvent(3.0, 3, "drift", (0.1, 0.0, 0.0)),))
    world = World(early, channel=NOISE_FREE)
    world.advance(4.0)
    a = world.truth().agents["0x20"]
    world.advance(6.0)
    b = world.truth().agents["0x20"]
    assert (b[0] - a[0]) / 2.0 == pytest.approx(0.1, abs=0.005)
    assert abs(b[1] - a[1]) < 0.01


def test_same_seed_same_bytes_other_seed_other_bytes(ral: Scenario) -> None:
    def run(seed: int | None) -> list[tuple[float, str, int, bytes]]:
        return [(r.t_s, r.sender, r.rx_ticks, r.frame) for r in _run(World(ral, seed=seed), 0.5)]

    first = run(None)
    assert first == run(None)
    assert first != run(ral.seed + 1)
    assert len(first) > 100


def test_receptions_are_time_ordered_and_in_the_window(ral: Scenario) -> None:
    world = World(ral)
    previous = 0.0
    for k in range(1, 40):
        out = world.advance(k * 0.0137)
        times = [r.t_s for r in out]
        assert times == sorted(times)
        assert all(previous < t <= k * 0.0137 for t in times)
        previous = k * 0.0137
    assert world.now_s == pytest.approx(39 * 0.0137)
    with pytest.raises(ValueError, match="t_end_s"):
        world.advance(0.1)


def test_dut_transmissions_reach_the_neighbours(ral: Scenario) -> None:
    world = World(ral, channel=NOISE_FREE)
    world.advance(0.5)
    heard = {name: world.stats.received[name] for name in ("0x17", "0x18")}
    frame = encode_p2p(P2pFrame(0x26, (-1.0, -0.5, 1.5)))
    for k in range(10):
        world.inject_tx(0.5 + 0.003 * k + 0.001, "0x26", frame)
    world.advance(1.0)
    p2p_from_others = 2 * 0.5 * 100 * 3  # rough count of the other agents' frames each got meanwhile
    for name, before in heard.items():
        assert world.stats.received[name] - before >= 10
        assert world.stats.received[name] - before < p2p_from_others + 10 + 50
    assert world.stats.frames_sent["0x26"] == 10
    assert world.stats.late_injections == 0
    world.inject_tx(0.9, "0x26", frame)
    assert world.stats.late_injections == 1
    with pytest.raises(ValueError, match="sender"):
        world.inject_tx(1.1, "0x17", frame)
    with pytest.raises(DecodeError):
        world.inject_tx(1.1, "0x26", frame[:20])


def test_truth_and_clocks(ral: Scenario) -> None:
    world = World(ral, observe=["A3"])
    world.advance(0.2)
    truth = world.truth()
    assert truth.t_s == 0.2
    assert set(truth.anchors) == {anchor_name(i) for i in range(8)}
    assert set(truth.agents) == {"0x17", "0x18", "0x19", "0x20", "0x26"}
    assert truth.agents["0x26"] == ral.dut.start
    for name, state in truth.clocks.items():
        assert abs(state.drift_ppm) <= ral.clocks.max_drift_ppm
        assert world.clock(name).state(0.2) == state
    with pytest.raises(ValueError, match="name"):
        world.clock("A9")
    with pytest.raises(ValueError, match="observe"):
        World(ral, observe=["0x55"])

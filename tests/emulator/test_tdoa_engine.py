# SPDX-License-Identifier: GPL-3.0-or-later
"""Reference TDoA engine: clock-correction gate, matching, expiry, wraps, sign and order.

The packets come from ``Synth``, a few lines of geometry and clocks written here from
docs/lps_tdoa3.md §4.3 (ToF = d/c*F + K in sender ticks, every RX stamp includes the same K),
independent of the emulator's world; individual tests then tamper with single fields.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import pytest

from emulator.clock_correction import ANCHOR_WEIGHTS, ClockCorrection, candidate_ratio
from emulator.codecs import decode_frame
from emulator.codecs.mac import anchor_address
from emulator.codecs.tdoa2 import Tdoa2Packet
from emulator.codecs.tdoa3 import RemoteEntry, Tdoa3Packet, encode_frame
from emulator.constants import ANTENNA_DELAY_TICKS, DW_TICK_HZ, MASK32, MASK40, SPEED_OF_LIGHT
from emulator.tdoa_engine import UPSTREAM_GEOMETRY_LIMIT, TdoaEngine, TdoaMeasurement
from emulator.types import Vec3

TICK_M = SPEED_OF_LIGHT / DW_TICK_HZ


@dataclass
class Clock:
    offset: float
    ppm: float

    @property
    def rate(self) -> float:
        return DW_TICK_HZ * (1.0 + self.ppm * 1e-6)

    def ticks(self, t: float) -> float:
        return self.offset + self.rate * t


@dataclass
class Synth:
    """Anchors that hear each other and a static tag, all noise-free apart from rounding."""

    anchors: dict[int, tuple[Vec3, Clock]]
    tag: Vec3
    tag_clock: Clock
    seq: dict[int, int] = field(default_factory=dict)
    heard: dict[int, dict[int, tuple[int, int]]] = field(default_factory=dict)
    """heard[receiver][sender] = (seq, 32-bit RX stamp at the receiver, K included)."""

    def send(self, anchor_id: int, t: float) -> tuple[int, Tdoa3Packet, int]:
        """Anchor ``anchor_id`` transmits at about ``t``: (tag rx_ticks, packet, now_ms)."""
        position, clock = self.anchors[anchor_id]
        seq = self.seq[anchor_id] = (self.seq.get(anchor_id, 0) + 1) & 0x7F
        tx_ticks = round(clock.ticks(t))
        t_tx = (tx_ticks - clock.offset) / clock.rate
        remotes = []
        for other, (seq_other, rx_other) in sorted(self.heard.get(anchor_id, {}).items()):
            tof = round(math.dist(position, self.anchors[other][0]) / SPEED_OF_LIGHT * clock.rate
                        + ANTENNA_DELAY_TICKS)
            remotes.append(RemoteEntry(other, seq_other, rx_other, tof))
        for other, (other_position, other_clock) in self.anchors.items():
            if other != anchor_id:
                t_rx = t_tx + math.dist(position, other_position) / SPEED_OF_LIGHT
                stamp = round(other_clock.ticks(t_rx) + ANTENNA_DELAY_TICKS) & MASK32
                self.heard.setdefault(other, {})[anchor_id] = (seq, stamp)
        t_rx_tag = t_tx + math.dist(position, self.tag) / SPEED_OF_LIGHT
        rx_ticks = round(self.tag_clock.ticks(t_rx_tag) + ANTENNA_DELAY_TICKS) & MASK40
        packet = Tdoa3Packet(seq, tx_ticks & MASK32, tuple(remotes), position)
        return rx_ticks, packet, int(t_rx_tag * 1000)

    def true_diff(self, ar: int, an: int) -> float:
        return math.dist(self.tag, self.anchors[an][0]) - math.dist(self.tag, self.anchors[ar][0])


POSITIONS: dict[int, Vec3] = {0: (0.0, 0.0, 0.2), 1: (4.0, 0.0, 2.8), 2: (4.0, 3.5, 0.2), 3: (0.0, 3.5, 2.8)}
DRIFTS = {0: 9.5, 1: -7.0, 2: 3.25, 3: -10.0}


def make_synth(tag_offset: float = 1.5e11,
               anchor_offsets: tuple[float, ...] = (1e9, 2e11, 7e11, 3e10)) -> Synth:
    anchors = {i: (POSITIONS[i], Clock(anchor_offsets[i], DRIFTS[i])) for i in POSITIONS}
    return Synth(anchors, (1.2, 2.1, 1.0), Clock(tag_offset, 4.0))


def round_robin(synth: Synth, engine: TdoaEngine, t0: float, t1: float, step: float = 0.005,
                order: tuple[int, ...] = (0, 1, 2, 3)) -> list[tuple[TdoaMeasurement | None, int, float]]:
    """Every ``step`` the next anchor sends; returns (measurement, rx_ticks, t) per packet."""
    out = []
    k = 0
    t = t0
    while t < t1:
        rx, packet, now_ms = synth.send(order[k % len(order)], t)
        out.append((engine.process_tdoa3(rx, order[k % len(order)], packet, now_ms), rx, t))
        k += 1
        t = t0 + k * step
    return out


# -- clock correction ----------------------------------------------------------------------------

def test_candidate_ratio_truncates_to_32_bits_and_flags_zero_interval() -> None:
    assert candidate_ratio(100, 100, 5, 5) == -1.0
    assert candidate_ratio(0x0000_0010, 0xFFFF_FFF0, 0x0000_0008, 0xFFFF_FFF8) == 2.0
    assert candidate_ratio(1 << 40 | 30, 10, 25, 15) == 2.0  # a 40-bit tag stamp minus a small one


def test_gate_accept_reject_bucket_and_fallback() -> None:
    cc = ClockCorrection()
    assert not cc.update(1 + 5e-6)  # empty estimate: fallback within +-20 ppm, not reliable
    assert (cc.value, cc.bucket) == (1 + 5e-6, 0)
    assert cc.update(1 + 5e-6 + 2.9e-8)  # inside the 0.03 ppm gate: reliable, filtered 0.1/0.9
    assert cc.value == pytest.approx(0.1 * (1 + 5e-6) + 0.9 * (1 + 5e-6 + 2.9e-8), abs=1e-15)
    assert cc.bucket == 1
    before = cc.value
    assert not cc.update(before + 3.1e-8)  # outside the gate, bucket 1 -> 0, estimate kept
    assert (cc.value, cc.bucket) == (before, 0)
    assert not cc.update(1 - 1e-5)  # outside the gate, bucket empty: the estimate jumps
    assert (cc.value, cc.bucket) == (1 - 1e-5, 0)
    assert not cc.update(1 + 2.1e-5)  # beyond +-20 ppm: ignored even with an empty bucket
    assert cc.value == 1 - 1e-5


def test_anchor_weights_filter_the_other_way_round() -> None:
    tag, anchor = ClockCorrection(1.0, 0), ClockCorrection(1.0, 0, ANCHOR_WEIGHTS)
    assert tag.update(1 + 2e-8) and anchor.update(1 + 2e-8)
    assert tag.value == 1.0 * 0.1 + (1 + 2e-8) * (1.0 - 0.1)
    assert anchor.value == 1.0 * (1.0 - 0.1) + (1 + 2e-8) * 0.1


def test_bucket_is_capped_at_four() -> None:
    cc = ClockCorrection(1.0, 0)
    for _ in range(7):
        assert cc.update(1.0)
    assert cc.bucket == 4
    for _ in range(4):
        assert not cc.update(1 + 1e-5)
        assert cc.value == 1.0
    assert not cc.update(1 + 1e-5)
    assert cc.value == 1 + 1e-5


# -- the engine on consistent packets --------------------------------------------------------------

def test_three_packets_before_the_first_reliable_sample() -> None:
    synth = make_synth()
    engine = TdoaEngine()
    flags = []
    for k in range(4):
        rx, packet, now_ms = synth.send(0, 0.02 * k)
        engine.process_tdoa3(rx, 0, packet, now_ms)
        flags.append(engine.last_reliable)
    assert flags == [False, False, True, True]
    assert engine.stats.st_time == 2
    assert engine.stats.st_cc == 2  # log_id 0 is the anchor sending here
    assert (engine.stats.st_rx, engine.stats.st_hit, engine.stats.st_miss) == (4, 3, 1)
    slot, _ = engine.storage.get_create(0, 80)
    assert slot.clock.value == pytest.approx(synth.tag_clock.rate / synth.anchors[0][1].rate, abs=3e-9)


def test_the_first_packet_of_an_anchor_never_feeds_the_filter() -> None:
    """No previous stamps: nothing is computed, even when rx/tx would pass as a ratio near 1."""
    engine = TdoaEngine()
    engine.process_tdoa3(10_000, 5, Tdoa3Packet(1, 10_000), 0)
    ticks = round(0.02 * DW_TICK_HZ)
    engine.process_tdoa3(10_000 + ticks, 5, Tdoa3Packet(2, 10_000 + ticks), 20)
    assert not engine.last_reliable
    engine.process_tdoa3(10_000 + 2 * ticks, 5, Tdoa3Packet(3, 10_000 + 2 * ticks), 40)
    assert engine.last_reliable


def test_geometric_distance_difference_with_sign_and_order() -> None:
    synth = make_synth()
    engine = TdoaEngine()
    results = round_robin(synth, engine, 0.0, 0.6)
    measurements = [m for m, _, _ in results if m is not None]
    assert len(measurements) > 80
    assert engine.stats.st_est == len(measurements)
    pairs = set()
    for m in measurements:
        ar, an = m.anchor_ids
        pairs.add((ar, an))
        assert m.anchor_positions == (POSITIONS[ar], POSITIONS[an])
        assert m.distance_diff == pytest.approx(synth.true_diff(ar, an), abs=4 * TICK_M)
        assert m.std_dev == pytest.approx(0.15, abs=1e-7)
    assert len(pairs) == 12  # every ordered pair: random matching varies Ar
    # sign: the tag is much closer to anchor 3 than to anchor 1
    assert synth.true_diff(3, 1) > 1.0
    assert any(m.anchor_ids == (3, 1) and m.distance_diff > 1.0 for m in measurements)


def test_32_bit_wrap_of_the_on_air_stamps() -> None:
    synth = make_synth(anchor_offsets=(MASK32 - 2e8, MASK32 - 3e8, MASK32 - 1e8, MASK32 - 4e8))
    engine = TdoaEngine()
    results = round_robin(synth, engine, 0.0, 0.3)
    measurements = [m for m, _, _ in results if m is not None]
    assert measurements
    for m in measurements:
        assert m.distance_diff == pytest.approx(synth.true_diff(*m.anchor_ids), abs=4 * TICK_M)
    # every anchor's 32-bit counter wrapped at least 3 times in 0.3 s (one wrap per 67.2 ms)
    assert all(clock.ticks(0.3) - clock.ticks(0.0) > 3 * (MASK32 + 1) for _, clock in synth.anchors.values())


def test_40_bit_wrap_of_the_tag_stamps() -> None:
    synth = make_synth(tag_offset=float(MASK40) - 0.1 * DW_TICK_HZ)
    engine = TdoaEngine()
    results = round_robin(synth, engine, 0.0, 0.3)
    rx_stamps = [rx for _, rx, _ in results]
    wrap = next(k for k in range(1, len(rx_stamps)) if rx_stamps[k] < rx_stamps[k - 1])
    assert 0.09 < results[wrap][2] < 0.11
    after = [m for m, _, t in results[wrap:] if m is not None]
    assert len(after) > 30
    for m in after:
        assert m.distance_diff == pytest.approx(synth.true_diff(*m.anchor_ids), abs=4 * TICK_M)


def _stale_pair(engine: TdoaEngine) -> tuple[Synth, TdoaMeasurement | None]:
    """Anchor 0 reports anchor 1's packet of t = 0.1 s in its packet of t = 0.17 s (> 67.2 ms)."""
    synth = make_synth()
    round_robin(synth, engine, 0.0, 0.1, step=0.01, order=(0, 1))
    rx, packet, now_ms = synth.send(1, 0.1)
    engine.process_tdoa3(rx, 1, packet, now_ms)
    for t in (0.11, 0.13, 0.15):
        rx, packet, now_ms = synth.send(0, t)
        engine.process_tdoa3(rx, 0, packet, now_ms)
    rx, packet, now_ms = synth.send(0, 0.17)
    stale = dataclasses.replace(packet, remotes=tuple(r for r in packet.remotes if r.anchor_id == 1))
    return synth, engine.process_tdoa3(rx, 0, stale, now_ms - 50)  # rows valid: the ms clock lags


def test_engine_truncates_to_32_bits_not_40() -> None:
    """docs/lps_tdoa3.md §3, §4.4: a tag-side gap over one 32-bit wrap (67.2 ms) aliases; the known error is
    2^32 * (cc - 1) ticks, because the anchor side is scaled by cc and the tag side is not."""
    synth, m = _stale_pair(TdoaEngine())
    assert m is not None
    cc = synth.tag_clock.rate / synth.anchors[0][1].rate
    expected_error = (MASK32 + 1) * (cc - 1) * TICK_M
    assert abs(expected_error) > 10.0
    assert m.distance_diff - synth.true_diff(1, 0) == pytest.approx(expected_error, abs=0.02)


def test_upstream_stale_remote_rejection() -> None:
    for match in ("random", "youngest"):
        engine = TdoaEngine(match, reject_stale_remote=True)
        _, m = _stale_pair(engine)
        assert m is None
        assert engine.stats.remote_rx_wrap_rejected == 1
        assert engine.last_reliable


def test_upstream_geometry_rejection() -> None:
    plain, strict = TdoaEngine(), TdoaEngine(geometry_limit=0.05)
    loose = TdoaEngine(geometry_limit=UPSTREAM_GEOMETRY_LIMIT)
    results = {id(e): round_robin(make_synth(), e, 0.0, 0.3) for e in (plain, strict, loose)}
    got = {k: [m for m, _, _ in v if m is not None] for k, v in results.items()}
    ratios = [abs(m.distance_diff) / math.dist(*m.anchor_positions) for m in got[id(plain)]]
    assert max(ratios) < UPSTREAM_GEOMETRY_LIMIT  # good geometry: the upstream limit changes nothing
    assert got[id(loose)] == got[id(plain)]
    assert loose.stats.geometry_rejected == 0
    assert strict.stats.geometry_rejected > 0
    assert all(abs(m.distance_diff) < 0.05 * math.dist(*m.anchor_positions) for m in got[id(strict)])
    assert len(got[id(strict)]) < len(got[id(plain)])


def test_upstream_geometry_check_needs_both_positions() -> None:
    engine = TdoaEngine(geometry_limit=UPSTREAM_GEOMETRY_LIMIT)
    synth = make_synth()
    for k in range(12):
        rx, packet, now_ms = synth.send(k % 2, 0.01 * k + 2.5)
        assert engine.process_tdoa3(rx, k % 2, dataclasses.replace(packet, position=None), now_ms) is None
    assert engine.stats.geometry_rejected > 0
    assert engine.stats.st_found == 0


def _warm(order: tuple[int, ...] = (0, 1)) -> tuple[Synth, TdoaEngine, float]:
    """Anchors in ``order`` send until the engine yields measurements; returns the next time."""
    synth = make_synth()
    engine = TdoaEngine()
    results = round_robin(synth, engine, 0.0, 0.1, step=0.01, order=order)
    assert results[-1][0] is not None
    return synth, engine, 0.1


def test_seq_matching_is_required() -> None:
    synth, engine, t = _warm()
    rx, packet, now_ms = synth.send(0, t)
    wrong = dataclasses.replace(packet.remotes[0], seq=(packet.remotes[0].seq + 1) & 0x7F)
    found = engine.stats.st_found
    assert engine.process_tdoa3(rx, 0, dataclasses.replace(packet, remotes=(wrong,)), now_ms) is None
    assert engine.last_reliable
    assert engine.stats.st_found == found
    rx, packet, now_ms = synth.send(1, t + 0.01)
    assert engine.process_tdoa3(rx, 1, packet, now_ms) is not None


def _report_then_silence(delay_ms: int) -> TdoaMeasurement | None:
    """Anchor 0 reports anchor 1 once, then sends again ``delay_ms`` later without any entry."""
    synth = make_synth()
    engine = TdoaEngine()
    round_robin(synth, engine, 0.0, 0.1, step=0.01, order=(0, 1))
    rx, packet, now_ms = synth.send(1, 0.1)
    engine.process_tdoa3(rx, 1, packet, now_ms)
    rx, packet, now_ms = synth.send(0, 0.11)
    assert engine.process_tdoa3(rx, 0, packet, now_ms) is not None
    rx, packet, _ = synth.send(0, 0.11 + delay_ms / 1000)
    return engine.process_tdoa3(rx, 0, dataclasses.replace(packet, remotes=()), now_ms + delay_ms)


def test_remote_rx_rows_expire_after_30_ms() -> None:
    assert _report_then_silence(29) is not None
    assert _report_then_silence(30) is None


def test_tof_rows_expire_after_2_s() -> None:
    synth, engine, t = _warm()
    last_tof_ms = 0
    results = []
    while t < 2.3:
        for anchor in (0, 1):
            rx, packet, now_ms = synth.send(anchor, t)
            if anchor == 0 and t >= 0.2:  # from 0.2 s on anchor 0 reports anchor 1 without ToF
                packet = dataclasses.replace(packet, remotes=tuple(dataclasses.replace(r, tof=None)
                                                                   for r in packet.remotes))
            elif anchor == 0:
                last_tof_ms = now_ms
            m = engine.process_tdoa3(rx, anchor, packet, now_ms)
            if anchor == 0:
                results.append((now_ms, m))
            t += 0.01
    valid = [m is not None for now, m in results if now - last_tof_ms < 2000]
    expired = [m is not None for now, m in results if now - last_tof_ms >= 2000]
    assert valid[-20:] == [True] * 20
    assert expired and not any(expired)


def test_positions_older_than_2_s_block_the_enqueue() -> None:
    synth, engine, t = _warm()
    outcomes = []
    while t < 2.6:
        for anchor in (0, 1):
            rx, packet, now_ms = synth.send(anchor, t)
            if anchor == 1 and t >= 0.3:
                packet = dataclasses.replace(packet, position=None)
            m = engine.process_tdoa3(rx, anchor, packet, now_ms)
            outcomes.append((t, engine.stats.st_found, m))
            t += 0.01
    late = [(found, m) for tt, found, m in outcomes if tt > 2.32]
    early = [m for tt, _, m in outcomes if 2.0 < tt < 2.28]
    assert any(m is not None for m in early)
    assert all(m is None for _, m in late)
    assert late[-1][0] > late[0][0]  # matches are still found, only the enqueue is blocked


def test_never_set_position_counts_during_the_first_2_s() -> None:
    synth = make_synth()
    engine = TdoaEngine()
    results = []
    for k in range(12):
        anchor = (0, 1)[k % 2]
        rx, packet, now_ms = synth.send(anchor, 0.01 * k)
        results.append(engine.process_tdoa3(rx, anchor, dataclasses.replace(packet, position=None), now_ms))
    got = [m for m in results if m is not None]
    assert got
    assert all(m.anchor_positions == ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)) for m in got)


def test_random_matching_varies_ar_and_youngest_picks_the_latest() -> None:
    for match, expect_several in (("random", True), ("youngest", False)):
        synth = make_synth()
        engine = TdoaEngine(match=match)  # type: ignore[arg-type]
        results = round_robin(synth, engine, 0.0, 0.5, step=0.005, order=(1, 2, 3, 0))
        ars = {m.anchor_ids[0] for m, _, _ in results if m is not None and m.anchor_ids[1] == 0}
        if expect_several:
            assert ars == {1, 2, 3}
        else:
            assert ars == {3}  # anchor 3 always sent just before anchor 0


def test_oldest_slot_is_replaced_when_all_16_are_used() -> None:
    engine = TdoaEngine()
    for k, anchor in enumerate([*range(16), 0, 16]):
        engine.process_tdoa3(1000 + k, anchor, Tdoa3Packet(1, 5), now_ms=10 + k)
    ids = [slot.anchor_id for slot in engine.storage.slots]
    assert ids == [0, 16, *range(2, 16)]  # anchor 1 was the least recently updated
    assert (engine.stats.st_miss, engine.stats.st_hit) == (17, 1)


def test_process_frame_counts_every_frame_and_decodes_source_id() -> None:
    synth = make_synth()
    engine = TdoaEngine()
    for k in range(3):
        rx, packet, now_ms = synth.send(2, 0.02 * k)
        engine.process_frame(rx, decode_frame(encode_frame(2, packet)), now_ms)
    assert engine.last_reliable
    p2p = decode_frame(bytes(13) + bytes([0x17, 0xCF]) + bytes(6) + b"\xf1\xf1" + bytes(12))
    assert engine.process_frame(123, p2p, 70) is None
    assert not engine.last_reliable
    assert engine.stats.st_rx == 4
    assert engine.storage.get_create(2, 70)[1]


def _as_tdoa2(packet: Tdoa3Packet, anchor: int) -> Tdoa2Packet:
    seqs, stamps, tofs = [0] * 8, [0] * 8, [0] * 8
    seqs[anchor], stamps[anchor] = packet.seq, packet.tx_time
    for r in packet.remotes:
        seqs[r.anchor_id], stamps[r.anchor_id], tofs[r.anchor_id] = r.seq, r.rx_time, r.tof or 0
    return Tdoa2Packet(tuple(seqs), tuple(stamps), tuple(tofs), packet.position)


def test_tdoa2_same_engine_and_full_address_check() -> None:
    for source_of, expect in ((anchor_address, True), (lambda a: 0xCF00 | a, False)):
        synth = make_synth()
        engine = TdoaEngine(match="youngest")
        got = []
        for k in range(40):
            anchor = k % 4
            rx, packet, now_ms = synth.send(anchor, 0.005 * k + 3.0)
            m = engine.process_tdoa2(rx, source_of(anchor), _as_tdoa2(packet, anchor), now_ms + 3000)
            if m is not None:
                got.append(m)
        assert bool(got) is expect
        for m in got:
            assert m.distance_diff == pytest.approx(synth.true_diff(*m.anchor_ids), abs=4 * TICK_M)
    assert TdoaEngine().process_tdoa2(5, anchor_address(8), _as_tdoa2(Tdoa3Packet(1, 2), 0), 0) is None


def test_bad_geometry_limit() -> None:
    with pytest.raises(ValueError, match=r"^geometry_limit: "):
        TdoaEngine(geometry_limit=0.0)


@pytest.mark.parametrize(("rx", "now", "source", "name"),
                         [(-1, 0, 0, "rx_ticks"), (1 << 40, 0, 0, "rx_ticks"), (5, -1, 0, "now_ms"),
                          (5, 0, 256, "source_id")])
def test_bad_inputs_name_the_argument(rx: int, now: int, source: int, name: str) -> None:
    with pytest.raises(ValueError, match=rf"^{name}: "):
        TdoaEngine().process_tdoa3(rx, source, Tdoa3Packet(1, 2), now)


def test_bad_match_algorithm() -> None:
    with pytest.raises(ValueError, match=r"^match: "):
        TdoaEngine(match="oldest")  # type: ignore[arg-type]

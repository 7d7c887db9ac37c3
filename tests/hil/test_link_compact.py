# SPDX-License-Identifier: GPL-3.0-or-later
"""Link-frame version 3 (firmware/LINK_FRAMES.md §3.2): TDoA3 anchor frames delta-coded against the
previous one of the same anchor. The golden vectors of §8 (10, 11), the round trip of every shipped
scenario's real frames (``emulator.world``) through the bench's encoder and the DUT's C receiver
(``build/fw/link/link_rebuild``), byte for byte, the recovery after a loss, and AppLink's negotiation."""

from __future__ import annotations

import random
import shutil
import struct
import subprocess
from pathlib import Path
from types import SimpleNamespace

import pytest
from cflib.crtp.crtpstack import CRTPPacket
from cflib.utils.callbacks import Caller

from emulator.codecs.mac import anchor_header_bytes
from emulator.scenario import load_scenario
from emulator.world import Reception, World
from hil.link import frames as lf
from hil.link.cflib_transport import AppLink

REPO = Path(__file__).resolve().parents[2]
REBUILD = REPO / "build" / "fw" / "link" / "link_rebuild"
SCENARIOS = sorted(p.stem for p in (REPO / "fixtures" / "scenarios").glob("*.toml"))
RUNS = [(name, None) for name in SCENARIOS] + [("lps_static", "hw"), ("ral_drift", "hw_with_ral"),
                                                ("profile", "n5_hybrid_a4_thesis")]
"""Every scenario's base, the 4-anchor variants made for the radio, the profile's densest 4-anchor cell."""
SECONDS = 2.0


def _tdoa3(seq: int, tx: int, remotes: list[tuple[int, int, int, int | None]],
           pos: tuple[float, float, float]) -> bytes:
    body = bytes([0x30, seq]) + struct.pack("<I", tx) + bytes([len(remotes)])
    for anchor, rseq, rx, tof in remotes:
        body += bytes([anchor, rseq | (0x80 if tof is not None else 0)]) + struct.pack("<I", rx)
        body += b"" if tof is None else struct.pack("<H", tof)
    return anchor_header_bytes(3) + body + b"\xf0\x01" + struct.pack("<3f", *pos)


# §8 vector 4's frame, and the next one of anchor 3 (seq 10, every remote one packet later).
FIRST = _tdoa3(9, 0x11223344,
               [(0, 5, 0xAABBCCDD, 0x8123), (1, 6, 0x01020304, None), (2, 7, 0x05060708, 0x8100)],
               (1.5, -2.0, 0.25))
SECOND = _tdoa3(10, 0x11223344 + 0x04C4B400,
                [(0, 6, 0xAABBCCDD + 0x04C4B000, 0x8125), (1, 7, 0x01020304 + 0x04C4B800, None),
                 (2, 8, 0x05060708 + 0x04C4A000, 0x80FE)], (1.5, -2.0, 0.25))
GOLDEN_DELTA = "14 ca 1a 03 1f 00 b4 c4 04 00 00 b4 c4 04 12 00 b0 c4 04 10 00 b8 c4 04 1e 00 a0 c4 04"
GOLDEN_MOVED = ("14 cb 26 03 1e 00 b4 c4 04 00 00 b4 c4 04 10 00 b0 c4 04 10 00 b8 c4 04 10 00 a0 c4 04 00",
                "7f cc 00 00 40 00 00 00 c0 00 00 80 3e")


def _hex(packets: list[bytes]) -> str:
    return " ".join(p.hex(" ") for p in packets)


def _compact_sender(seq: int = 0) -> tuple[lf.Sender, list[bytes]]:
    """A version-3 sender and its HELLO (numbered ``seq``)."""
    sender = lf.Sender(seq, compact=True)
    return sender, sender.packets(lf.Hello(caps=int(lf.Cap.COMPACT)))


def test_golden_delta_vector() -> None:
    """§8 vector 10: the next frame of anchor 3, 20 ms (0x04C4B400 ticks) after vector 4's, in one
    packet instead of two; vector 11: the one after, the anchor moved (its position sent)."""
    sender, _ = _compact_sender(199)
    first = sender.uwb_rx(FIRST, 0xFFFFFFFFFF, 0)
    assert first[0][0] == 0x13
    second = sender.uwb_rx(SECOND, (0xFFFFFFFFFF + 0x04C4B400) % (1 << 40), 0)
    assert _hex(second) == GOLDEN_DELTA
    third = _tdoa3(11, 0x11223344 + 2 * 0x04C4B400,
                   [(0, 7, 0xAABBCCDD + 2 * 0x04C4B000, 0x8125), (1, 8, 0x01020304 + 2 * 0x04C4B800, None),
                    (2, 9, 0x05060708 + 2 * 0x04C4A000, 0x80FE)], (2.0, -2.0, 0.25))
    assert _hex(sender.uwb_rx(third, 0x04C4B3FF + 0x04C4B400, 0)) == " ".join(GOLDEN_MOVED)


def test_golden_vectors_rebuild_on_the_bench_side() -> None:
    _, hello = _compact_sender(199)
    rx = lf.Reassembler(lf.DOWN)
    events = [e for p in hello + lf.Sender(200).uwb_rx(FIRST, 0xFFFFFFFFFF, 0)
              + [bytes.fromhex(GOLDEN_DELTA)] for e in rx.feed(p)]
    assert events[1:] == [lf.UwbRx(FIRST, 0xFFFFFFFFFF, 0), lf.UwbRx(SECOND, 0x04C4B3FF, 0)]


def test_a_delta_without_its_reference_is_refused_never_misbuilt() -> None:
    rx = lf.Reassembler(lf.DOWN)
    rx.feed(lf.Sender().packets(lf.Hello())[0])
    (err,) = rx.feed(bytes.fromhex(GOLDEN_DELTA.replace("14 ca", "14 01", 1)))
    assert err == lf.RxError(lf.ErrorCode.NO_REF, 0x14, 1, 1)


def test_a_v2_sender_never_sends_deltas() -> None:
    sender = lf.Sender()
    packets = sender.uwb_rx(FIRST, 1, 0) + sender.uwb_rx(SECOND, 2, 0)
    assert all(p[0] != lf.T.UWB_RX_DELTA for p in packets)


@pytest.fixture(scope="module")
def link_rebuild() -> Path:
    if shutil.which("make") is None or shutil.which("gcc") is None:
        pytest.skip("make or gcc is not installed: the DUT's receiver cannot be built")
    done = subprocess.run(["make", "-s", "build/fw/link/link_rebuild"], cwd=REPO, capture_output=True,
                          text=True, check=False)
    if done.returncode != 0:
        pytest.fail(f"building link_rebuild failed:\n{done.stdout}\n{done.stderr}")
    return REBUILD


def _dut_side(binary: Path, packets: list[bytes]) -> list[lf.UwbRx | lf.RxError]:
    """What firmware/link's receiver makes of ``packets`` (via tools/link_rebuild.c)."""
    feed = b"".join(bytes([len(p)]) + p for p in packets)
    out = subprocess.run([str(binary)], input=feed, capture_output=True, check=True).stdout
    events: list[lf.UwbRx | lf.RxError] = []
    i = 0
    while i < len(out):
        if out[i] == ord("E"):
            events.append(lf.RxError(lf.ErrorCode(out[i + 1]), out[i + 2], out[i + 3], out[i + 4]))
            i += 5
            continue
        n = out[i + 1]
        frame, stamp = out[i + 2 : i + 2 + n], out[i + 2 + n : i + 10 + n]
        stamp_rx, dt_us = int.from_bytes(stamp[:5], "little"), int.from_bytes(stamp[5:], "little")
        events.append(lf.UwbRx(frame, stamp_rx, dt_us))
        i += 10 + n
    return events


def _frames(name: str, variant: str | None = None) -> list[Reception]:
    sc = load_scenario(name, variant)
    world = World(sc)
    out: list[Reception] = []
    for k in range(1, round(SECONDS / 0.01) + 1):
        out += world.advance(k * 0.01)
    return out


@pytest.mark.parametrize(("name", "variant"), RUNS)
def test_every_scenarios_frames_round_trip_byte_exact(name: str, variant: str | None,
                                                     link_rebuild: Path) -> None:
    """Property: every frame the DUT receives in the scenario, encoded with version 3 on the bench
    and rebuilt by the DUT's C receiver (and by the bench's mirror of it), is the original frame,
    with its stamp and dt; and version 3 takes fewer packets than version 2."""
    frames = _frames(name, variant)
    sender, packets = _compact_sender()
    v2 = lf.Sender()
    v2_count = 0
    for k, r in enumerate(frames):
        packets += sender.uwb_rx(r.frame, r.rx_ticks, k % 9000)
        v2_count += len(v2.uwb_rx(r.frame, r.rx_ticks, k % 9000))
    want = [lf.UwbRx(r.frame, r.rx_ticks, k % 9000) for k, r in enumerate(frames)]
    assert any(p[0] == lf.T.UWB_RX_DELTA for p in packets)
    assert _dut_side(link_rebuild, packets) == want
    mirror = lf.Reassembler(lf.DOWN)
    assert [e for p in packets for e in mirror.feed(p)][1:] == want
    assert len(packets) - 1 < v2_count


def test_a_lost_packet_costs_frames_never_a_wrong_one(link_rebuild: Path) -> None:
    """A lost packet: the DUT drops its references (SEQ_GAP), refuses the deltas that follow (NO_REF)
    and is back in step at each anchor's next key frame; every frame it rebuilds is a sent one."""
    frames = _frames("lps_static")
    sender, packets = _compact_sender()
    sent = {(r.frame, r.rx_ticks) for r in frames}
    for r in frames:
        packets += sender.uwb_rx(r.frame, r.rx_ticks, 0)
    lost = next(i for i, p in enumerate(packets) if i > 40 and p[0] == lf.T.UWB_RX_DELTA)
    events = _dut_side(link_rebuild, packets[:lost] + packets[lost + 1 :])
    rebuilt = [e for e in events if isinstance(e, lf.UwbRx)]
    codes = {e.code for e in events if isinstance(e, lf.RxError)}
    assert {lf.ErrorCode.SEQ_GAP, lf.ErrorCode.NO_REF} <= codes <= {lf.ErrorCode.SEQ_GAP, lf.ErrorCode.NO_REF,
                                                                  lf.ErrorCode.ORPHAN_CONT}
    assert all((e.frame, e.rx_ticks) in sent for e in rebuilt)
    assert len(rebuilt) > len(frames) - 8 * lf.KEY_INTERVAL
    tail = events[-20:]
    assert all(isinstance(e, lf.UwbRx) for e in tail)


class _RadioCrazyflie(SimpleNamespace):
    """A cflib Crazyflie on a non-UDP link whose DUT answers HELLO with ``caps``."""

    def __init__(self, caps: int) -> None:
        super().__init__(link=None, appchannel=SimpleNamespace(packet_received=Caller()), sent=[], caps=caps)

    def send_packet(self, pk: CRTPPacket) -> None:
        self.sent.append(bytes(pk.data))
        if pk.data[0] == lf.T.HELLO:
            ack = lf.encode(lf.HelloAck(2, self.caps, False, 0x26, 0), 0)[0]
            self.appchannel.packet_received.call(ack)


@pytest.mark.parametrize(("caps", "compact"), [(int(lf.Cap.COMPACT), True), (0, False)])
def test_applink_speaks_version_3_only_when_the_dut_announces_it(caps: int, compact: bool) -> None:
    cf = _RadioCrazyflie(caps)
    link = AppLink(cf)
    link.hello(caps=int(lf.Cap.SETPOINT), timeout=1.0)
    assert cf.sent[0][3] & lf.Cap.COMPACT  # asked for, off UDP
    assert link.compact is compact
    second = [link.uwb_rx_packets(FIRST, 1, 0), link.uwb_rx_packets(SECOND, 2, 0)][1]
    assert (second[0][0] == lf.T.UWB_RX_DELTA) is compact
    if compact:  # an ERROR from the DUT: it dropped its references, the next frame goes in full
        error = lf.ErrorReport(lf.ErrorCode.SEQ_GAP, 0x7F, 3, 5, 1)
        cf.appchannel.packet_received.call(lf.encode(error, 1)[0])
        assert link.uwb_rx_packets(FIRST, 3, 0)[0][0] == 0x13


def test_the_dut_and_the_bench_mirror_agree_on_corrupted_deltas(link_rebuild: Path) -> None:
    """Differential: real delta packets with random bytes changed give the same frames and the
    same errors in firmware/link's C receiver and in the bench's DOWN Reassembler."""
    sender, packets = _compact_sender()
    for r in _frames("ral_drift")[:600]:
        packets += sender.uwb_rx(r.frame, r.rx_ticks, 0)
    rng = random.Random(1)
    for _ in range(25):
        corrupt = [bytearray(p) for p in packets]
        for _ in range(5):
            p = corrupt[rng.randrange(1, len(corrupt))]
            if p[0] in (lf.T.UWB_RX_DELTA, lf.T.CONT):
                p[rng.randrange(2, len(p))] = rng.randrange(256)
        sent = [bytes(p) for p in corrupt]
        mirror = lf.Reassembler(lf.DOWN)
        expected = [e for p in sent for e in mirror.feed(p) if isinstance(e, lf.UwbRx | lf.RxError)]
        assert _dut_side(link_rebuild, sent) == expected

# SPDX-License-Identifier: GPL-3.0-or-later
"""Link frames over cflib's app channel against cf-sitl: HELLO, byte-exact injection, loss and
reorder reported, the DUT's P2P TX mirrored at its TX time, table upload results."""

from __future__ import annotations

import zlib

import pytest
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie

from emulator.codecs import p2p, tdoa3
from emulator.constants import MASK40
from hil.link import frames as lf
from hil.link.cflib_transport import AppLink

from .conftest import LogCollector, set_param

ALL_CAPS = 0xBF
"""cf-sitl announces every capability but COMPACT (bit 6: it keeps version 2 over UDP)."""


def anchor_frame(anchor_id: int, remotes: int, seq: int = 1) -> bytes:
    entries = tuple(tdoa3.RemoteEntry(a, (seq + a) & 0x7F, 0x1000 * a + 7, 33000 + a)
                    for a in range(remotes) if a != anchor_id)
    return tdoa3.encode_frame(anchor_id, tdoa3.Tdoa3Packet(seq, 0xABCD0000 + seq, entries, (1.0, 2.0, 0.5)))


def test_hello_round_trip(link: AppLink) -> None:
    ack = link.hello(caps=int(lf.Cap.TX_MIRROR | lf.Cap.SETPOINT), lockstep=True)
    assert (ack.version, ack.caps, ack.lockstep, ack.radio_id) == (lf.LINK_VERSION, ALL_CAPS, True, 0x26)
    again = link.hello(lockstep=False)
    assert not again.lockstep and again.now_us >= ack.now_us


def test_injection_is_byte_exact(scf: SyncCrazyflie, link: AppLink) -> None:
    t0 = link.hello(lockstep=True).now_us
    log = LogCollector(scf.cf, "rx", 10, ["sitl.uwbRx", "sitl.tdoaBad", "sitl.otherRx", "tdoaEngine.stRx"])
    log.start()
    frames = [anchor_frame(a, 9, seq=a) for a in range(3)]           # 8 remotes: 4 packets each
    frames += [anchor_frame(5, 0)]                                   # no remote: 1 packet (form 3)
    frames += [p2p.encode_frame(p2p.P2pFrame(i, (0.5 * i, -1.0, 1.5))) for i in (0x17, 0x18)]
    frames += [bytes([0x41, 0x88]) + bytes(19) + b"\x22" + bytes(56)]  # another packet type, raw form
    assert sum(len(lf.encode(lf.UwbRx(f, 0, 0), 0)) for f in frames[:3]) == 12
    for i, f in enumerate(frames):
        link.send(lf.UwbRx(f, 1000 * i, 2000 * i))
    ack = link.advance(t0 + 50_000)
    crc = zlib.crc32(b"".join(frames))
    assert (ack.frames, ack.frames_crc, ack.errors, ack.queued) == (len(frames), crc, 0, 0)
    _, last = log.snapshot()[-1]
    assert last["sitl.uwbRx"] == len(frames)
    assert last["sitl.tdoaBad"] == 0      # every TDoA3 frame decoded on the DUT
    assert last["sitl.otherRx"] == 1


def test_dropped_fragment_is_reported_and_not_assembled(link: AppLink) -> None:
    t0 = link.hello(lockstep=True).now_us
    at = link.mark()
    packets = link.packets(lf.UwbRx(anchor_frame(1, 9), 5, 0))
    assert len(packets) == 4
    link.send_packets([packets[0], packets[2], packets[3]])
    ack = link.advance(t0 + 10_000)
    errors = [e for e in link.since(at) if isinstance(e, lf.ErrorReport)]
    gap, orphan = lf.ErrorCode.SEQ_GAP, lf.ErrorCode.ORPHAN_CONT
    assert [e.code for e in errors] == [gap, orphan, orphan]
    first = errors[0]
    assert (first.rx_type, first.expected_seq, first.rx_seq) == (lf.T.CONT, packets[1][1], packets[2][1])
    assert (ack.frames, ack.errors) == (0, 3)
    # the link carries on: the next frame arrives whole
    frame = anchor_frame(2, 9)
    link.send(lf.UwbRx(frame, 6, 0))
    ack = link.advance(t0 + 20_000)
    assert (ack.frames, ack.frames_crc, ack.errors) == (1, zlib.crc32(frame), 3)


def test_reordered_fragments_are_reported_and_not_assembled(link: AppLink) -> None:
    t0 = link.hello(lockstep=True).now_us
    at = link.mark()
    packets = link.packets(lf.UwbRx(anchor_frame(1, 9), 5, 0))
    link.send_packets([packets[0], packets[2], packets[1], packets[3]])
    ack = link.advance(t0 + 10_000)
    codes = [e.code for e in link.since(at) if isinstance(e, lf.ErrorReport)]
    assert codes == [lf.ErrorCode.SEQ_GAP, lf.ErrorCode.ORPHAN_CONT, lf.ErrorCode.SEQ_STALE,
                     lf.ErrorCode.ORPHAN_CONT]
    assert (ack.frames, ack.errors) == (0, 4)


def test_own_p2p_tx_is_mirrored_at_its_tx_time(scf: SyncCrazyflie, link: AppLink) -> None:
    set_param(scf.cf, "fc.posSource", 1)
    t0 = link.hello(caps=int(lf.Cap.TX_MIRROR), lockstep=True).now_us
    at = link.mark()
    link.send(lf.IdealPos(1000, (0.5, -1.0, 1.5), (0.0, 0.0, 0.0)))
    ack = link.advance(t0 + 1_200_000)
    txs = [e for e in link.since(at) if isinstance(e, lf.UwbTx)]
    assert txs and ack.tx_count == len(txs) and ack.sp_seq == 0
    for tx in txs:
        assert p2p.decode_frame(tx.frame) == p2p.P2pFrame(0x26, (0.5, -1.0, 1.5))
        assert p2p.encode_frame(p2p.decode_frame(tx.frame)) == tx.frame   # byte for byte the fork's frame
        assert t0 + 1000 < tx.t_us <= t0 + 1_200_500
        # no frame received yet: the DW1000 stamp is DUT time at the nominal 63.8976 GHz
        assert tx.tx_ticks == ((tx.t_us * 638976 + 5) // 10) & MASK40
    assert [tx.t_us for tx in txs] == sorted(tx.t_us for tx in txs)


def test_advance_needs_lockstep(link: AppLink) -> None:
    link.hello(lockstep=False)
    at = link.mark()
    link.send(lf.Advance(1))
    link.wait_for(lf.Ack, at)
    assert [e.code for e in link.since(at) if isinstance(e, lf.ErrorReport)] == [lf.ErrorCode.NOT_LOCKSTEP]


def test_table_upload_result(link: AppLink) -> None:
    """A blob the core refuses comes back with its reason code (the C tests upload a valid one)."""
    link.hello(lockstep=True)
    at = link.mark()
    blob = b"FCTB" + bytes([1]) + bytes(95)
    link.send(lf.Table(blob))
    result = link.wait_for(lf.TableResult, at)
    assert result.total_len == len(blob) and result.status > 0


def test_advance_too_far(link: AppLink) -> None:
    t0 = link.hello(lockstep=True).now_us
    with pytest.raises(ValueError, match=r"advance\.t_us"):
        link.advance(t0 + lf.MAX_ADVANCE_US + 1)
    at = link.mark()
    link.send(lf.Advance(t0 + lf.MAX_ADVANCE_US + 1))  # the DUT refuses it too
    assert link.wait_for(lf.Ack, at).t_us == t0
    assert [e.code for e in link.since(at) if isinstance(e, lf.ErrorReport)] == [lf.ErrorCode.TOO_FAR]

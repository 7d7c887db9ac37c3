# SPDX-License-Identifier: GPL-3.0-or-later
"""Writes the seed corpus of ``fuzz_link`` (firmware/link/fuzz/) and of cf-sitl's ``fuzz_crtp``
(firmware/sitl/fuzz/): records ``[n][CRTP datagram]``, the input format of both (see their sources).

Usage: ``python firmware/link/fuzz/make_seeds.py <dir>``. The link frames come from the bench's
own encoder (``hil.link.frames``), so the seeds follow the specification. ``lockstep`` is a
session of link frames on the app channel; ``compact`` one of version 3 (UWB_RX_DELTA, §3.2);
``connect`` is what cflib sends on connecting, the way
into cf-sitl's other ports (``fuzz_link`` skips it).
"""

from __future__ import annotations

import struct
import sys
from pathlib import Path

from emulator.codecs.mac import MacHeader, anchor_header_bytes, cf_address
from emulator.codecs.tdoa3 import pack_frame
from hil.link import frames as lf

APP = 0xDE  # port 13, channel 2, with the link bits cflib sets


def _record(header: int, data: bytes) -> bytes:
    return bytes([1 + len(data), header]) + data


def _app(packets: list[bytes]) -> bytes:
    return b"".join(_record(APP, p) for p in packets)


def seeds() -> dict[str, bytes]:
    """Seed name -> file content."""
    connect = b"".join(
        _record(h, d)
        for h, d in [
            (0xFD, b"\x00"),  # link source
            (0xDD, b"\x00"),  # protocol version
            (0x5D, b"\x05"),  # log reset
            (0x5C, b"\x03"),  # log TOC info
            (0x5C, b"\x02\x00\x00"),  # log TOC item 0
            (0x4C, b"\x01"),  # number of memories
            (0x2C, b"\x03"),  # param TOC info
            (0x2D, b"\x01\x00"),  # param read
            (0x2E, b"\x02\x00\x01"),  # param write
        ]
    )
    sender = lf.Sender()
    p2p = MacHeader(0, 0, 0, 0, cf_address(0x17)).encode() + b"\xf1\xf1" + struct.pack("<3f", 1, 2, 3)
    tdoa = anchor_header_bytes(3) + bytes([0x30, 1]) + struct.pack("<I", 7) + bytes([1, 0, 0x85]) + bytes(6)
    lockstep = _app(
        sender.packets(lf.Hello(caps=int(lf.Cap.TX_MIRROR | lf.Cap.SETPOINT), lockstep=True))
        + sender.packets(lf.Table(b"FCTB" + bytes(60)))
        + sender.packets(lf.UwbRx(p2p, 0x0102030405, 1000))
        + sender.packets(lf.UwbRx(tdoa, 0x10, 2000))
        + sender.packets(lf.IdealPos(3000, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0)))
        + sender.packets(lf.PlantState(3000, (0.5, -1.0, 1.0), (0.1, 0.0, 0.0), (0.2, 0.0, 0.0),
                                       (0.999, 0.0, 0.0436, 0.0), (0.0, 0.1, 0.0)))
        + sender.packets(lf.Advance(1_000_000))
    )
    compact = lf.Sender(compact=True)
    packets = compact.packets(lf.Hello(caps=int(lf.Cap.COMPACT)))
    for k in range(4):  # anchor 3's frames: a key frame, then deltas (the last one with a new position)
        remotes = [(0, 5 + k, 0xAABBCCDD + k * 0x04C4B000, 0x8123 + k),
                   (1, 6 + k, 0x01020304 + k * 0x04C4B800, None)]
        frame = pack_frame(3, 9 + k, 0x11223344 + k * 0x04C4B400, remotes, (1.5, -2.0, 0.25 * (k // 3)))
        packets += compact.packets(lf.UwbRx(frame, (0xFFFFFFFFFF + k * 0x04C4B400) % (1 << 40), 100 * k))
    return {"connect": connect, "lockstep": lockstep, "compact": _app(packets)}


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: make_seeds.py <output dir>", file=sys.stderr)
        return 2
    out = Path(argv[1])
    out.mkdir(parents=True, exist_ok=True)
    for name, content in seeds().items():
        (out / name).write_bytes(content)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

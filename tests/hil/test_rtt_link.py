# SPDX-License-Identifier: GPL-3.0-or-later
"""The RTT link end to end on the host (firmware/LINK_FRAMES.md §10): the DUT side's C code
(firmware/link/rtt.c with firmware/link's reassembler and encoder, in build/fw/rtt/san/rtt_echo
under ASan+UBSan) keeps its control block and ring buffers in a shared file mapping; a stand-in
for OpenOCD finds the block by its id, follows its descriptors and moves the offsets as OpenOCD
does over SWD, and serves the channel on a loopback TCP port as OpenOCD's RTT server; the bench's
:class:`~hil.link.rtt_transport.RttLink` connects to it.

The rings are small (96 B up, 64 B down), so every exchange wraps them many times. No sleep
stands in for synchronisation: the tests wait for link frames (bounded), or for the DUT's own
counters in the mapping to reach a value (bounded polls of memory, as OpenOCD polls)."""

from __future__ import annotations

import mmap
import random
import select
import socket
import struct
import subprocess
import threading
import time
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from hil.link import frames as lf
from hil.link.rtt_transport import Deframer, RttLink, frame_packets

ROOT = Path(__file__).resolve().parents[2]
ECHO = ROOT / "build" / "fw" / "rtt" / "san" / "rtt_echo"
RTT_ID = b"SEGGER RTT\0"
CB_HEADER = 24
"""The id (16 bytes) and the two buffer counts (OpenOCD's RTT_CB_SIZE)."""
POLL_S = 0.001
"""The stand-in's polling interval (make rtt-server sets OpenOCD's to 1 ms)."""
UP_SIZE, DOWN_SIZE = 96, 64
WAIT_S = 10.0
SHARED = struct.Struct("<IIII")
"""rtt_echo_shared_t at offset 0 of the mapping: handled, up_dropped, bad_len, stop."""


@dataclass(frozen=True)
class Ring:
    """One buffer descriptor as OpenOCD reads it: where its fields and its bytes are."""

    wr_at: int
    rd_at: int
    buf_at: int
    size: int


class OpenOcdStandIn:
    """OpenOCD's RTT on a file mapping instead of SWD: ``rtt setup`` (search the region for the
    id), ``rtt start`` (read the block and its descriptors), ``rtt server start`` (one TCP client:
    its bytes go into the down buffer as room allows, the up buffer's bytes go to it)."""

    def __init__(self, mem: mmap.mmap, base: int, pointer_size: int) -> None:
        self._mem = mem
        at = mem.find(RTT_ID)
        assert at >= 0, "no RTT control block in the region"
        max_up, max_down = struct.unpack_from("<ii", mem, at + 16)
        assert (max_up, max_down) == (1, 1)
        ptr = "Q" if pointer_size == 8 else "I"
        descriptor = struct.Struct(f"<{ptr}{ptr}IIII")
        self.up = self._ring(descriptor, at + CB_HEADER, base, pointer_size)
        self.down = self._ring(descriptor, at + CB_HEADER + descriptor.size * max_up, base, pointer_size)
        self.up_bytes = bytearray()
        """Everything moved out of the up buffer, in order."""
        self.drain_up = threading.Event()
        self.drain_up.set()
        self.down_per_poll = 1 << 16
        """Bytes moved into the down buffer per poll at most (1: every partial packet is seen)."""
        self._pending = bytearray()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._server = socket.create_server(("127.0.0.1", 0))
        self.port = int(self._server.getsockname()[1])
        self._thread = threading.Thread(target=self._serve, name="rtt stand-in", daemon=True)
        self._thread.start()

    def _ring(self, descriptor: struct.Struct, at: int, base: int, pointer_size: int) -> Ring:
        _name, buf, size, _wr, _rd, _flags = descriptor.unpack_from(self._mem, at)
        fields = at + 2 * pointer_size + 4
        return Ring(fields, fields + 4, buf - base, size)

    def _u32(self, at: int) -> int:
        return int(struct.unpack_from("<I", self._mem, at)[0])

    def _read_up(self) -> bytes:
        r = self.up
        wr, rd = self._u32(r.wr_at), self._u32(r.rd_at)
        if wr >= rd:
            data = self._mem[r.buf_at + rd:r.buf_at + wr]
        else:
            data = self._mem[r.buf_at + rd:r.buf_at + r.size] + self._mem[r.buf_at:r.buf_at + wr]
        struct.pack_into("<I", self._mem, r.rd_at, wr)
        return data

    def _write_down(self, data: bytes) -> int:
        r = self.down
        wr, rd = self._u32(r.wr_at), self._u32(r.rd_at)
        n = min(len(data), (rd - wr - 1) % r.size, self.down_per_poll)
        for i in range(n):
            self._mem[r.buf_at + (wr + i) % r.size] = data[i]
        struct.pack_into("<I", self._mem, r.wr_at, (wr + n) % r.size)
        return n

    def inject(self, data: bytes) -> None:
        """Bytes for the down buffer that no client sent (a corrupt stream)."""
        with self._lock:
            self._pending += data

    def _serve(self) -> None:
        self._server.settimeout(WAIT_S)
        client, _ = self._server.accept()
        with client:
            while not self._stop.is_set():
                readable, _, _ = select.select([client], [], [], POLL_S)
                if readable:
                    data = client.recv(1 << 16)
                    if not data:
                        return
                    self.inject(data)
                with self._lock:
                    del self._pending[:self._write_down(bytes(self._pending))]
                if self.drain_up.is_set():
                    out = self._read_up()
                    self.up_bytes += out
                    client.sendall(out)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(WAIT_S)
        self._server.close()


@dataclass
class Bench:
    link: RttLink
    standin: OpenOcdStandIn
    mem: mmap.mmap

    def counters(self) -> tuple[int, int, int]:
        handled, dropped, bad, _stop = SHARED.unpack_from(self.mem, 0)
        return int(handled), int(dropped), int(bad)

    def wait_handled(self, n: int) -> None:
        """Polls the DUT's counter of handled packets until it reaches n (bounded)."""
        deadline = time.monotonic() + WAIT_S
        while self.counters()[0] < n:
            assert time.monotonic() < deadline, f"the DUT handled {self.counters()[0]} packets, not {n}"
            time.sleep(POLL_S)


@pytest.fixture
def bench(tmp_path: Path) -> Iterator[Bench]:
    built = subprocess.run(["make", "-s", str(ECHO.relative_to(ROOT))], cwd=ROOT, capture_output=True,
                           text=True, check=False)
    assert built.returncode == 0, f"building rtt_echo failed:\n{built.stdout}{built.stderr}"
    path = tmp_path / "ram"
    proc = subprocess.Popen([str(ECHO), str(path), str(UP_SIZE), str(DOWN_SIZE)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        word, address, size = proc.stdout.readline().split()
        assert word == "rtt"
        with path.open("r+b") as f:
            mem = mmap.mmap(f.fileno(), int(size))
        standin = OpenOcdStandIn(mem, int(address, 16), struct.calcsize("P"))
        link = RttLink("127.0.0.1", standin.port)
        yield Bench(link, standin, mem)
        link.close()
        standin.close()
        SHARED.pack_into(mem, 0, *SHARED.unpack_from(mem, 0)[:3], 1)
        _, err = proc.communicate(timeout=WAIT_S)
        assert proc.returncode == 0, f"rtt_echo failed ({proc.returncode}):\n{err}"
        mem.close()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _frames(rng: random.Random, n: int) -> list[bytes]:
    """Frames of every length class: the thesis P2P frame of LINK_FRAMES.md §8 (form 2, one
    packet) and random ones of 22..125 bytes (form 0, up to 6 packets)."""
    p2p = bytes.fromhex("0000000000000000000000000017cf000000000000f1f10000803f0000004000004040")
    return [p2p if i % 3 == 0 else rng.randbytes(rng.randint(22, lf.FRAME_MAX)) for i in range(n)]


def test_frames_go_down_and_up_byte_exact_through_wrapping_rings(bench: Bench) -> None:
    link = bench.link
    ack = link.hello(caps=int(lf.Cap.UWB_RX))
    assert (ack.version, ack.caps, ack.lockstep, ack.radio_id) == (2, int(lf.Cap.UWB_RX), False, 0x26)
    frames = _frames(random.Random(11), 60)
    down, crc = 0, 0
    for t, chunk in enumerate((frames[i:i + 10] for i in range(0, len(frames), 10)), start=1):
        for i, frame in enumerate(chunk):
            packets = link.uwb_rx_packets(frame, rx_ticks=i * 1000, dt_us=0)
            down += len(frame_packets(packets))
            link.send_packets(packets)
            crc = zlib.crc32(frame, crc)
        at = link.mark()
        result = link.advance(t)
        assert (result.frames, result.frames_crc, result.errors) == (10 * t, crc, t)
        got = link.since(at)
        assert [type(e) for e in got] == [lf.ErrorReport, lf.Ack]
        assert isinstance(got[0], lf.ErrorReport) and got[0].code == lf.ErrorCode.NOT_LOCKSTEP
    assert down > 20 * DOWN_SIZE  # both rings wrapped, many times
    assert len(bench.standin.up_bytes) > 2 * UP_SIZE
    # Up: the bytes that left the DUT's ring are exactly the framed encoding of what was decoded.
    messages = [e for e in link.since(0) if isinstance(e, lf.Message)]
    assert len(messages) == len(link.since(0)), "a reassembly error on the up stream"
    assert bytes(bench.standin.up_bytes) == frame_packets(
        [p for seq, m in enumerate(messages) for p in lf.encode(m, seq)])
    assert bench.counters()[1:] == (0, 0)


def test_a_packet_is_taken_only_when_all_its_bytes_are_there(bench: Bench) -> None:
    """The stand-in writes one byte per poll: the DUT sees every partial packet and waits."""
    link = bench.link
    link.hello()
    bench.standin.down_per_poll = 1
    frames = _frames(random.Random(5), 4)
    crc = 0
    for frame in frames:
        link.send_packets(link.uwb_rx_packets(frame, rx_ticks=0, dt_us=0))
        crc = zlib.crc32(frame, crc)
    result = link.advance(1)
    assert (result.frames, result.frames_crc, result.errors) == (len(frames), crc, 1)
    assert bench.counters()[2] == 0


def test_a_full_up_buffer_drops_and_counts_and_never_blocks(bench: Bench) -> None:
    link = bench.link
    link.hello()
    handled = bench.counters()[0]
    bench.standin.drain_up.clear()
    k = 8
    for t in range(1, k + 1):
        link.send(lf.Advance(t))
    bench.wait_handled(handled + k)  # the DUT went on while nobody emptied its up buffer
    # Each ADVANCE is answered ERROR (8 + 1 bytes) and ACK (30 + 1); the ring holds 95 bytes.
    used, dropped = 0, 0
    for n in [9, 31] * k:
        if used + n <= UP_SIZE - 1:
            used += n
        else:
            dropped += 1
    assert bench.counters()[1] == dropped > 0
    at = link.mark()
    bench.standin.drain_up.set()
    link.send(lf.Advance(k + 1))
    gap = link.wait_for(lf.RxError, at, WAIT_S)
    assert gap.code == lf.ErrorCode.SEQ_GAP
    assert (gap.rx_seq - gap.expected_seq) % 256 == dropped
    link.wait_for(lf.Ack, at, WAIT_S, match=lambda a: a.errors == k + 1)
    assert link.hello().version == 2  # still answering


def test_a_bad_length_byte_is_counted_and_skipped(bench: Bench) -> None:
    link = bench.link
    bench.standin.inject(bytes((0, lf.MTU + 1)))
    assert link.hello().version == 2
    assert bench.counters()[2] == 2


def test_the_deframer_takes_the_stream_in_any_chunks() -> None:
    packets = [bytes(range(n)) for n in (1, 30, 7, 2)]
    stream = frame_packets(packets) + bytes((0,)) + frame_packets([b"\x01\x02"])
    deframer = Deframer()
    out: list[bytes | None] = []
    for i in range(len(stream)):
        out += deframer.feed(stream[i:i + 1])
    assert out == [*packets, None, b"\x01\x02"]
    assert deframer.bad_lengths == 1
    with pytest.raises(ValueError, match="RTT carries"):
        frame_packets([b""])

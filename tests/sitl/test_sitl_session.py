# SPDX-License-Identifier: GPL-3.0-or-later
"""Sessions: cf-sitl serves the client that connected and no one else (firmware/sitl/session.h).

Packets from other local sockets (a log RESET, a lockstep HELLO) are dropped and counted
(``sitl.foreignDropped``) and change nothing for the owner; a second cflib client sees the
refusal on its console and is served when the owner's session ends; a silent owner's session
ends; in lockstep only the owner's HELLO counts.

Absence of a reply is shown without waiting for a timeout: UDP on loopback keeps one sender's
datagrams in order and cf-sitl handles them in order, so after a burst of foreign packets a
null probe from the same socket must be answered by the first datagram that comes back.
"""

from __future__ import annotations

import itertools
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie

from hil.link import frames as lf
from hil.link.cflib_transport import APP_HEADER_BYTE

from .conftest import TIMEOUT_S, LogCollector, Sitl, connected, running_sitl

LOG_RESET = bytes((0x51, 0x05))
"""Log port 5, channel 1, command RESET (0x05): as issue 13 sent it, it stopped the owner's logs."""
NULL_PROBE = b"\xff"
NULL_REPLY = b"\xf3"
SESSION_TIMEOUT_S = 1.0
"""A real-time session ends after this much silence from its owner (firmware/sitl/main.c)."""


def app_datagram(msg: lf.Message, seq: int = 0) -> bytes:
    """One single-packet link message as the datagram cflib's UDP driver sends."""
    (packet,) = lf.encode(msg, seq)
    return APP_HEADER_BYTE + packet


LOCKSTEP_HELLO = app_datagram(lf.Hello(lockstep=True))


@pytest.fixture
def foreign() -> Iterator[socket.socket]:
    """Another local UDP socket (its own ephemeral port)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        s.settimeout(TIMEOUT_S)
        yield s


def first_reply_after(sock: socket.socket, port: int) -> bytes:
    """Sends a null probe; the first datagram cf-sitl sends back (the probe's answer if cf-sitl
    answered nothing sent before it)."""
    sock.sendto(NULL_PROBE, ("127.0.0.1", port))
    data, _ = sock.recvfrom(64)
    return data


def samples_until(log: LogCollector, n: int) -> list[tuple[int, dict[str, Any]]]:
    """The block's samples once there are n (LogCollector.wait_samples waits only once)."""
    deadline = time.monotonic() + TIMEOUT_S
    while len(samples := log.snapshot()) < n:
        assert time.monotonic() < deadline, f"{n} log samples did not arrive in {TIMEOUT_S} s: {len(samples)}"
        time.sleep(0.01)  # the samples come at the block's period; the deadline bounds the wait
    return samples


def owner_port(scf: SyncCrazyflie) -> int:
    """The local port of cflib's UDP socket: the session's owner."""
    sock: Any = scf.cf.link.socket
    return int(sock.getsockname()[1])


def test_foreign_reset_and_hello_leave_the_owner_alone(sitl: Sitl, scf: SyncCrazyflie,
                                                       foreign: socket.socket) -> None:
    log = LogCollector(scf.cf, "owner", 10, ["sitl.foreignDropped", "sitl.crtpRx"])
    log.start()
    log.wait_samples(20)
    rounds = 5
    for _ in range(rounds):
        foreign.sendto(LOG_RESET, ("127.0.0.1", sitl.port))
        foreign.sendto(LOCKSTEP_HELLO, ("127.0.0.1", sitl.port))
    reply = first_reply_after(foreign, sitl.port)
    assert reply == NULL_REPLY, f"cf-sitl answered a foreign packet: {reply.hex(' ')}"
    # one more second of samples: none missing, at the block's period, foreign packets counted
    samples = samples_until(log, len(log.snapshot()) + 100)
    log.stop()
    stamps = [ts for ts, _ in samples]
    assert [b - a for a, b in itertools.pairwise(stamps)] == [10] * (len(stamps) - 1)
    assert samples[-1][1]["sitl.foreignDropped"] == 2 * rounds


class Console:
    """Console text a cflib client receives."""

    def __init__(self, cf: Crazyflie) -> None:
        self.text = ""
        self._cond = threading.Condition()
        cf.console.receivedChar.add_callback(self._on_text)

    def _on_text(self, text: str) -> None:
        with self._cond:
            self.text += text
            self._cond.notify_all()

    def line(self) -> str:
        with self._cond:
            assert self._cond.wait_for(lambda: "\n" in self.text, TIMEOUT_S), f"no line: {self.text!r}"
            return self.text


def test_a_second_client_is_refused_and_served_when_the_owner_leaves(sitl: Sitl, scf: SyncCrazyflie,
                                                                      tmp_path: Path) -> None:
    owner = owner_port(scf)
    log = LogCollector(scf.cf, "owner", 10, ["sitl.foreignDropped"])
    log.start()
    second = Crazyflie(rw_cache=str(tmp_path / "second"))
    console = Console(second)
    is_connected = threading.Event()
    second.connected.add_callback(lambda _uri: is_connected.set())
    second.open_link(sitl.uri)
    try:
        assert console.line() == f"cf-sitl busy: session owned by 127.0.0.1:{owner}\n"
        # the owner is not disturbed, the second client is not served meanwhile
        samples = samples_until(log, len(log.snapshot()) + 50)
        stamps = [ts for ts, _ in samples]
        assert stamps[-1] - stamps[0] == 10 * (len(stamps) - 1)
        assert samples[-1][1]["sitl.foreignDropped"] == 1  # the connect request
        assert not is_connected.is_set()
        log.stop()
        scf.close_link()
        assert is_connected.wait(TIMEOUT_S), "the waiting client was not served after the owner left"
    finally:
        second.close_link()


def test_a_client_connects_right_after_another_disconnects(sitl: Sitl, tmp_path: Path) -> None:
    with connected(sitl.uri, tmp_path / "a") as first:
        log = LogCollector(first.cf, "first", 10, ["sitl.crtpRx"])
        log.start()
        log.wait_samples(5)
    with connected(sitl.uri, tmp_path / "b") as second:
        log = LogCollector(second.cf, "second", 10, ["sitl.crtpRx"])
        log.start()
        log.wait_samples(20)


def test_a_silent_owner_loses_its_session(sitl: Sitl, foreign: socket.socket) -> None:
    echo = bytes((0xF0, 0x2A))  # link port, echo channel
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as owner:
        owner.settimeout(TIMEOUT_S)
        owner.sendto(echo, ("127.0.0.1", sitl.port))
        assert owner.recvfrom(64)[0] == echo
        foreign.sendto(echo, ("127.0.0.1", sitl.port))
        assert first_reply_after(foreign, sitl.port) == NULL_REPLY
        silent_from = time.monotonic()
        deadline = silent_from + 5 * SESSION_TIMEOUT_S
        while True:  # the owner says nothing more; the foreign socket asks until it is served
            foreign.sendto(echo, ("127.0.0.1", sitl.port))
            if (reply := first_reply_after(foreign, sitl.port)) == echo:
                break
            assert reply == NULL_REPLY
            assert time.monotonic() < deadline, "the silent owner's session did not end"
            time.sleep(0.05)  # the next ask; the deadline above bounds the wait
        assert time.monotonic() - silent_from >= SESSION_TIMEOUT_S
        assert foreign.recvfrom(64)[0] == NULL_REPLY  # the probe's answer, after the echo


def test_in_lockstep_only_the_owner_hello_counts(sitl_binary: Path, foreign: socket.socket) -> None:
    with running_sitl(sitl_binary, "--lockstep") as sitl, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as owner:
        owner.settimeout(TIMEOUT_S)
        up = lf.Reassembler(lf.UP)

        def receive() -> lf.Message | lf.RxError:
            data, _ = owner.recvfrom(64)
            assert data[:1] != NULL_REPLY and data[0] >> 4 == 13, data.hex(" ")
            (event,) = up.feed(data[1:])
            return event

        owner.sendto(app_datagram(lf.Hello(lockstep=True), 0), ("127.0.0.1", sitl.port))
        ack = receive()
        assert isinstance(ack, lf.HelloAck) and ack.lockstep and ack.now_us == 0
        # a real-time HELLO and a lockstep one from another socket: neither is honoured
        foreign.sendto(app_datagram(lf.Hello(lockstep=False), 0), ("127.0.0.1", sitl.port))
        foreign.sendto(LOCKSTEP_HELLO, ("127.0.0.1", sitl.port))
        assert first_reply_after(foreign, sitl.port) == NULL_REPLY
        owner.sendto(app_datagram(lf.Advance(1000), 1), ("127.0.0.1", sitl.port))
        advanced = receive()
        assert isinstance(advanced, lf.Ack) and advanced.t_us == 1000 and advanced.errors == 0

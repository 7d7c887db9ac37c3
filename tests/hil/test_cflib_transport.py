# SPDX-License-Identifier: GPL-3.0-or-later
"""AppLink's sending over cflib: on cflib's UDP link the bench puts on the wire exactly the datagrams
cflib's own UDP driver sends, a send that fails goes through cflib, and other links use cflib."""

from __future__ import annotations

import socket
from collections.abc import Iterator
from types import SimpleNamespace

import pytest
from cflib.crtp.crtpstack import CRTPPacket
from cflib.crtp.udpdriver import UdpDriver
from cflib.utils.callbacks import Caller

from hil.link import frames as lf
from hil.link.cflib_transport import APP_HEADER, AppLink

PACKETS = [b"\x01", bytes(range(30)), b"\x00" * 7, lf.Sender().packets(lf.Advance(123_456))[0]]


class FakeCrazyflie(SimpleNamespace):
    """What AppLink uses of a cflib Crazyflie: its link, send_packet (recorded) and app channel."""

    def __init__(self, link: object) -> None:
        super().__init__(link=link, appchannel=SimpleNamespace(packet_received=Caller()), sent=[])

    def send_packet(self, pk: CRTPPacket) -> None:
        self.sent.append(pk)


@pytest.fixture
def udp() -> Iterator[tuple[socket.socket, UdpDriver]]:
    """A UDP socket standing in for cf-sitl, and cflib's UDP driver connected to it."""
    server = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    server.bind(("127.0.0.1", 0))
    server.settimeout(10.0)
    driver = UdpDriver()
    driver.connect(f"udp://127.0.0.1:{server.getsockname()[1]}", None, None)
    yield server, driver
    driver.close()
    server.close()


def received(server: socket.socket, count: int) -> list[bytes]:
    return [server.recv(1024) for _ in range(count)]


def test_on_a_udp_link_the_datagrams_are_those_cflibs_driver_sends(
    udp: tuple[socket.socket, UdpDriver],
) -> None:
    server, driver = udp
    cf = FakeCrazyflie(driver)
    AppLink(cf).send_packets(PACKETS)
    ours = received(server, len(PACKETS))
    for p in PACKETS:
        driver.send_packet(CRTPPacket(APP_HEADER, p))
    assert ours == received(server, len(PACKETS))
    assert ours[1] == b"\xde" + bytes(range(30))  # port 13 (platform), channel 2 (app), as cflib writes it
    assert cf.sent == []


def test_a_datagram_that_cannot_be_sent_goes_through_cflib() -> None:
    driver = UdpDriver()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as unconnected:
        driver.socket = unconnected  # send() fails on it (no destination): cflib is handed the packets
        cf = FakeCrazyflie(driver)
        AppLink(cf).send_packets(PACKETS)
    assert [(pk.header, bytes(pk.data)) for pk in cf.sent] == [(0xDE, p) for p in PACKETS]


def test_other_links_send_through_cflib() -> None:
    cf = FakeCrazyflie(SimpleNamespace(name="radio"))
    AppLink(cf).send_packets(PACKETS)
    assert [bytes(pk.data) for pk in cf.sent] == PACKETS


def test_a_payload_above_the_mtu_is_refused(udp: tuple[socket.socket, UdpDriver]) -> None:
    _, driver = udp
    for cf in (FakeCrazyflie(driver), FakeCrazyflie(SimpleNamespace())):
        with pytest.raises(ValueError, match="31 bytes, the link's MTU is 30"):
            AppLink(cf).send_packets([bytes(31)])
        assert cf.sent == []

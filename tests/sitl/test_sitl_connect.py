# SPDX-License-Identifier: GPL-3.0-or-later
"""cflib 0.1.34 against cf-sitl: connect through fully_connected, TOCs, params, the link port,
the supervisor and cflib's scan probe."""

from __future__ import annotations

import socket
import struct
import subprocess
import threading
import zlib
from pathlib import Path
from typing import Any

import pytest
from cflib.crazyflie.log import LogTocElement
from cflib.crazyflie.param import ParamTocElement
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
from cflib.crtp.crtpstack import CRTPPacket

from .conftest import TIMEOUT_S, Sitl, Updates, connected, running_sitl

LOG_VARS = {
    **{("stateEstimate", n): "float" for n in ("x", "y", "z", "vx", "vy", "vz")},
    **{("ctrltarget", n): "float" for n in ("x", "y", "z", "vx", "vy", "vz")},
    **{("kalman", n): "float" for n in ("stateX", "stateY", "stateZ", "varPX", "varPY", "varPZ")},
    **{("stabilizer", n): "float" for n in ("roll", "pitch", "yaw")},
    ("pm", "vbat"): "float",
    ("sitl", "bodyDist"): "float",
    **{("fc", n): "float" for n in ("controlRate", "P2PRate", "rxRate", "vx", "vy", "vz", "latMean",
                                     "afcMean", "afcMax", "ralMean", "ralMax")},
    **{("fc", n): "uint32_t" for n in ("spSeq", "latCount", "latMax", "latP99", "lawRuns", "setpoints",
                                        "p2pRx", "p2pTx", "p2pMalformed", "p2pIgnored", "tablesOk",
                                        "tablesRejected", "ralRefusals", "ralDegenerate")},
    ("fc", "spStatus"): "uint8_t",
    ("fc", "ralStatus"): "uint8_t",
    **{("tdoaEngine", n): "float" for n in ("stRx", "stEst", "stTime", "stFound", "stCc", "stHit", "stMiss",
                                             "cc", "tdoa")},
    ("tdoaEngine", "tof"): "uint16_t",
    **{("sitl", n): "uint32_t" for n in ("uwbRx", "tdoaBad", "otherRx", "ekfUpdates", "ekfRejected",
                                          "radioEvents", "txCount", "linkErrors", "queueFull",
                                          "crtpRx", "crtpIgnored", "foreignDropped", "bodyCmds",
                                          "bodyRefused", "memWrites", "plantStates", "plantRefused")},
}


def f32(x: float) -> str:
    """A float as cflib shows a float32 parameter."""
    return str(struct.unpack("<f", struct.pack("<f", x))[0])


PID_DEFAULTS = {  # the firmware's platform_defaults_cf2.h gains: roll, pitch, yaw x kp, ki, kd, kff
    "pid_attitude": (6.0, 3.0, 0.0, 0.0, 6.0, 3.0, 0.0, 0.0, 6.0, 1.0, 0.35, 0.0),
    "pid_rate": (250.0, 500.0, 2.5, 0.0, 250.0, 500.0, 2.5, 0.0, 120.0, 16.7, 0.0, 0.0),
}
PID_NAMES = [f"{axis}_{gain}" for axis in ("roll", "pitch", "yaw") for gain in ("kp", "ki", "kd", "kff")]

PARAMS = {  # name: (type, read-only, default as cflib shows it)
    "fc.formationControl": ("uint8_t", False, "0"),
    "fc.missingDrone": ("uint8_t", False, "255"),
    "fc.mode": ("uint8_t", False, "0"),
    "fc.p2pTxRate": ("uint16_t", False, "0"),
    "fc.missingTimeout": ("uint32_t", False, "0"),
    "fc.posSource": ("uint8_t", False, "0"),
    "kalman.initialX": ("float", False, "0.0"),
    "kalman.initialY": ("float", False, "0.0"),
    "kalman.initialZ": ("float", False, "0.0"),
    "kalman.resetEstimation": ("uint8_t", False, "0"),
    "tdoaEngine.matchAlgo": ("uint8_t", False, "1"),
    "tdoaEngine.logId": ("uint8_t", False, "0"),
    "tdoaEngine.logOthrId": ("uint8_t", False, "1"),
    "tdoa3.stddev": ("float", False, f32(0.15)),
    "sitl.radioId": ("uint8_t", True, "38"),
    "sitl.imuNoise": ("uint8_t", False, "1"),
    "sitl.flying": ("uint8_t", False, "2"),
    "stabilizer.estimator": ("uint8_t", False, "2"),
    "stabilizer.controller": ("uint8_t", False, "0"),
    **{f"{group}.{name}": ("float", False, f32(value))
       for group, values in PID_DEFAULTS.items() for name, value in zip(PID_NAMES, values, strict=True)},
}


def toc_elements(toc: Any) -> list[Any]:
    return sorted((e for g in toc.toc.values() for e in g.values()), key=lambda e: e.ident)


def test_fully_connected_and_protocol_version(scf: SyncCrazyflie) -> None:
    cf = scf.cf
    assert cf.param.is_updated
    assert cf.platform.get_protocol_version() == 12


def test_log_toc_names_and_types(scf: SyncCrazyflie) -> None:
    elements = toc_elements(scf.cf.log.toc)
    got = {(e.group, e.name): e.ctype for e in elements}
    assert got == LOG_VARS
    assert [e.ident for e in elements] == list(range(len(elements)))


def test_param_toc_and_values(scf: SyncCrazyflie) -> None:
    cf = scf.cf
    elements = toc_elements(cf.param.toc)
    got = {f"{e.group}.{e.name}": (e.ctype, e.access == ParamTocElement.RO_ACCESS) for e in elements}
    assert got == {k: (t, ro) for k, (t, ro, _) in PARAMS.items()}
    values = {f"{g}.{n}": v for g, vs in cf.param.values.items() for n, v in vs.items()}
    assert values == {k: d for k, (_, _, d) in PARAMS.items()}


def expected_crc(elements: list[Any], type_byte: Any) -> int:
    """The documented TOC CRC: zlib CRC-32 over [type][group]0[name]0 of every entry in id order."""
    crc = 0
    for e in elements:
        crc = zlib.crc32(bytes([type_byte(e)]) + e.group.encode() + b"\0" + e.name.encode() + b"\0", crc)
    return crc


def test_toc_crc_is_computed_over_the_entries_and_the_cache_works(sitl: Sitl, tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    with connected(sitl.uri, cache) as s:
        log_elements = toc_elements(s.cf.log.toc)
        param_elements = toc_elements(s.cf.param.toc)
        log_toc, param_toc = s.cf.log.toc.toc, s.cf.param.toc.toc
    log_crc = expected_crc(log_elements, lambda e: LogTocElement.get_id_from_cstring(e.ctype))

    def param_type(e: Any) -> int:
        code = next(k for k, (name, _) in ParamTocElement.types.items() if name == e.ctype)
        return int(code) | (0x40 if e.access == ParamTocElement.RO_ACCESS else 0)

    param_crc = expected_crc(param_elements, param_type)
    assert log_crc != param_crc
    # cflib names its TOC cache files after the CRC the Crazyflie reported
    names = sorted(p.name for p in cache.glob("*.json"))
    assert names == sorted([f"{log_crc:08X}.json", f"{param_crc:08X}.json"])
    # a second connection takes both TOCs from the cache and still gets fully connected
    with connected(sitl.uri, cache) as s:
        assert {g: set(v) for g, v in s.cf.log.toc.toc.items()} == {g: set(v) for g, v in log_toc.items()}
        assert {g: set(v) for g, v in s.cf.param.toc.toc.items()} == {g: set(v) for g, v in param_toc.items()}
        assert s.cf.param.is_updated


def test_set_and_read_back_params(scf: SyncCrazyflie) -> None:
    cf = scf.cf
    mode = Updates(cf, "fc.mode")
    cf.param.set_value("fc.mode", 1)
    mode.wait("1")
    rate = Updates(cf, "fc.p2pTxRate")
    cf.param.set_value("fc.p2pTxRate", 300)
    rate.wait("300")
    # read back from the drone, not from cflib's cache
    mode.values.clear()
    cf.param.request_param_update("fc.mode")
    assert mode.wait("1") == ["1"]
    # a value the drone refuses: the echo, then VALUE_UPDATED with the value in force
    mode.values.clear()
    cf.param.set_value("fc.mode", 5)
    assert mode.wait("1") == ["5", "1"]
    assert cf.param.get_value("fc.mode") == "1"
    with pytest.raises(AttributeError):
        cf.param.set_value("sitl.radioId", 3)


def test_default_value(scf: SyncCrazyflie) -> None:
    got: list[Any] = []
    done = threading.Event()

    def cb(name: str, value: Any) -> None:
        got.append((name, value))
        done.set()

    scf.cf.param.set_value("fc.missingDrone", 2)
    scf.cf.param.get_default_value("fc.missingDrone", cb)
    assert done.wait(TIMEOUT_S)
    assert got == [("fc.missingDrone", 255)]


def test_echo_pings_give_a_latency(scf: SyncCrazyflie) -> None:
    seen = threading.Event()
    scf.cf.link_statistics.latency_updated.add_callback(lambda _latency: seen.set())
    assert seen.wait(TIMEOUT_S)


def test_supervisor_arming(scf: SyncCrazyflie) -> None:
    sup = scf.cf.supervisor
    assert sup.can_be_armed and not sup.is_armed
    replies: list[bytes] = []
    got = threading.Event()

    def on_reply(pk: Any) -> None:
        replies.append(bytes(pk.data))
        got.set()

    scf.cf.add_header_callback(on_reply, 9, 1)
    sup.send_arming_request(True)
    assert got.wait(TIMEOUT_S)
    assert replies == [bytes([0x81, 1, 1])]  # success, armed
    # cflib caches the bitfield for 0.1 s: ask the drone directly
    got.clear()
    scf.cf.add_header_callback(on_reply, 9, 0)
    pk = CRTPPacket()
    pk.set_header(9, 0)
    pk.data = bytes([0x0C])
    scf.cf.send_packet(pk)
    assert got.wait(TIMEOUT_S)
    assert replies[-1] == bytes([0x8C, 0b1011, 0])  # can be armed, is armed, can fly


def test_scan_probe_from_a_fresh_socket(sitl: Sitl) -> None:
    """cflib's udp scan sends one 0xFF byte from a fresh socket: any reply means found."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(TIMEOUT_S)
        s.connect(("127.0.0.1", sitl.port))
        s.send(b"\xff")
        assert s.recv(64) == b"\xf3"


def test_radio_id_argument(sitl_binary: Path, tmp_path: Path) -> None:
    with running_sitl(sitl_binary, "--radio-id", "0x17") as s:
        assert s.radio_id == 0x17
        with connected(s.uri, tmp_path / "cache") as c:
            assert c.cf.param.get_value("sitl.radioId") == str(0x17)


@pytest.mark.parametrize("args", [["--port", "70000"], ["--radio-id", "0x100"], ["--seed", "-1"],
                                  ["--bogus"]])
def test_bad_arguments_are_refused_with_the_option_named(sitl_binary: Path, args: list[str]) -> None:
    done = subprocess.run([str(sitl_binary), *args], capture_output=True, text=True, timeout=TIMEOUT_S,
                          check=False)
    assert done.returncode == 2
    assert args[0] in done.stderr

# SPDX-License-Identifier: GPL-3.0-or-later
"""HIL link frames, bench side: the Python half of ``firmware/LINK_FRAMES.md`` (section numbers
below refer to it; ``firmware/link/linkframe.c`` is the DUT half).

- Messages are frozen dataclasses, one per frame type.
- :class:`Sender` numbers and fragments messages into app-channel payloads (<= 30 bytes).
- :class:`Reassembler` checks sequence numbers, reassembles fragments and decodes; every loss,
  reorder, orphan or malformed packet comes out as a :class:`RxError` (never a mis-assembled
  message). It works for either direction (the bench uses ``UP``; ``DOWN`` mirrors the DUT).
- :func:`frame_form`, :func:`elide` and :func:`rebuild` implement the MAC-header elision (§3.1).
- Version 3 (§3.2, capability COMPACT): :class:`Sender` with ``compact`` delta-codes TDoA3 anchor
  frames against the previous one from the same anchor (:func:`delta_body`); the DOWN
  :class:`Reassembler` rebuilds them as the DUT does (:func:`delta_rebuild`).
"""

from __future__ import annotations

import enum
import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from emulator.codecs.lpp import LPP_HEADER_SHORT, LPP_TYPE_ANCHOR_POSITION
from emulator.codecs.mac import MAC_HEADER_LEN, MacHeader, anchor_header_bytes, cf_address
from emulator.codecs.tdoa3 import PACKET_TYPE_TDOA3
from emulator.errors import DecodeError
from emulator.types import Vec3

LINK_VERSION = 2
MTU = 30
"""APPCHANNEL_MTU: the largest app-channel payload."""
CONT_DATA = MTU - 2
TABLE_MAX = 4096
MAX_ADVANCE_US = 600_000_000
"""The largest step one ADVANCE may take (a DUT refuses more with TOO_FAR)."""
FRAME_MAX = 125
"""Longest UWB frame without its 2-byte FCS."""
ELIDED_BODY_MAX = FRAME_MAX - MAC_HEADER_LEN + 1
LPP_POSITION = bytes((LPP_HEADER_SHORT, LPP_TYPE_ANCHOR_POSITION))
"""LPP header and type that start the 14-byte anchor position appended to a TDoA3 packet."""
POSITION_TAIL = 12
"""The three float32 after ``LPP_POSITION``."""
TDOA3_ELIDED = 3
"""Bytes form 3 leaves out of the MAC payload: the type byte and the LPP header and type."""
UWB_RX_HEADER = 11
UWB_TX_HEADER = 13
TABLE_HEADER = 4
SOURCE_ID_OFFSET = 13
LINK_VERSION_COMPACT = 3
"""Version 2 plus the delta form of §3.2 (capability COMPACT); HELLO keeps version byte 2."""
DELTA_HEADER = 3
"""UWB_RX_DELTA start: type, seq, body_len (rx stamp and dt are in the body)."""
DELTA_BODY_MIN = 11
REF_SLOTS = 8
"""References a DUT keeps: the latest TDoA3 frame of anchor ``id``, in slot ``id % REF_SLOTS``."""
KEY_INTERVAL = 16
"""A compact sender sends every 16th frame of a slot in full (a key frame), so that a DUT which
lost its reference recovers within 16 frames of that anchor even if the bench never reads its ERROR."""
DELTA_ENTRIES_MAX = 15
PLANT_HEADER = 3
"""PLANT_STATE start: type, seq, body_len."""
PLANT_BODY = 38
"""PLANT_STATE body bytes (§4): dt_us u24, pos i24 x 3, vel, acc, q (4), omega i16 x 3."""
PLANT_POS_UNIT = 1e-3
"""m per count of a PLANT_STATE position (i24: +-8388 m)."""
PLANT_VEL_UNIT = 1e-3
"""m/s per count (i16: +-32.8 m/s)."""
PLANT_ACC_UNIT = 2e-3
"""m/s^2 per count (i16: +-65.5 m/s^2, 6.7 g)."""
PLANT_Q_UNIT = 1.0 / 32767.0
"""Per count of a quaternion component (i16)."""
PLANT_OMEGA_UNIT = 1e-3
"""rad/s per count (i16: +-32.8 rad/s, 1877 deg/s)."""


class T(enum.IntEnum):
    """Frame types (§2)."""

    HELLO = 0x01
    ADVANCE = 0x02
    IDEAL_POS = 0x03
    PLANT_STATE = 0x04
    UWB_RX = 0x10
    UWB_RX_DELTA = 0x14
    TABLE = 0x20
    CONT = 0x7F
    HELLO_ACK = 0x81
    ACK = 0x82
    TABLE_RESULT = 0x83
    ERROR = 0x84
    SETPOINT = 0x85
    UWB_TX = 0x90


class Form(enum.IntEnum):
    """UWB frame forms (§3.1): ``type & 3`` of a UWB_RX / UWB_TX start packet."""

    RAW = 0
    ANCHOR = 1
    P2P = 2
    TDOA3 = 3


class ErrorCode(enum.IntEnum):
    """ERROR codes (§5)."""

    SEQ_GAP = 1
    SEQ_STALE = 2
    ORPHAN_CONT = 3
    INTERRUPTED = 4
    MALFORMED = 5
    UNKNOWN_TYPE = 6
    QUEUE_FULL = 7
    TIME_BACKWARDS = 8
    NOT_LOCKSTEP = 9
    VERSION = 10
    TOO_FAR = 11
    NO_REF = 12


class Cap(enum.IntFlag):
    """Capability bits (§6)."""

    LOCKSTEP = 1 << 0
    UWB_RX = 1 << 1
    TABLE = 1 << 2
    IDEAL_POS = 1 << 3
    TX_MIRROR = 1 << 4
    SETPOINT = 1 << 5
    COMPACT = 1 << 6
    """Link-frame version 3: the DUT rebuilds UWB_RX_DELTA (§3.2)."""
    PLANT_STATE = 1 << 7
    """The DUT synthesises its IMU from PLANT_STATE frames (§4)."""


class SetpointKind(enum.IntEnum):
    POSITION = 1
    VELOCITY = 2


# --- messages, bench to DUT (§4) -----------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Hello:
    caps: int = 0
    lockstep: bool = False
    version: int = LINK_VERSION


@dataclass(frozen=True, slots=True)
class Advance:
    t_us: int


@dataclass(frozen=True, slots=True)
class IdealPos:
    dt_us: int
    pos: Vec3
    vel: Vec3


@dataclass(frozen=True, slots=True)
class PlantState:
    """The DUT's true body state at window base + dt_us (``hil.plant.BodyState``'s fields), sent in
    fixed point (§4): what the DUT synthesises its IMU from."""

    dt_us: int
    pos: Vec3
    vel: Vec3
    acc: Vec3
    """World acceleration without gravity, m/s^2."""
    q: tuple[float, float, float, float]
    """Body-to-world rotation, w x y z."""
    omega: Vec3
    """Body angular rate, rad/s."""


@dataclass(frozen=True, slots=True)
class UwbRx:
    """A frame for the DUT: its 40-bit RX stamp and RX time = window base + dt_us."""

    frame: bytes
    rx_ticks: int
    dt_us: int


@dataclass(frozen=True, slots=True)
class Table:
    blob: bytes


# --- messages, DUT to bench (§5) -----------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class HelloAck:
    version: int
    caps: int
    lockstep: bool
    radio_id: int
    now_us: int


@dataclass(frozen=True, slots=True)
class Ack:
    t_us: int
    frames: int
    frames_crc: int
    errors: int
    queued: int
    tx_count: int
    sp_seq: int


@dataclass(frozen=True, slots=True)
class TableResult:
    status: int
    total_len: int


@dataclass(frozen=True, slots=True)
class ErrorReport:
    """An ERROR frame: the DUT detected ``code`` on a packet it received."""

    code: ErrorCode
    rx_type: int
    expected_seq: int
    rx_seq: int
    errors: int


@dataclass(frozen=True, slots=True)
class Setpoint:
    sp_seq: int
    t_us: int
    kind: SetpointKind
    status: int
    z_hold: bool
    v: Vec3
    """POSITION: target x, y, z (m); VELOCITY: world-frame vx, vy, vz (m/s)."""
    z_hold_m: float


@dataclass(frozen=True, slots=True)
class UwbTx:
    """A frame the DUT transmitted, with its DW1000 TX stamp and DUT time (us)."""

    frame: bytes
    tx_ticks: int
    t_us: int


Down = Hello | Advance | IdealPos | PlantState | UwbRx | Table
Up = HelloAck | Ack | TableResult | ErrorReport | Setpoint | UwbTx
Message = Down | Up


@dataclass(frozen=True, slots=True)
class RxError:
    """A packet this side's :class:`Reassembler` refused (same codes as ERROR frames)."""

    code: ErrorCode
    rx_type: int
    expected_seq: int
    rx_seq: int


# --- field helpers -------------------------------------------------------------------------------


def _uint(value: int, bits: int, field: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < (1 << bits):
        raise ValueError(f"{field}: {value!r} is not an integer in 0..{(1 << bits) - 1}")
    return value


def _le(value: int, size: int) -> bytes:
    return value.to_bytes(size, "little")


def _vec(values: Sequence[float], field: str) -> Vec3:
    if len(values) != 3:
        raise ValueError(f"{field}: needs 3 components, got {len(values)}")
    try:
        packed = struct.pack("<3f", *values)
    except (struct.error, OverflowError) as exc:
        raise ValueError(f"{field}: {exc}") from exc
    x, y, z = struct.unpack("<3f", packed)
    return (x, y, z)


# --- MAC header elision (§3.1) -------------------------------------------------------------------

_P2P_TEMPLATE = MacHeader(0, 0, 0, 0, cf_address(0)).encode()


def _fixed(values: Sequence[float], unit: float, nbytes: int, field: str) -> bytes:
    """Finite values as nbytes two's-complement counts of ``unit`` each, rounded to nearest and
    clamped to the field's range (a sensor saturates; the frame never wraps)."""
    top = (1 << (8 * nbytes - 1)) - 1
    out = b""
    for v in values:
        if not math.isfinite(v):
            raise ValueError(f"{field}: non-finite value {v}")
        count = min(max(round(v / unit), -top - 1), top)
        out += (count & ((1 << (8 * nbytes)) - 1)).to_bytes(nbytes, "little")
    return out


def _from_fixed(data: bytes, unit: float, nbytes: int, count: int) -> tuple[float, ...]:
    return tuple(int.from_bytes(data[k * nbytes:(k + 1) * nbytes], "little", signed=True) * unit
                 for k in range(count))


_ZERO: Vec3 = (0.0, 0.0, 0.0)
LEVEL_STATE = PlantState(0, _ZERO, _ZERO, _ZERO, (1.0, 0.0, 0.0, 0.0), _ZERO)
"""A body at rest, level, at the origin (PLANT_STATE has one length: its cost on the link)."""


def plant_body(msg: PlantState) -> bytes:
    """The 38-byte PLANT_STATE body (§4)."""
    if len(msg.q) != 4:
        raise ValueError(f"plant.q: must be 4 numbers, got {len(msg.q)}")
    return (_le(_uint(msg.dt_us, 24, "plant.dt_us"), 3)
            + _fixed(_vec(msg.pos, "plant.pos"), PLANT_POS_UNIT, 3, "plant.pos")
            + _fixed(_vec(msg.vel, "plant.vel"), PLANT_VEL_UNIT, 2, "plant.vel")
            + _fixed(_vec(msg.acc, "plant.acc"), PLANT_ACC_UNIT, 2, "plant.acc")
            + _fixed(msg.q, PLANT_Q_UNIT, 2, "plant.q")
            + _fixed(_vec(msg.omega, "plant.omega"), PLANT_OMEGA_UNIT, 2, "plant.omega"))


def plant_state(body: bytes) -> PlantState:
    """Decodes a PLANT_STATE body (the values the DUT sees, quantised)."""
    pos = _from_fixed(body[3:12], PLANT_POS_UNIT, 3, 3)
    vel = _from_fixed(body[12:18], PLANT_VEL_UNIT, 2, 3)
    acc = _from_fixed(body[18:24], PLANT_ACC_UNIT, 2, 3)
    q = _from_fixed(body[24:32], PLANT_Q_UNIT, 2, 4)
    omega = _from_fixed(body[32:38], PLANT_OMEGA_UNIT, 2, 3)
    return PlantState(int.from_bytes(body[0:3], "little"), (pos[0], pos[1], pos[2]), (vel[0], vel[1], vel[2]),
                      (acc[0], acc[1], acc[2]), (q[0], q[1], q[2], q[3]), (omega[0], omega[1], omega[2]))


def _header_matches(frame: bytes, template: bytes) -> bool:
    return (
        frame[:SOURCE_ID_OFFSET] == template[:SOURCE_ID_OFFSET]
        and frame[SOURCE_ID_OFFSET + 1 : MAC_HEADER_LEN] == template[SOURCE_ID_OFFSET + 1 : MAC_HEADER_LEN]
    )


def _is_tdoa3_with_position(frame: bytes) -> bool:
    """The MAC payload starts with the TDoA3 type and ends with the 14-byte LPP position."""
    return (len(frame) >= MAC_HEADER_LEN + 1 + len(LPP_POSITION) + POSITION_TAIL
            and frame[MAC_HEADER_LEN] == PACKET_TYPE_TDOA3
            and frame[-POSITION_TAIL - 2 : -POSITION_TAIL] == LPP_POSITION)


def frame_form(frame: bytes) -> Form:
    """The form an encoder uses: TDOA3 / ANCHOR / P2P when the frame matches that template exactly."""
    if len(frame) <= MAC_HEADER_LEN:
        return Form.RAW
    if _header_matches(frame, anchor_header_bytes(0)):
        return Form.TDOA3 if _is_tdoa3_with_position(frame) else Form.ANCHOR
    if _header_matches(frame, _P2P_TEMPLATE):
        return Form.P2P
    return Form.RAW


def _check_frame(frame: bytes, field: str) -> None:
    if not MAC_HEADER_LEN < len(frame) <= FRAME_MAX:
        raise ValueError(f"{field}: a frame is {MAC_HEADER_LEN + 1}..{FRAME_MAX} bytes, got {len(frame)}")


def elide(frame: bytes) -> tuple[Form, bytes]:
    """The message body of ``frame``: the whole frame (RAW), source id + MAC payload (ANCHOR, P2P),
    or source id + MAC payload without its type byte and its position's LPP header (TDOA3)."""
    _check_frame(frame, "frame")
    form = frame_form(frame)
    if form is Form.RAW:
        return form, bytes(frame)
    source = bytes((frame[SOURCE_ID_OFFSET],))
    if form is Form.TDOA3:
        return form, source + frame[MAC_HEADER_LEN + 1 : -POSITION_TAIL - 2] + frame[-POSITION_TAIL:]
    return form, source + bytes(frame[MAC_HEADER_LEN:])


def _body_len_ok(form: int, body_len: int) -> bool:
    if form == Form.RAW:
        return MAC_HEADER_LEN + 1 <= body_len <= FRAME_MAX
    if form == Form.TDOA3:
        return 1 + POSITION_TAIL <= body_len <= ELIDED_BODY_MAX - TDOA3_ELIDED
    return form in (Form.ANCHOR, Form.P2P) and 2 <= body_len <= ELIDED_BODY_MAX


def rebuild(form: int, body: bytes) -> bytes:
    """The frame of a message body; :class:`DecodeError` if the length does not fit the form."""
    if not _body_len_ok(form, len(body)):
        raise DecodeError("uwb.body_len", f"{len(body)} bytes is out of range for form {form}")
    if form == Form.RAW:
        return bytes(body)
    if form == Form.TDOA3:
        return (anchor_header_bytes(body[0]) + bytes((PACKET_TYPE_TDOA3,)) + bytes(body[1:-POSITION_TAIL])
                + LPP_POSITION + bytes(body[-POSITION_TAIL:]))
    if form == Form.ANCHOR:
        header = anchor_header_bytes(body[0])
    else:
        header = MacHeader(0, 0, 0, 0, cf_address(body[0])).encode()
    return header + bytes(body[1:])


# --- version 3: TDoA3 frames delta-coded against the previous one from the same anchor (§3.2) ---

_TDOA3_HEADER = 7
"""type, seq, tx u32, count."""
_POSITION = len(LPP_POSITION) + POSITION_TAIL
_MASK32 = 0xFFFF_FFFF
_CTL_POSITION, _CTL_RX_DELTA, _CTL_IDS, _CTL_SHORT = 0x01, 0x02, 0x04, 0x08


@dataclass(frozen=True, slots=True)
class Tdoa3Ref:
    """A TDoA3 anchor frame that can serve as a reference (form 3, at most 15 entries that walk to
    its position exactly, a 7-bit seq), parsed; ``entries`` are (id, seq|hasDistance, rx, tof)."""

    anchor_id: int
    seq: int
    tx: int
    entries: tuple[tuple[int, int, int, int | None], ...]
    position: bytes
    rx_ticks: int


def parse_ref(frame: bytes, rx_ticks: int) -> Tdoa3Ref | None:
    """``frame`` as a reference, or None if it cannot be one (both sides apply the same rule)."""
    if len(frame) > FRAME_MAX or frame_form(frame) is not Form.TDOA3:
        return None
    p = frame[MAC_HEADER_LEN:]
    end = len(p) - _POSITION
    if end < _TDOA3_HEADER or p[1] > 0x7F or p[6] > DELTA_ENTRIES_MAX:
        return None
    entries: list[tuple[int, int, int, int | None]] = []
    off = _TDOA3_HEADER
    for _ in range(p[6]):
        size = 8 if off + 6 <= end and p[off + 1] & 0x80 else 6
        if off + size > end:
            return None
        tof = int.from_bytes(p[off + 6 : off + 8], "little") if size == 8 else None
        entries.append((p[off], p[off + 1], int.from_bytes(p[off + 2 : off + 6], "little"), tof))
        off += size
    if off != end:
        return None
    return Tdoa3Ref(frame[SOURCE_ID_OFFSET], p[1], int.from_bytes(p[2:6], "little"), tuple(entries),
                    bytes(p[-POSITION_TAIL:]), rx_ticks)


def _varint(value: int) -> bytes:
    out = bytearray()
    while value >= 0x80:
        out.append(0x80 | (value & 0x7F))
        value >>= 7
    return bytes(out + bytes((value,)))


def _signed(value: int, bits: int) -> int:
    value &= (1 << bits) - 1
    return value - (1 << bits) if value >> (bits - 1) else value


def _short_entry(cur: tuple[int, int, int, int | None], ref: tuple[int, int, int, int | None]) -> int | None:
    """The short code of an entry against the reference's entry with the same id (None: no fit)."""
    dseq = ((cur[1] & 0x7F) - (ref[1] & 0x7F)) & 0x7F
    if (cur[1] ^ ref[1]) & 0x80 or dseq > 7:
        return None
    dtof = 0 if cur[3] is None or ref[3] is None else _signed(cur[3] - ref[3], 16)
    return (dseq << 4) | (dtof & 0x0F) if -8 <= dtof <= 7 else None


def delta_body(cur: Tdoa3Ref, ref: Tdoa3Ref, dt_us: int) -> bytes | None:
    """The UWB_RX_DELTA body of ``cur`` against ``ref`` (same anchor), None when it does not fit."""
    dseq = (cur.seq - ref.seq) & 0x7F
    if cur.anchor_id != ref.anchor_id or dseq > 15:
        return None
    rx_delta = (cur.rx_ticks - ref.rx_ticks) % (1 << 40)
    same_ids = [e[0] for e in cur.entries] == [e[0] for e in ref.entries]
    pairs = zip(cur.entries, ref.entries, strict=True) if same_ids else ()
    shorts = [_short_entry(c, r) for c, r in pairs] if same_ids else [None]
    short = all(code is not None for code in shorts)
    ctl = dseq << 4 | (_CTL_POSITION if cur.position == ref.position else 0)
    ctl |= _CTL_RX_DELTA if rx_delta <= _MASK32 else 0
    ctl |= (_CTL_IDS if same_ids else 0) | (_CTL_SHORT if short else 0)
    out = bytearray((cur.anchor_id, ctl))
    out += _le(rx_delta, 4) if ctl & _CTL_RX_DELTA else _le(cur.rx_ticks, 5)
    out += _varint(dt_us) + _le((cur.tx - ref.tx) & _MASK32, 4)
    if not same_ids:
        out += bytes([len(cur.entries)] + [e[0] for e in cur.entries])
    previous = {}
    for entry in reversed(ref.entries):
        previous[entry[0]] = entry
    for k, entry in enumerate(cur.entries):
        base = previous.get(entry[0])
        if short:
            out += bytes((shorts[k] or 0,)) + _le((entry[2] - ref.entries[k][2]) & _MASK32, 4)
            continue
        out.append(entry[1])
        out += _le(entry[2] if base is None else (entry[2] - base[2]) & _MASK32, 4)
        if entry[3] is not None:
            out += _le(entry[3], 2)
    if not ctl & _CTL_POSITION:
        out += cur.position
    return bytes(out)


class _Body:
    """Reads a delta body field by field; DecodeError when it runs short."""

    def __init__(self, body: bytes) -> None:
        self.body, self.off = body, 0

    def take(self, n: int) -> int:
        if self.off + n > len(self.body):
            raise DecodeError("uwb_delta.body", f"{len(self.body)} bytes end inside a field")
        self.off += n
        return int.from_bytes(self.body[self.off - n : self.off], "little")

    def varint(self) -> int:
        value = 0
        for shift in range(0, 28, 7):
            byte = self.take(1)
            value |= (byte & 0x7F) << shift
            if not byte & 0x80:
                return value if value < 1 << 24 else -1
        return -1


def delta_rebuild(body: bytes, ref: Tdoa3Ref | None) -> tuple[bytes, int, int]:
    """The frame, rx_ticks and dt_us of a UWB_RX_DELTA body against the DUT's reference of its
    anchor; DecodeError (``uwb_delta.no_ref`` when ``ref`` is None or of another anchor)."""
    r = _Body(body)
    anchor_id, ctl = r.take(1), r.take(1)
    if ref is None or ref.anchor_id != anchor_id:
        raise DecodeError("uwb_delta.no_ref", f"no reference frame of anchor {anchor_id}")
    if ctl & _CTL_SHORT and not ctl & _CTL_IDS:
        raise DecodeError("uwb_delta.ctl", f"control byte {ctl:#04x}")
    rx_ticks = ((ref.rx_ticks + r.take(4)) % (1 << 40)) if ctl & _CTL_RX_DELTA else r.take(5)
    dt_us = r.varint()
    if dt_us < 0:
        raise DecodeError("uwb_delta.dt_us", "not a varint below 2^24")
    tx = (ref.tx + r.take(4)) & _MASK32
    ids = [e[0] for e in ref.entries] if ctl & _CTL_IDS else [r.take(1) for _ in range(r.take(1))]
    previous = {}
    for entry in reversed(ref.entries):
        previous[entry[0]] = entry
    out = bytearray(anchor_header_bytes(anchor_id))
    out += bytes((PACKET_TYPE_TDOA3, (ref.seq + (ctl >> 4)) & 0x7F)) + _le(tx, 4) + bytes((len(ids),))
    for k, anchor in enumerate(ids):
        if ctl & _CTL_SHORT:
            code, base = r.take(1), ref.entries[k]
            if code & 0x80:
                raise DecodeError("uwb_delta.entry", f"short code {code:#04x}")
            seq = (base[1] & 0x80) | (((base[1] & 0x7F) + (code >> 4)) & 0x7F)
            out += bytes((anchor, seq)) + _le((base[2] + r.take(4)) & _MASK32, 4)
            if base[3] is not None:
                out += _le((base[3] + _signed(code, 4)) & 0xFFFF, 2)
            continue
        seq, found = r.take(1), previous.get(anchor)
        rx = r.take(4)
        out += bytes((anchor, seq)) + _le(rx if found is None else (found[2] + rx) & _MASK32, 4)
        if seq & 0x80:
            out += _le(r.take(2), 2)
    position = ref.position if ctl & _CTL_POSITION else bytes(body[r.off : r.off + POSITION_TAIL])
    r.take(0 if ctl & _CTL_POSITION else POSITION_TAIL)
    if r.off != len(body) or len(out) + _POSITION > FRAME_MAX:
        raise DecodeError("uwb_delta.body", f"{len(body)} bytes do not match its fields")
    return bytes(out) + LPP_POSITION + position, rx_ticks, dt_us


# --- encoding ------------------------------------------------------------------------------------


Encoded = tuple[bytes, bytes]
"""A message before fragmentation: its first packet's header (seq byte 0) and its body (b"" for a
single-packet message, whose header is the whole packet)."""


def _fragments(head: bytes, body: bytes, seq: int) -> list[bytes]:
    """The start packet and the CONT packets of a message, numbered from ``seq`` (mod 256)."""
    room = MTU - len(head)
    packets = [bytes((head[0], seq & 0xFF)) + head[2:] + body[:room]]
    for k in range(room, len(body), CONT_DATA):
        seq += 1
        packets.append(bytes((T.CONT, seq & 0xFF)) + body[k : k + CONT_DATA])
    return packets


def _uwb_start(base: int, frame: bytes, stamp: int, when: bytes, field: str) -> Encoded:
    _uint(stamp, 40, f"{field}.ticks")
    form, body = elide(frame)
    return bytes([base + form, 0, len(body)]) + _le(stamp, 5) + when, body


def _uwb_rx(frame: bytes, rx_ticks: int, dt_us: int) -> Encoded:
    return _uwb_start(T.UWB_RX, frame, rx_ticks, _le(_uint(dt_us, 24, "uwb_rx.dt_us"), 3), "uwb_rx")


def _encode_down(msg: Down) -> Encoded:
    match msg:
        case Hello(caps, lockstep, version):
            body = bytes([_uint(version, 8, "hello.version")]) + _le(_uint(caps, 16, "hello.caps"), 2)
            return bytes([T.HELLO, 0]) + body + bytes([1 if lockstep else 0]), b""
        case Advance(t_us):
            return bytes([T.ADVANCE, 0]) + _le(_uint(t_us, 64, "advance.t_us"), 8), b""
        case IdealPos(dt_us, pos, vel):
            state = struct.pack("<3f3f", *_vec(pos, "ideal.pos"), *_vec(vel, "ideal.vel"))
            return bytes([T.IDEAL_POS, 0]) + _le(_uint(dt_us, 24, "ideal.dt_us"), 3) + state, b""
        case PlantState():
            return bytes([T.PLANT_STATE, 0, PLANT_BODY]), plant_body(msg)
        case UwbRx(frame, rx_ticks, dt_us):
            return _uwb_rx(frame, rx_ticks, dt_us)
        case Table(blob):
            if not 1 <= len(blob) <= TABLE_MAX:
                raise ValueError(f"table.blob: 1..{TABLE_MAX} bytes, got {len(blob)}")
            return bytes([T.TABLE, 0]) + _le(len(blob), 2), bytes(blob)


def _encode_up(msg: Up) -> Encoded:
    match msg:
        case HelloAck(version, caps, lockstep, radio_id, now_us):
            body = bytes([_uint(version, 8, "hello_ack.version")]) + _le(_uint(caps, 16, "hello_ack.caps"), 2)
            body += bytes([1 if lockstep else 0, _uint(radio_id, 8, "hello_ack.radio_id")])
            return bytes([T.HELLO_ACK, 0]) + body + _le(_uint(now_us, 64, "hello_ack.now_us"), 8), b""
        case Ack(t_us, frames, frames_crc, errors, queued, tx_count, sp_seq):
            body = struct.pack("<QIIHHII", t_us, frames, frames_crc, errors, queued, tx_count, sp_seq)
            return bytes([T.ACK, 0]) + body, b""
        case TableResult(status, total_len):
            return bytes([T.TABLE_RESULT, 0]) + struct.pack("<bH", status, total_len), b""
        case ErrorReport(code, rx_type, expected_seq, rx_seq, errors):
            body = bytes([code, rx_type, expected_seq, rx_seq]) + _le(_uint(errors, 16, "error.errors"), 2)
            return bytes([T.ERROR, 0]) + body, b""
        case Setpoint(sp_seq, t_us, kind, status, z_hold, v, z_hold_m):
            head = _le(_uint(sp_seq, 32, "setpoint.sp_seq"), 4) + _le(_uint(t_us, 40, "setpoint.t_us"), 5)
            head += bytes([kind, status, 1 if z_hold else 0])
            return bytes([T.SETPOINT, 0]) + head + struct.pack("<3ff", *_vec(v, "setpoint.v"), z_hold_m), b""
        case UwbTx(frame, tx_ticks, t_us):
            when = _le(_uint(t_us, 40, "uwb_tx.t_us"), 5)
            return _uwb_start(T.UWB_TX, frame, tx_ticks, when, "uwb_tx")


def _encode_unnumbered(msg: Message) -> Encoded:
    if isinstance(msg, Hello | Advance | IdealPos | PlantState | UwbRx | Table):
        return _encode_down(msg)
    if isinstance(msg, HelloAck | Ack | TableResult | ErrorReport | Setpoint | UwbTx):
        return _encode_up(msg)
    raise TypeError(f"not a link message: {type(msg).__name__}")


def encode(msg: Message, seq: int) -> list[bytes]:
    """The packets of ``msg``, numbered from ``seq`` (mod 256). ValueError names a bad field."""
    _uint(seq, 8, "seq")
    try:
        return _fragments(*_encode_unnumbered(msg), seq)
    except struct.error as exc:
        raise ValueError(f"{type(msg).__name__}: {exc}") from exc


class Sender:
    """Numbers the packets of one direction. ``compact`` (version 3, once the DUT's HELLO_ACK
    announced COMPACT): TDoA3 anchor frames go as UWB_RX_DELTA against this sender's reference of
    the anchor, which is what the DUT holds (§3.2), with a full key frame every KEY_INTERVAL."""

    def __init__(self, seq: int = 0, compact: bool = False) -> None:
        self.seq = _uint(seq, 8, "seq")
        self.compact = compact
        self._refs: dict[int, Tdoa3Ref] = {}
        self._since_key: dict[int, int] = {}

    def packets(self, msg: Message) -> list[bytes]:
        if isinstance(msg, UwbRx):
            return self.uwb_rx(msg.frame, msg.rx_ticks, msg.dt_us)
        if isinstance(msg, Hello):
            self.forget()
        return self._numbered(encode(msg, self.seq))

    def forget(self) -> None:
        """Drops every reference (a HELLO; or an ERROR from the DUT, which dropped its own): the
        next frame of each anchor goes in full."""
        self._refs.clear()
        self._since_key.clear()

    def uwb_rx(self, frame: bytes, rx_ticks: int, dt_us: int) -> list[bytes]:
        """``packets(UwbRx(frame, rx_ticks, dt_us))`` without building the message (the hot path)."""
        head, body = _uwb_rx(frame, rx_ticks, dt_us)
        if self.compact:
            cur = parse_ref(frame, rx_ticks)
            if cur is not None:
                slot = cur.anchor_id % REF_SLOTS
                ref, count = self._refs.get(slot), self._since_key.get(slot, 0)
                self._refs[slot] = cur
                delta = delta_body(cur, ref, dt_us) if ref is not None and count + 1 < KEY_INTERVAL else None
                if delta is not None and DELTA_HEADER + len(delta) <= UWB_RX_HEADER + len(body):
                    self._since_key[slot] = count + 1
                    return self._numbered(_fragments(bytes((T.UWB_RX_DELTA, 0, len(delta))), delta, self.seq))
                self._since_key[slot] = 0
        return self._numbered(_fragments(head, body, self.seq))

    def _numbered(self, out: list[bytes]) -> list[bytes]:
        self.seq = (self.seq + len(out)) & 0xFF
        return out


# --- decoding and reassembly ---------------------------------------------------------------------

Direction = Literal["up", "down"]
UP: Direction = "up"
"""What the bench receives (DUT to bench)."""
DOWN: Direction = "down"
"""What the DUT receives (bench to DUT)."""

_SINGLE_LEN: dict[Direction, dict[int, int]] = {
    "down": {T.HELLO: 6, T.ADVANCE: 10, T.IDEAL_POS: 29},
    "up": {T.HELLO_ACK: 15, T.ACK: 30, T.TABLE_RESULT: 5, T.ERROR: 8, T.SETPOINT: 30},
}
_RESYNC: dict[Direction, int] = {"down": T.HELLO, "up": T.HELLO_ACK}
_UWB_BASE: dict[Direction, int] = {"down": T.UWB_RX, "up": T.UWB_TX}


def _decode_single(p: bytes) -> Message:
    t = p[0]
    if t == T.HELLO:
        return Hello(caps=int.from_bytes(p[3:5], "little"), lockstep=bool(p[5] & 1), version=p[2])
    if t == T.ADVANCE:
        return Advance(int.from_bytes(p[2:10], "little"))
    if t == T.IDEAL_POS:
        v = struct.unpack_from("<6f", p, 5)
        return IdealPos(int.from_bytes(p[2:5], "little"), (v[0], v[1], v[2]), (v[3], v[4], v[5]))
    if t == T.HELLO_ACK:
        caps, now_us = int.from_bytes(p[3:5], "little"), int.from_bytes(p[7:15], "little")
        return HelloAck(p[2], caps, bool(p[5] & 1), p[6], now_us)
    if t == T.ACK:
        return Ack(*struct.unpack_from("<QIIHHII", p, 2))
    if t == T.TABLE_RESULT:
        status, total = struct.unpack_from("<bH", p, 2)
        return TableResult(status, total)
    if t == T.ERROR:
        try:
            code = ErrorCode(p[2])
        except ValueError as exc:
            raise DecodeError("error.code", f"unknown code {p[2]}") from exc
        return ErrorReport(code, p[3], p[4], p[5], int.from_bytes(p[6:8], "little"))
    try:
        kind = SetpointKind(p[11])
    except ValueError as exc:
        raise DecodeError("setpoint.kind", f"unknown kind {p[11]}") from exc
    vx, vy, vz, z_hold_m = struct.unpack_from("<4f", p, 14)
    return Setpoint(int.from_bytes(p[2:6], "little"), int.from_bytes(p[6:11], "little"), kind, p[12],
                    bool(p[13] & 1), (vx, vy, vz), z_hold_m)


Events = list[Message | RxError]


@dataclass(slots=True)
class _Partial:
    start: bytes
    total: int
    body: bytearray


class Reassembler:
    """Receives one direction's packets (§1, §3): ``feed`` returns the complete messages and
    the errors the packet caused, in order. Counts: ``errors`` and ``messages``."""

    def __init__(self, direction: Direction) -> None:
        if direction not in _RESYNC:
            raise ValueError(f"direction: must be 'up' or 'down', got {direction!r}")
        self.direction: Direction = direction
        self.expected: int | None = None
        self.errors = 0
        self.messages = 0
        self._partial: _Partial | None = None
        self._refs: dict[int, Tdoa3Ref] = {}
        """DOWN: the DUT's references (§3.2), slot -> the latest TDoA3 frame rebuilt there."""

    def _error(self, out: Events, code: ErrorCode, rx_type: int, expected: int, seq: int) -> None:
        self.errors += 1
        if code != ErrorCode.NO_REF:
            self._refs.clear()
        out.append(RxError(code, rx_type, expected, seq))

    def feed(self, packet: bytes) -> Events:
        out: Events = []
        expected = self.expected if self.expected is not None else 0
        if not 2 <= len(packet) <= MTU:
            self._error(out, ErrorCode.MALFORMED, packet[0] if packet else 0, expected,
                        packet[1] if len(packet) > 1 else 0)
            return out
        t, seq = packet[0], packet[1]
        singles = _SINGLE_LEN[self.direction]
        if t == _RESYNC[self.direction] and len(packet) == singles[t]:
            self.expected = (seq + 1) & 0xFF
            self._partial = None
            self._refs.clear()
            return self._deliver(out, _decode_single(packet))
        if self.expected is not None and seq != self.expected:
            if (seq - self.expected) & 0xFF >= 128:
                self._error(out, ErrorCode.SEQ_STALE, t, self.expected, seq)
                return out
            self._error(out, ErrorCode.SEQ_GAP, t, self.expected, seq)
            self._partial = None
        self.expected = (seq + 1) & 0xFF
        if t == T.CONT:
            return self._cont(out, packet, expected)
        base = _UWB_BASE[self.direction]
        down_start = t in (T.TABLE, T.UWB_RX_DELTA, T.PLANT_STATE) and self.direction == DOWN
        is_start = base <= t <= base + Form.TDOA3 or down_start
        if not is_start and t not in singles:
            self._error(out, ErrorCode.UNKNOWN_TYPE, t, expected, seq)
            return out
        if self._partial is not None:
            self._error(out, ErrorCode.INTERRUPTED, t, expected, seq)
            self._partial = None
        if not is_start:
            if len(packet) != singles[t]:
                self._error(out, ErrorCode.MALFORMED, t, expected, seq)
                return out
            try:
                return self._deliver(out, _decode_single(packet))
            except DecodeError:
                self._error(out, ErrorCode.MALFORMED, t, expected, seq)
                return out
        return self._start(out, packet, expected)

    def _deliver(self, out: Events, msg: Message) -> Events:
        self.messages += 1
        out.append(msg)
        return out

    def _start(self, out: Events, p: bytes, expected: int) -> Events:
        t = p[0]
        if t == T.TABLE:
            header = TABLE_HEADER
            total = int.from_bytes(p[2:4], "little") if len(p) >= header else 0
            ok = 1 <= total <= TABLE_MAX
        elif t == T.UWB_RX_DELTA:
            header = DELTA_HEADER
            total = p[2] if len(p) >= header else 0
            ok = total >= DELTA_BODY_MIN
        elif t == T.PLANT_STATE:
            header = PLANT_HEADER
            total = p[2] if len(p) >= header else 0
            ok = total == PLANT_BODY
        else:
            header = UWB_RX_HEADER if self.direction == DOWN else UWB_TX_HEADER
            total = p[2] if len(p) >= header else 0
            ok = _body_len_ok(t & 3, total)
        if not ok or len(p) != header + min(total, MTU - header):
            self._error(out, ErrorCode.MALFORMED, t, expected, p[1])
            return out
        self._partial = _Partial(p[:header], total, bytearray(p[header:]))
        return self._maybe_finish(out, expected, p[1])

    def _cont(self, out: Events, p: bytes, expected: int) -> Events:
        part = self._partial
        if part is None:
            self._error(out, ErrorCode.ORPHAN_CONT, T.CONT, expected, p[1])
            return out
        if len(p) != 2 + min(part.total - len(part.body), CONT_DATA):
            self._error(out, ErrorCode.MALFORMED, T.CONT, expected, p[1])
            self._partial = None
            return out
        part.body += p[2:]
        return self._maybe_finish(out, expected, p[1])

    def _maybe_finish(self, out: Events, expected: int, seq: int) -> Events:
        part = self._partial
        if part is None or len(part.body) < part.total:
            return out
        self._partial = None
        h, body = part.start, bytes(part.body)
        if h[0] == T.TABLE:
            return self._deliver(out, Table(body))
        if h[0] == T.PLANT_STATE:
            return self._deliver(out, plant_state(body))
        if h[0] == T.UWB_RX_DELTA:
            try:
                frame, stamp, dt_us = delta_rebuild(body, self._refs.get(body[0] % REF_SLOTS))
            except DecodeError as exc:
                code = ErrorCode.NO_REF if exc.field == "uwb_delta.no_ref" else ErrorCode.MALFORMED
                self._error(out, code, h[0], expected, seq)
                return out
            return self._down_uwb(out, UwbRx(frame, stamp, dt_us))
        frame = rebuild(h[0] & 3, body)
        stamp = int.from_bytes(h[3:8], "little")
        if self.direction == DOWN:
            return self._down_uwb(out, UwbRx(frame, stamp, int.from_bytes(h[8:11], "little")))
        return self._deliver(out, UwbTx(frame, stamp, int.from_bytes(h[8:13], "little")))

    def _down_uwb(self, out: Events, msg: UwbRx) -> Events:
        """Delivers a frame the DUT rebuilt; a TDoA3 frame becomes its anchor's reference (§3.2)."""
        ref = parse_ref(msg.frame, msg.rx_ticks)
        if ref is not None:
            self._refs[ref.anchor_id % REF_SLOTS] = ref
        return self._deliver(out, msg)

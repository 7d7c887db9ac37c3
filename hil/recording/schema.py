# SPDX-License-Identifier: GPL-3.0-or-later
"""The recording contract's names and protobuf types (CONTRACT.md).

The bench's own messages (package ``bench``) are described by a ``FileDescriptorProto`` built
here in code and turned into classes with ``message_factory``: no protoc, no generated code.
The Foxglove well-known types come from ``foxglove_schemas_protobuf``.
"""

from __future__ import annotations

from functools import cache
from typing import Any

from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap_protobuf.schema import build_file_descriptor_set

CONTRACT_VERSION = "2"
"""Bumped whenever a topic, field or metadata key of CONTRACT.md changes meaning. Version 2 added
the ``run`` metadata record (whether the run completed)."""
READABLE_VERSIONS = ("1", "2")
"""Contract versions the reader opens. A version 1 file has no ``run`` record: it is judged as a
run whose completion is unknown (INCONCLUSIVE), never as a completed one."""

TRUTH_PREFIX = "/truth/"
EVENTS = "/events"
INJECTED = "/uwb/injected"
DUT_P2P = "/dut/p2p_tx"
LOG_PREFIX = "/dut/log/"
SETPOINT = "/dut/setpoint"
ESTIMATE = "/dut/estimate"
HEALTH = "/bench/health"
BUDGETS = "/budgets"

POSE = "foxglove.PoseInFrame"
LOG = "foxglove.Log"
UWB_FRAME = "bench.UwbFrame"
LOG_SAMPLE = "bench.LogSample"
SETPOINT_MSG = "bench.Setpoint"
HEALTH_MSG = "bench.BenchHealth"
BUDGET_MSG = "bench.BudgetResult"

REQUIRED_TOPICS: dict[str, str] = {
    EVENTS: LOG,
    INJECTED: UWB_FRAME,
    DUT_P2P: UWB_FRAME,
    SETPOINT: SETPOINT_MSG,
    HEALTH: HEALTH_MSG,
    BUDGETS: BUDGET_MSG,
}
"""Channels every recording has (registered at start, even if no message is ever written)."""

PREFIX_TOPICS: dict[str, str] = {TRUTH_PREFIX: POSE, LOG_PREFIX: LOG_SAMPLE}
"""Families of channels, one per agent / log block, with the schema each must use."""

OPTIONAL_TOPICS: dict[str, str] = {ESTIMATE: POSE}

ENCODING = "protobuf"
"""Schema encoding and message encoding of every channel."""

LOG_LEVELS = {name: value for name, value in Log.Level.items() if name != "UNKNOWN"}
"""foxglove.Log levels by name: DEBUG, INFO, WARNING, ERROR, FATAL."""

PROVENANCE_KEYS = ("scenario", "variant", "seed", "dut", "dut_uri", "dut_agent", "firmware", "bench_version")
"""Keys of the ``provenance`` metadata the caller must give; the recorder adds ``created`` (unless
given) and ``contract_version``, and the reader requires all of them."""

RUN = "run"
"""The metadata record saying how the run ended (CONTRACT.md, Metadata records)."""
RUN_KEYS = ("completed", "covered_s", "duration_s", "end")
RUN_COMPLETED = "completed"
"""``run.end`` of a run that covered its scenario duration and ended cleanly."""
FAILURE_LEVELS = ("ERROR", "FATAL")
"""``/events`` levels that say the run failed."""

VERDICTS = ("PASS", "FAIL", "INCONCLUSIVE")
CLOCK_DOMAINS = ("virtual", "dut", "host")
SETPOINT_MODES = {0: "none", 1: "position", 2: "velocity"}

_U32 = descriptor_pb2.FieldDescriptorProto.TYPE_UINT32
_U64 = descriptor_pb2.FieldDescriptorProto.TYPE_UINT64
_F64 = descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE
_STR = descriptor_pb2.FieldDescriptorProto.TYPE_STRING
_BYTES = descriptor_pb2.FieldDescriptorProto.TYPE_BYTES
_BOOL = descriptor_pb2.FieldDescriptorProto.TYPE_BOOL
_MSG = descriptor_pb2.FieldDescriptorProto.TYPE_MESSAGE

_BENCH_MESSAGES: dict[str, tuple[tuple[str, int], ...]] = {
    "UwbFrame": (
        ("t_ns", _U64),
        ("receiver", _STR),
        ("sender", _STR),
        ("rx_ticks", _U64),
        ("data", _BYTES),
        ("tx_ticks", _U64),
    ),
    "LogSample": (("t_ns", _U64), ("dut_time_ms", _U32), ("values", _MSG)),
    "Setpoint": (
        ("t_ns", _U64),
        ("seq", _U32),
        ("dut_time_us", _U64),
        ("mode", _U32),
        ("x", _F64),
        ("y", _F64),
        ("z", _F64),
        ("vx", _F64),
        ("vy", _F64),
        ("vz", _F64),
    ),
    "BenchHealth": (
        ("t_ns", _U64),
        ("windows", _U32),
        ("acks_late", _U32),
        ("acks_lost", _U32),
        ("send_jitter_us_max", _F64),
        ("fell_behind", _BOOL),
        ("note", _STR),
    ),
    "BudgetResult": (
        ("name", _STR),
        ("metric", _STR),
        ("value", _F64),
        ("limit", _F64),
        ("comparator", _STR),
        ("verdict", _STR),
        ("rationale", _STR),
        ("source", _STR),
        ("samples", _U64),
        ("clock_domain", _STR),
        ("t_ns", _U64),
    ),
}
"""Field names and types in field-number order (field n is number n)."""


def _bench_file() -> descriptor_pb2.FileDescriptorProto:
    proto = descriptor_pb2.FileDescriptorProto(name="bench/bench.proto", package="bench", syntax="proto3")
    for message_name, fields in _BENCH_MESSAGES.items():
        message = proto.message_type.add(name=message_name)
        for number, (field_name, field_type) in enumerate(fields, start=1):
            field = message.field.add(name=field_name, number=number, type=field_type)
            field.label = descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL
            if field_type == _MSG:  # the only message field is LogSample.values: map<string, double>
                entry = message.nested_type.add(name="ValuesEntry")
                entry.options.map_entry = True
                entry.field.add(
                    name="key", number=1, type=_STR, label=descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL
                )
                entry.field.add(
                    name="value",
                    number=2,
                    type=_F64,
                    label=descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL,
                )
                field.label = descriptor_pb2.FieldDescriptorProto.LABEL_REPEATED
                field.type_name = f".bench.{message_name}.ValuesEntry"
    return proto


_POOL = descriptor_pool.DescriptorPool()
_POOL.Add(_bench_file())


def _bench_class(name: str) -> Any:
    return message_factory.GetMessageClass(_POOL.FindMessageTypeByName(name))


UwbFrame: Any = _bench_class(UWB_FRAME)
LogSample: Any = _bench_class(LOG_SAMPLE)
Setpoint: Any = _bench_class(SETPOINT_MSG)
BenchHealth: Any = _bench_class(HEALTH_MSG)
BudgetResult: Any = _bench_class(BUDGET_MSG)

MESSAGE_CLASSES: dict[str, Any] = {
    POSE: PoseInFrame,
    LOG: Log,
    UWB_FRAME: UwbFrame,
    LOG_SAMPLE: LogSample,
    SETPOINT_MSG: Setpoint,
    HEALTH_MSG: BenchHealth,
    BUDGET_MSG: BudgetResult,
}


@cache
def schema_data(name: str) -> bytes:
    """The serialized FileDescriptorSet (with dependencies) stored as the MCAP schema ``name``."""
    return bytes(build_file_descriptor_set(MESSAGE_CLASSES[name]).SerializeToString())


def expected_schema(topic: str) -> str | None:
    """The schema name the contract gives ``topic``, or None for a topic outside the contract."""
    fixed = REQUIRED_TOPICS.get(topic) or OPTIONAL_TOPICS.get(topic)
    if fixed is not None:
        return fixed
    for prefix, name in PREFIX_TOPICS.items():
        if topic.startswith(prefix) and len(topic) > len(prefix):
            return name
    return None

"""The AEB gate: which brake requests to hold back at a standstill, and the events it feeds."""

from zsd_replay.gate.events import (
    Event,
    EventConfig,
    EventKind,
    Evidence,
    find_events,
)
from zsd_replay.gate.rule import (
    AebGate,
    BrakeRequestEvent,
    GateAction,
    GateConfig,
    GateDecision,
    GateReason,
    RequestKind,
    brake_request_from_xbr,
    brake_requests_from_aebs,
    is_standing,
    speed_sample,
)
from zsd_replay.gate.run import GateRun, run_gate
from zsd_replay.recording.records import SpeedSample

__all__ = [
    "AebGate",
    "BrakeRequestEvent",
    "Event",
    "EventConfig",
    "EventKind",
    "Evidence",
    "GateAction",
    "GateConfig",
    "GateDecision",
    "GateReason",
    "GateRun",
    "RequestKind",
    "SpeedSample",
    "brake_request_from_xbr",
    "brake_requests_from_aebs",
    "find_events",
    "is_standing",
    "run_gate",
    "speed_sample",
]

"""The zero-speed detector, pure: arrays in, results out; no MCAP, CAN or rerun here."""

from zsd_replay.detector.decision import explain
from zsd_replay.detector.detector import ZeroSpeedDetector
from zsd_replay.detector.result import (
    RESULT_FIELDS,
    DetectorResult,
    Latency,
    MotionState,
    Overlay,
    ResultField,
    Roi,
    Thresholds,
    UnknownReason,
    VehicleSignals,
)

__all__ = [
    "RESULT_FIELDS",
    "DetectorResult",
    "Latency",
    "MotionState",
    "Overlay",
    "ResultField",
    "Roi",
    "Thresholds",
    "UnknownReason",
    "VehicleSignals",
    "ZeroSpeedDetector",
    "explain",
]

"""The zero-speed detector, pure: arrays in, results out; no MCAP, CAN or rerun here."""

from zsd_replay.detector.detector import ZeroSpeedDetector
from zsd_replay.detector.result import (
    DetectorResult,
    Latency,
    MotionState,
    Overlay,
    Roi,
    UnknownReason,
    VehicleSignals,
)

__all__ = [
    "DetectorResult",
    "Latency",
    "MotionState",
    "Overlay",
    "Roi",
    "UnknownReason",
    "VehicleSignals",
    "ZeroSpeedDetector",
]

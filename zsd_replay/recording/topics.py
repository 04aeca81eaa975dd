"""Every topic name of a zsd-replay recording and the schema each one carries."""

from __future__ import annotations

from types import MappingProxyType

__all__ = [
    "AEB_STATE",
    "BRAKE_REQUEST",
    "CAMERA_ANNOTATIONS",
    "CAMERA_IMAGE",
    "CAN_RAW",
    "DETECTOR_LIVE_RESULT",
    "DETECTOR_RESULT",
    "GATE_DECISION",
    "GROUND_TRUTH_LABEL",
    "RECORDER_STATUS",
    "SCHEMA_BY_TOPIC",
    "VEHICLE_SPEED",
]

CAMERA_IMAGE = "/camera/image"
"""JPEG frames, ``foxglove.CompressedImage``."""
CAMERA_ANNOTATIONS = "/camera/annotations"
"""Keypoints, trajectories and the ROI for overlay, ``foxglove.ImageAnnotations``."""
CAN_RAW = "/can/raw"
"""Every raw CAN frame, ``zsd.CanFrame``."""
VEHICLE_SPEED = "/vehicle/speed"
"""Decoded vehicle speed with its source, ``zsd.VehicleSpeed``."""
AEB_STATE = "/vehicle/aeb"
"""Decoded AEBS1 system state, ``zsd.AebState``."""
BRAKE_REQUEST = "/vehicle/brake_request"
"""Decoded XBR brake requests, ``zsd.BrakeRequest``."""
DETECTOR_RESULT = "/detector/result"
"""Detector results produced by a replay, ``zsd.DetectorResult``."""
DETECTOR_LIVE_RESULT = "/detector/live_result"
"""Detector results produced live by ``record --detect``, ``zsd.DetectorResult``."""
GATE_DECISION = "/gate/decision"
"""The AEB gate's pass/suppress answers, ``zsd.GateDecision``."""
GROUND_TRUTH_LABEL = "/ground_truth/label"
"""The true state per frame (synthetic or labelled recordings), ``zsd.GroundTruthLabel``."""
RECORDER_STATUS = "/recorder/status"
"""Recorder events (start, stop, lost devices, disk guard), ``zsd.RecorderStatus``."""

SCHEMA_BY_TOPIC = MappingProxyType(
    {
        CAMERA_IMAGE: "foxglove.CompressedImage",
        CAMERA_ANNOTATIONS: "foxglove.ImageAnnotations",
        CAN_RAW: "zsd.CanFrame",
        VEHICLE_SPEED: "zsd.VehicleSpeed",
        AEB_STATE: "zsd.AebState",
        BRAKE_REQUEST: "zsd.BrakeRequest",
        DETECTOR_RESULT: "zsd.DetectorResult",
        DETECTOR_LIVE_RESULT: "zsd.DetectorResult",
        GATE_DECISION: "zsd.GateDecision",
        GROUND_TRUTH_LABEL: "zsd.GroundTruthLabel",
        RECORDER_STATUS: "zsd.RecorderStatus",
    }
)
"""Topic to the full protobuf schema name written on it."""

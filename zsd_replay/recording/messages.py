"""The protobuf message classes of a recording and their MCAP schemas, by full name."""

from __future__ import annotations

from types import MappingProxyType
from typing import Any

from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
from google.protobuf.descriptor_pb2 import FileDescriptorSet
from google.protobuf.message import Message as ProtoMessage

from zsd_replay.recording._generated.zsd.can_frame_pb2 import CanFrame
from zsd_replay.recording._generated.zsd.common_pb2 import MotionState, SpeedSource
from zsd_replay.recording._generated.zsd.detector_result_pb2 import (
    DetectorResult,
    Latency,
    Roi,
    Thresholds,
    UnknownReason,
)
from zsd_replay.recording._generated.zsd.gate_decision_pb2 import GateDecision
from zsd_replay.recording._generated.zsd.ground_truth_pb2 import GroundTruthLabel
from zsd_replay.recording._generated.zsd.recorder_status_pb2 import (
    RecorderCounters,
    RecorderStatus,
)
from zsd_replay.recording._generated.zsd.vehicle_pb2 import AebState, BrakeRequest, VehicleSpeed

__all__ = [
    "MESSAGE_CLASSES",
    "AebState",
    "BrakeRequest",
    "CanFrame",
    "CompressedImage",
    "DetectorResult",
    "GateDecision",
    "GroundTruthLabel",
    "ImageAnnotations",
    "Latency",
    "MotionState",
    "ProtoMessage",
    "RecorderCounters",
    "RecorderStatus",
    "Roi",
    "SpeedSource",
    "Thresholds",
    "UnknownReason",
    "VehicleSpeed",
    "file_descriptor_set",
]

MESSAGE_CLASSES: MappingProxyType[str, type[ProtoMessage]] = MappingProxyType(
    {
        cls.DESCRIPTOR.full_name: cls
        for cls in (
            CompressedImage,
            ImageAnnotations,
            CanFrame,
            VehicleSpeed,
            AebState,
            BrakeRequest,
            DetectorResult,
            GateDecision,
            GroundTruthLabel,
            RecorderStatus,
        )
    }
)
"""Full protobuf name (the MCAP schema name) to the class a reader decodes it into."""


_FDS_CACHE: dict[str, bytes] = {}


def file_descriptor_set(cls: type[ProtoMessage]) -> bytes:
    """Return the serialized ``FileDescriptorSet`` of ``cls`` and its imports (MCAP schema)."""
    name = cls.DESCRIPTOR.full_name
    cached = _FDS_CACHE.get(name)
    if cached is not None:
        return cached
    fds = FileDescriptorSet()
    seen: set[str] = set()

    def add(file: Any) -> None:
        for dep in file.dependencies:
            if dep.name not in seen:
                seen.add(dep.name)
                add(dep)
        file.CopyToProto(fds.file.add())

    seen.add(cls.DESCRIPTOR.file.name)
    add(cls.DESCRIPTOR.file)
    data = fds.SerializeToString(deterministic=True)
    _FDS_CACHE[name] = data
    return data

"""The recorder: camera and CAN bus, on one clock, into MCAP segments on the truck."""

from zsd_replay.recorder.camera import Camera, CameraFrame, CameraOpener, CvCamera, encode_jpeg
from zsd_replay.recorder.clock import RecorderClock
from zsd_replay.recorder.recorder import (
    CanBus,
    FrameDetector,
    Recorder,
    RecorderConfig,
    RecorderStats,
    RecordResult,
)
from zsd_replay.recorder.run import RecordOptions, run_recorder
from zsd_replay.recorder.segments import (
    DiskGuard,
    RecoveredSegment,
    SegmentFile,
    closed_segments,
    is_event_segment,
    recover_open_segments,
    segment_name,
)
from zsd_replay.recorder.snapshot import Envelope, MessageRing, Trigger

__all__ = [
    "Camera",
    "CameraFrame",
    "CameraOpener",
    "CanBus",
    "CvCamera",
    "DiskGuard",
    "Envelope",
    "FrameDetector",
    "MessageRing",
    "RecordOptions",
    "RecordResult",
    "Recorder",
    "RecorderClock",
    "RecorderConfig",
    "RecorderStats",
    "RecoveredSegment",
    "SegmentFile",
    "Trigger",
    "closed_segments",
    "encode_jpeg",
    "is_event_segment",
    "recover_open_segments",
    "run_recorder",
    "segment_name",
]

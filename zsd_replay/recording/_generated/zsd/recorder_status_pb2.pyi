from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class RecorderCounters(_message.Message):
    __slots__ = ("frames", "frames_dropped", "can_frames", "can_errors", "detector_results", "detector_skipped", "segments", "bytes_written", "files_deleted")
    FRAMES_FIELD_NUMBER: _ClassVar[int]
    FRAMES_DROPPED_FIELD_NUMBER: _ClassVar[int]
    CAN_FRAMES_FIELD_NUMBER: _ClassVar[int]
    CAN_ERRORS_FIELD_NUMBER: _ClassVar[int]
    DETECTOR_RESULTS_FIELD_NUMBER: _ClassVar[int]
    DETECTOR_SKIPPED_FIELD_NUMBER: _ClassVar[int]
    SEGMENTS_FIELD_NUMBER: _ClassVar[int]
    BYTES_WRITTEN_FIELD_NUMBER: _ClassVar[int]
    FILES_DELETED_FIELD_NUMBER: _ClassVar[int]
    frames: int
    frames_dropped: int
    can_frames: int
    can_errors: int
    detector_results: int
    detector_skipped: int
    segments: int
    bytes_written: int
    files_deleted: int
    def __init__(self, frames: _Optional[int] = ..., frames_dropped: _Optional[int] = ..., can_frames: _Optional[int] = ..., can_errors: _Optional[int] = ..., detector_results: _Optional[int] = ..., detector_skipped: _Optional[int] = ..., segments: _Optional[int] = ..., bytes_written: _Optional[int] = ..., files_deleted: _Optional[int] = ...) -> None: ...

class RecorderStatus(_message.Message):
    __slots__ = ("timestamp", "kind", "message", "counters")
    class Kind(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        KIND_UNSPECIFIED: _ClassVar[RecorderStatus.Kind]
        KIND_STARTED: _ClassVar[RecorderStatus.Kind]
        KIND_STOPPED: _ClassVar[RecorderStatus.Kind]
        KIND_CAMERA_LOST: _ClassVar[RecorderStatus.Kind]
        KIND_CAMERA_REOPENED: _ClassVar[RecorderStatus.Kind]
        KIND_CAN_SILENT: _ClassVar[RecorderStatus.Kind]
        KIND_CAN_ERROR: _ClassVar[RecorderStatus.Kind]
        KIND_CAN_RECOVERED: _ClassVar[RecorderStatus.Kind]
        KIND_DISK_GUARD_DELETED: _ClassVar[RecorderStatus.Kind]
        KIND_DETECTOR_SKIPPED: _ClassVar[RecorderStatus.Kind]
        KIND_SEGMENT_STARTED: _ClassVar[RecorderStatus.Kind]
        KIND_FRAME_DROPPED: _ClassVar[RecorderStatus.Kind]
        KIND_SNAPSHOT: _ClassVar[RecorderStatus.Kind]
    KIND_UNSPECIFIED: RecorderStatus.Kind
    KIND_STARTED: RecorderStatus.Kind
    KIND_STOPPED: RecorderStatus.Kind
    KIND_CAMERA_LOST: RecorderStatus.Kind
    KIND_CAMERA_REOPENED: RecorderStatus.Kind
    KIND_CAN_SILENT: RecorderStatus.Kind
    KIND_CAN_ERROR: RecorderStatus.Kind
    KIND_CAN_RECOVERED: RecorderStatus.Kind
    KIND_DISK_GUARD_DELETED: RecorderStatus.Kind
    KIND_DETECTOR_SKIPPED: RecorderStatus.Kind
    KIND_SEGMENT_STARTED: RecorderStatus.Kind
    KIND_FRAME_DROPPED: RecorderStatus.Kind
    KIND_SNAPSHOT: RecorderStatus.Kind
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    COUNTERS_FIELD_NUMBER: _ClassVar[int]
    timestamp: int
    kind: RecorderStatus.Kind
    message: str
    counters: RecorderCounters
    def __init__(self, timestamp: _Optional[int] = ..., kind: _Optional[_Union[RecorderStatus.Kind, str]] = ..., message: _Optional[str] = ..., counters: _Optional[_Union[RecorderCounters, _Mapping]] = ...) -> None: ...

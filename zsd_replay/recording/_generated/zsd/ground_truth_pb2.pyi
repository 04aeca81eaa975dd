from zsd_replay.recording._generated.zsd import common_pb2 as _common_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class GroundTruthLabel(_message.Message):
    __slots__ = ("timestamp", "state", "speed_kmh", "scenario", "confounders", "frame", "faults", "expected_state", "expected_reason")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    SPEED_KMH_FIELD_NUMBER: _ClassVar[int]
    SCENARIO_FIELD_NUMBER: _ClassVar[int]
    CONFOUNDERS_FIELD_NUMBER: _ClassVar[int]
    FRAME_FIELD_NUMBER: _ClassVar[int]
    FAULTS_FIELD_NUMBER: _ClassVar[int]
    EXPECTED_STATE_FIELD_NUMBER: _ClassVar[int]
    EXPECTED_REASON_FIELD_NUMBER: _ClassVar[int]
    timestamp: int
    state: _common_pb2.MotionState
    speed_kmh: float
    scenario: str
    confounders: _containers.RepeatedScalarFieldContainer[str]
    frame: int
    faults: _containers.RepeatedScalarFieldContainer[str]
    expected_state: _common_pb2.MotionState
    expected_reason: str
    def __init__(self, timestamp: _Optional[int] = ..., state: _Optional[_Union[_common_pb2.MotionState, str]] = ..., speed_kmh: _Optional[float] = ..., scenario: _Optional[str] = ..., confounders: _Optional[_Iterable[str]] = ..., frame: _Optional[int] = ..., faults: _Optional[_Iterable[str]] = ..., expected_state: _Optional[_Union[_common_pb2.MotionState, str]] = ..., expected_reason: _Optional[str] = ...) -> None: ...

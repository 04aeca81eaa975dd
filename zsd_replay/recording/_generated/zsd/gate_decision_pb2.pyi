from zsd_replay.recording._generated.zsd import common_pb2 as _common_pb2
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class GateDecision(_message.Message):
    __slots__ = ("timestamp", "request_log_time", "action", "reason", "detector_state", "detector_log_time", "can_speed_kmh", "can_speed_valid", "accel_demand_mps2")
    class Action(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        ACTION_UNSPECIFIED: _ClassVar[GateDecision.Action]
        ACTION_PASS: _ClassVar[GateDecision.Action]
        ACTION_SUPPRESS: _ClassVar[GateDecision.Action]
    ACTION_UNSPECIFIED: GateDecision.Action
    ACTION_PASS: GateDecision.Action
    ACTION_SUPPRESS: GateDecision.Action
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    REQUEST_LOG_TIME_FIELD_NUMBER: _ClassVar[int]
    ACTION_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    DETECTOR_STATE_FIELD_NUMBER: _ClassVar[int]
    DETECTOR_LOG_TIME_FIELD_NUMBER: _ClassVar[int]
    CAN_SPEED_KMH_FIELD_NUMBER: _ClassVar[int]
    CAN_SPEED_VALID_FIELD_NUMBER: _ClassVar[int]
    ACCEL_DEMAND_MPS2_FIELD_NUMBER: _ClassVar[int]
    timestamp: int
    request_log_time: int
    action: GateDecision.Action
    reason: str
    detector_state: _common_pb2.MotionState
    detector_log_time: int
    can_speed_kmh: float
    can_speed_valid: bool
    accel_demand_mps2: float
    def __init__(self, timestamp: _Optional[int] = ..., request_log_time: _Optional[int] = ..., action: _Optional[_Union[GateDecision.Action, str]] = ..., reason: _Optional[str] = ..., detector_state: _Optional[_Union[_common_pb2.MotionState, str]] = ..., detector_log_time: _Optional[int] = ..., can_speed_kmh: _Optional[float] = ..., can_speed_valid: _Optional[bool] = ..., accel_demand_mps2: _Optional[float] = ...) -> None: ...

from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class CanFrame(_message.Message):
    __slots__ = ("timestamp", "arbitration_id", "is_extended", "is_remote", "is_error", "is_fd", "bitrate_switch", "error_state_indicator", "dlc", "data", "channel", "direction")
    class Direction(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        DIRECTION_UNSPECIFIED: _ClassVar[CanFrame.Direction]
        DIRECTION_RX: _ClassVar[CanFrame.Direction]
        DIRECTION_TX: _ClassVar[CanFrame.Direction]
    DIRECTION_UNSPECIFIED: CanFrame.Direction
    DIRECTION_RX: CanFrame.Direction
    DIRECTION_TX: CanFrame.Direction
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    ARBITRATION_ID_FIELD_NUMBER: _ClassVar[int]
    IS_EXTENDED_FIELD_NUMBER: _ClassVar[int]
    IS_REMOTE_FIELD_NUMBER: _ClassVar[int]
    IS_ERROR_FIELD_NUMBER: _ClassVar[int]
    IS_FD_FIELD_NUMBER: _ClassVar[int]
    BITRATE_SWITCH_FIELD_NUMBER: _ClassVar[int]
    ERROR_STATE_INDICATOR_FIELD_NUMBER: _ClassVar[int]
    DLC_FIELD_NUMBER: _ClassVar[int]
    DATA_FIELD_NUMBER: _ClassVar[int]
    CHANNEL_FIELD_NUMBER: _ClassVar[int]
    DIRECTION_FIELD_NUMBER: _ClassVar[int]
    timestamp: int
    arbitration_id: int
    is_extended: bool
    is_remote: bool
    is_error: bool
    is_fd: bool
    bitrate_switch: bool
    error_state_indicator: bool
    dlc: int
    data: bytes
    channel: str
    direction: CanFrame.Direction
    def __init__(self, timestamp: _Optional[int] = ..., arbitration_id: _Optional[int] = ..., is_extended: _Optional[bool] = ..., is_remote: _Optional[bool] = ..., is_error: _Optional[bool] = ..., is_fd: _Optional[bool] = ..., bitrate_switch: _Optional[bool] = ..., error_state_indicator: _Optional[bool] = ..., dlc: _Optional[int] = ..., data: _Optional[bytes] = ..., channel: _Optional[str] = ..., direction: _Optional[_Union[CanFrame.Direction, str]] = ...) -> None: ...

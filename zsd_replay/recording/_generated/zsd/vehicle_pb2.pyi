from zsd_replay.recording._generated.zsd import common_pb2 as _common_pb2
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class VehicleSpeed(_message.Message):
    __slots__ = ("timestamp", "speed_kmh", "source", "valid", "raw", "arbitration_id")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    SPEED_KMH_FIELD_NUMBER: _ClassVar[int]
    SOURCE_FIELD_NUMBER: _ClassVar[int]
    VALID_FIELD_NUMBER: _ClassVar[int]
    RAW_FIELD_NUMBER: _ClassVar[int]
    ARBITRATION_ID_FIELD_NUMBER: _ClassVar[int]
    timestamp: int
    speed_kmh: float
    source: _common_pb2.SpeedSource
    valid: bool
    raw: int
    arbitration_id: int
    def __init__(self, timestamp: _Optional[int] = ..., speed_kmh: _Optional[float] = ..., source: _Optional[_Union[_common_pb2.SpeedSource, str]] = ..., valid: _Optional[bool] = ..., raw: _Optional[int] = ..., arbitration_id: _Optional[int] = ...) -> None: ...

class AebState(_message.Message):
    __slots__ = ("timestamp", "system_state", "warning_level", "brake_demand", "source_address")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    SYSTEM_STATE_FIELD_NUMBER: _ClassVar[int]
    WARNING_LEVEL_FIELD_NUMBER: _ClassVar[int]
    BRAKE_DEMAND_FIELD_NUMBER: _ClassVar[int]
    SOURCE_ADDRESS_FIELD_NUMBER: _ClassVar[int]
    timestamp: int
    system_state: int
    warning_level: int
    brake_demand: bool
    source_address: int
    def __init__(self, timestamp: _Optional[int] = ..., system_state: _Optional[int] = ..., warning_level: _Optional[int] = ..., brake_demand: _Optional[bool] = ..., source_address: _Optional[int] = ...) -> None: ...

class BrakeRequest(_message.Message):
    __slots__ = ("timestamp", "accel_demand_mps2", "ebi_mode", "priority", "control_mode", "urgency", "counter", "checksum", "source_address", "raw_accel")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    ACCEL_DEMAND_MPS2_FIELD_NUMBER: _ClassVar[int]
    EBI_MODE_FIELD_NUMBER: _ClassVar[int]
    PRIORITY_FIELD_NUMBER: _ClassVar[int]
    CONTROL_MODE_FIELD_NUMBER: _ClassVar[int]
    URGENCY_FIELD_NUMBER: _ClassVar[int]
    COUNTER_FIELD_NUMBER: _ClassVar[int]
    CHECKSUM_FIELD_NUMBER: _ClassVar[int]
    SOURCE_ADDRESS_FIELD_NUMBER: _ClassVar[int]
    RAW_ACCEL_FIELD_NUMBER: _ClassVar[int]
    timestamp: int
    accel_demand_mps2: float
    ebi_mode: int
    priority: int
    control_mode: int
    urgency: int
    counter: int
    checksum: int
    source_address: int
    raw_accel: int
    def __init__(self, timestamp: _Optional[int] = ..., accel_demand_mps2: _Optional[float] = ..., ebi_mode: _Optional[int] = ..., priority: _Optional[int] = ..., control_mode: _Optional[int] = ..., urgency: _Optional[int] = ..., counter: _Optional[int] = ..., checksum: _Optional[int] = ..., source_address: _Optional[int] = ..., raw_accel: _Optional[int] = ...) -> None: ...

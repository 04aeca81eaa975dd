from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from typing import ClassVar as _ClassVar

DESCRIPTOR: _descriptor.FileDescriptor

class MotionState(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    MOTION_STATE_UNSPECIFIED: _ClassVar[MotionState]
    MOTION_STATE_STATIC: _ClassVar[MotionState]
    MOTION_STATE_VIBRATION: _ClassVar[MotionState]
    MOTION_STATE_MOVING: _ClassVar[MotionState]
    MOTION_STATE_UNKNOWN: _ClassVar[MotionState]

class SpeedSource(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    SPEED_SOURCE_UNSPECIFIED: _ClassVar[SpeedSource]
    SPEED_SOURCE_CCVS1: _ClassVar[SpeedSource]
    SPEED_SOURCE_OBD2: _ClassVar[SpeedSource]
    SPEED_SOURCE_DBC: _ClassVar[SpeedSource]
    SPEED_SOURCE_SYNTH: _ClassVar[SpeedSource]
    SPEED_SOURCE_IMPORT: _ClassVar[SpeedSource]
MOTION_STATE_UNSPECIFIED: MotionState
MOTION_STATE_STATIC: MotionState
MOTION_STATE_VIBRATION: MotionState
MOTION_STATE_MOVING: MotionState
MOTION_STATE_UNKNOWN: MotionState
SPEED_SOURCE_UNSPECIFIED: SpeedSource
SPEED_SOURCE_CCVS1: SpeedSource
SPEED_SOURCE_OBD2: SpeedSource
SPEED_SOURCE_DBC: SpeedSource
SPEED_SOURCE_SYNTH: SpeedSource
SPEED_SOURCE_IMPORT: SpeedSource

"""Map CAN frames and the vehicle records decoded from them onto a recording's messages."""

from __future__ import annotations

from dataclasses import dataclass

import can

from zsd_replay.recording import messages as pb
from zsd_replay.recording import topics
from zsd_replay.vehicle.decode import DbcSignals, VehicleRecord
from zsd_replay.vehicle.j1939 import (
    XBR_OFFSET,
    XBR_SCALE,
    AebsState,
    WheelSpeed,
    XbrRequest,
    parse_id,
)
from zsd_replay.vehicle.obd2 import ObdSpeed

__all__ = ["TopicMessage", "can_frame_to_proto", "device_time_ns", "vehicle_record_to_protos"]

_URGENCY_SCALE = 0.4  # percent per bit


@dataclass(frozen=True, slots=True)
class TopicMessage:
    """A protobuf message and the topic it goes on."""

    topic: str
    message: pb.ProtoMessage


def device_time_ns(msg: can.Message, fallback: int) -> int:
    """The frame's hardware time in ns (python-can's ``timestamp``), else ``fallback``."""
    stamp = float(msg.timestamp or 0.0)
    return round(stamp * 1e9) if stamp > 0 else fallback


def can_frame_to_proto(msg: can.Message, *, timestamp: int, channel: str = "") -> pb.CanFrame:
    """Build the ``zsd.CanFrame`` of a python-can message stamped ``timestamp`` ns."""
    direction = pb.CanFrame.DIRECTION_RX if msg.is_rx else pb.CanFrame.DIRECTION_TX
    return pb.CanFrame(
        timestamp=timestamp,
        arbitration_id=msg.arbitration_id,
        is_extended=msg.is_extended_id,
        is_remote=msg.is_remote_frame,
        is_error=msg.is_error_frame,
        is_fd=msg.is_fd,
        bitrate_switch=msg.bitrate_switch,
        error_state_indicator=msg.error_state_indicator,
        dlc=msg.dlc,
        data=bytes(msg.data),
        channel=str(msg.channel) if msg.channel is not None else channel,
        direction=direction,
    )


def vehicle_record_to_protos(
    record: VehicleRecord, *, timestamp: int, arbitration_id: int, data: bytes = b""
) -> tuple[TopicMessage, ...]:
    """The messages a decoded record is recorded as (none for a record without one).

    CCVS1 and OBD-II speeds go on ``/vehicle/speed`` with their source, AEBS1 on
    ``/vehicle/aeb``, XBR on ``/vehicle/brake_request``; of a DBC message, each signal that
    is the vehicle's speed (``decode.vehicle_speed_kmh``: a speed's unit and a vehicle
    speed's name) becomes a ``/vehicle/speed`` with source DBC, invalid where the frame
    says "not available" (the raw frame on ``/can/raw`` keeps the rest for decoding later).
    """
    if isinstance(record, WheelSpeed):
        speed = pb.VehicleSpeed(
            timestamp=timestamp,
            speed_kmh=record.speed_kmh if record.speed_kmh is not None else 0.0,
            source=pb.SpeedSource.SPEED_SOURCE_CCVS1,
            valid=record.valid,
            raw=record.raw,
            arbitration_id=arbitration_id,
        )
        return (TopicMessage(topics.VEHICLE_SPEED, speed),)
    if isinstance(record, ObdSpeed):
        speed = pb.VehicleSpeed(
            timestamp=timestamp,
            speed_kmh=record.speed_kmh,
            source=pb.SpeedSource.SPEED_SOURCE_OBD2,
            valid=True,
            raw=round(record.speed_kmh),
            arbitration_id=arbitration_id,
        )
        return (TopicMessage(topics.VEHICLE_SPEED, speed),)
    if isinstance(record, AebsState):
        state = pb.AebState(
            timestamp=timestamp,
            system_state=record.system_state,
            warning_level=record.warning_level,
            brake_demand=record.brake_demand,
            source_address=parse_id(arbitration_id).source_address,
        )
        return (TopicMessage(topics.AEB_STATE, state),)
    if isinstance(record, XbrRequest):
        accel = record.accel_mps2
        if len(data) >= 8:
            raw_accel, checksum = int.from_bytes(data[0:2], "little"), data[7] >> 4
        else:
            raw_accel = round((accel - XBR_OFFSET) * XBR_SCALE) if accel is not None else 0xFFFF
            checksum = 0
        urgency = round(record.urgency / _URGENCY_SCALE) if record.urgency is not None else 0xFF
        request = pb.BrakeRequest(
            timestamp=timestamp,
            accel_demand_mps2=accel if accel is not None else 0.0,
            ebi_mode=record.ebi_mode,
            priority=record.priority,
            control_mode=record.control_mode,
            urgency=urgency,
            counter=record.counter,
            checksum=checksum,
            source_address=parse_id(arbitration_id).source_address,
            raw_accel=raw_accel,
        )
        return (TopicMessage(topics.BRAKE_REQUEST, request),)
    if isinstance(record, DbcSignals):
        return tuple(
            TopicMessage(
                topics.VEHICLE_SPEED,
                pb.VehicleSpeed(
                    timestamp=timestamp,
                    speed_kmh=value if value is not None else 0.0,
                    source=pb.SpeedSource.SPEED_SOURCE_DBC,
                    valid=value is not None,
                    arbitration_id=arbitration_id,
                ),
            )
            for _, value in record.speeds
        )
    return ()

"""The CAN side: J1939 and OBD-II decoding, OBD-II polling, buses, logs and a simulated ECU."""

from zsd_replay.vehicle.decode import CanDecoder, DbcSignals, VehicleRecord, load_dbc
from zsd_replay.vehicle.ecu_sim import EcuSimStats, SimulatedTruckEcu
from zsd_replay.vehicle.j1939 import (
    AebsState,
    AebsSystemState,
    J1939Id,
    WheelSpeed,
    XbrRequest,
    build_id,
    parse_id,
)
from zsd_replay.vehicle.obd2 import Obd2Poller, ObdSpeed
from zsd_replay.vehicle.sources import LOG_FORMATS, CanFrameSource, open_bus, read_log

__all__ = [
    "LOG_FORMATS",
    "AebsState",
    "AebsSystemState",
    "CanDecoder",
    "CanFrameSource",
    "DbcSignals",
    "EcuSimStats",
    "J1939Id",
    "Obd2Poller",
    "ObdSpeed",
    "SimulatedTruckEcu",
    "VehicleRecord",
    "WheelSpeed",
    "XbrRequest",
    "build_id",
    "load_dbc",
    "open_bus",
    "parse_id",
    "read_log",
]

"""The CAN side: J1939 and OBD-II decoding, OBD-II polling, buses, logs and a simulated ECU.

The names below load their module on first use: ``zsd_replay.vehicle.j1939`` (pure) must
not pull in python-can and cantools (a second of imports) for a replay that reads decoded
records only.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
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
    from zsd_replay.vehicle.sources import (
        LOG_FORMATS,
        CanFrameSource,
        check_interface,
        open_bus,
        read_log,
    )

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
    "check_interface",
    "load_dbc",
    "open_bus",
    "parse_id",
    "read_log",
]

_MODULE_OF = {
    "CanDecoder": "decode",
    "DbcSignals": "decode",
    "VehicleRecord": "decode",
    "load_dbc": "decode",
    "EcuSimStats": "ecu_sim",
    "SimulatedTruckEcu": "ecu_sim",
    "AebsState": "j1939",
    "AebsSystemState": "j1939",
    "J1939Id": "j1939",
    "WheelSpeed": "j1939",
    "XbrRequest": "j1939",
    "build_id": "j1939",
    "parse_id": "j1939",
    "Obd2Poller": "obd2",
    "ObdSpeed": "obd2",
    "LOG_FORMATS": "sources",
    "CanFrameSource": "sources",
    "check_interface": "sources",
    "open_bus": "sources",
    "read_log": "sources",
}


def __getattr__(name: str) -> Any:
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{module}"), name)

"""One decoder from a raw CAN frame to the vehicle records it carries (J1939, OBD-II, DBC)."""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from typing import Any, TypeAlias

import can
import cantools
import cantools.database
from cantools.database.errors import DecodeError
from cantools.errors import Error as CantoolsError

from zsd_replay.errors import CanError
from zsd_replay.vehicle.frame_check import frame_problem
from zsd_replay.vehicle.j1939 import (
    AEBS1_PGN,
    CCVS1_PGN,
    PGN_LENGTHS,
    XBR_PGN,
    AebsState,
    WheelSpeed,
    XbrRequest,
    decode_aebs1,
    decode_ccvs1,
    decode_xbr,
    parse_id,
)
from zsd_replay.vehicle.obd2 import (
    ObdSpeed,
    parse_speed_response,
    speed_response_length_problem,
)

__all__ = ["CanDecoder", "DbcSignals", "VehicleRecord", "load_dbc"]


@dataclass(frozen=True, slots=True)
class DbcSignals:
    """The signals of one frame as a DBC defines them, in start-bit order.

    ``speeds``: those of them that are the vehicle's speed (:func:`vehicle_speed_kmh`), in
    km/h, None where the frame says "not available" (a value outside the signal's range).
    """

    message_name: str
    signals: tuple[tuple[str, float | str], ...]  # a choice (enum) value is its name
    speeds: tuple[tuple[str, float | None], ...] = ()


# A DBC signal is the vehicle's speed only when its unit is a speed's and its name says
# the vehicle's (J1939's WheelBasedVehicleSpeed, a car's VehicleSpeed or VehSpd): a fan's,
# an engine's or a shaft's speed is no speed of the truck, nor is a cruise control's set
# speed or a limit, and any of them read as a valid 0 km/h would let the gate hold a brake.
_SPEED_UNITS = {
    "km/h": 1.0,
    "kph": 1.0,
    "kmh": 1.0,
    "kmph": 1.0,
    "km/hr": 1.0,
    "m/s": 3.6,
    "mph": 1.609344,
}
_SPEED_NAMES = re.compile(r"veh(icle)?(speed|spd)|wheelbased\w*speed|groundspeed")
# Another vehicle's speed (the one ahead, a tracked object) and any set-point, request,
# command, threshold or limit: none is how fast this truck goes.
_NOT_SPEED = re.compile(
    r"set|limit|target|desired|cruise|max|minimum|minspeed|speedmin|relative|diff|req|cmd"
    r"|command|thresh|forward|lead|preced|ahead|obj|other|front|rear|next"
)


def vehicle_speed_kmh(signal: Any) -> float | None:
    """The factor from a cantools signal's unit to km/h if it is the vehicle's speed, else None."""
    factor = _SPEED_UNITS.get(str(signal.unit or "").strip().lower())
    name = re.sub(r"[^a-z0-9]", "", str(signal.name).lower())
    if factor is None or not _SPEED_NAMES.search(name) or _NOT_SPEED.search(name):
        return None
    return factor


VehicleRecord: TypeAlias = WheelSpeed | AebsState | XbrRequest | ObdSpeed | DbcSignals


def load_dbc(path: str | os.PathLike[str]) -> cantools.database.Database:
    """Load a CAN database (DBC, KCD, SYM, ARXML) for :class:`CanDecoder`."""
    try:
        db = cantools.database.load_file(os.fspath(path), strict=True)
    except (OSError, UnicodeDecodeError, ValueError, CantoolsError) as err:
        first_line = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise CanError(f"cannot load CAN database {os.fspath(path)!r}: {first_line}") from err
    if not isinstance(db, cantools.database.Database):
        raise CanError(f"{os.fspath(path)!r} is not a CAN database (DBC, KCD, SYM or ARXML)")
    return db


def _signal_value(value: Any) -> float | str:
    if isinstance(value, int | float):
        return float(value)
    return str(value)  # cantools' NamedSignalValue for a choice


class CanDecoder:
    """Decodes frames into WheelSpeed, AebsState, XbrRequest, ObdSpeed and DbcSignals records.

    The built-in J1939/OBD-II layouts and the DBC are both applied, so a fleet DBC that
    defines CCVS1 or XBR gives both readings side by side. A DBC message is looked up by
    its exact frame id, then (for 29-bit frames) by PGN alone, since the sender's source
    address on a given truck often differs from the one the DBC was written with.
    """

    def __init__(self, dbc: cantools.database.Database | None = None) -> None:
        self._dbc = dbc
        self._by_id: dict[tuple[bool, int], Any] = {}
        self._by_pgn: dict[int, Any] = {}
        # Per message, its signals that are the vehicle's speed and their factor to km/h:
        # found once from the DBC, not again on every frame.
        self._speeds: dict[str, tuple[tuple[Any, float], ...]] = {}
        if dbc is not None:
            for message in dbc.messages:
                self._by_id[(bool(message.is_extended_frame), message.frame_id)] = message
                if message.is_extended_frame:
                    self._by_pgn.setdefault(parse_id(message.frame_id).pgn, message)
                found = ((sig, vehicle_speed_kmh(sig)) for sig in message.signals)
                self._speeds[message.name] = tuple((g, f) for g, f in found if f is not None)

    def decode(self, msg: can.Message) -> tuple[VehicleRecord, ...]:
        """All records that ``msg`` carries; empty for a frame nothing here knows."""
        if msg.is_error_frame or msg.is_remote_frame or frame_problem(msg) is not None:
            return ()  # an impossible frame (id over 29 bits, 12-byte classic...) means nothing
        records: list[VehicleRecord] = []
        data = bytes(msg.data)
        if msg.is_extended_id:
            j1939_id = parse_id(msg.arbitration_id)
            record: VehicleRecord | None = None
            if j1939_id.pgn == CCVS1_PGN:
                record = decode_ccvs1(data, j1939_id.source_address)
            elif j1939_id.pgn == AEBS1_PGN:
                record = decode_aebs1(data)
            elif j1939_id.pgn == XBR_PGN:
                record = decode_xbr(data, msg.arbitration_id)
            if record is not None:
                records.append(record)
        obd = parse_speed_response(msg)
        if obd is not None:
            records.append(obd)
        signals = self._decode_dbc(msg, data)
        if signals is not None:
            records.append(signals)
        return tuple(records)

    __call__ = decode

    def length_problem(self, msg: can.Message) -> str | None:
        """Why ``msg``, a frame of a layout decoded here, has a length it cannot have, or None.

        A CCVS1, AEBS1 or XBR frame that is not 8 bytes, an OBD-II speed answer shorter than
        its ISO-TP length: such a frame is not decoded (the raw frame is still a frame).
        """
        if msg.is_error_frame or msg.is_remote_frame:
            return None
        if msg.is_extended_id and 0 <= msg.arbitration_id < 1 << 29:
            pgn = parse_id(msg.arbitration_id).pgn
            if pgn in PGN_LENGTHS:
                name, length = PGN_LENGTHS[pgn]
                if len(msg.data) != length:
                    return (
                        f"J1939 {name} frame {msg.arbitration_id:#x} has {len(msg.data)} "
                        f"data bytes, not {length}"
                    )
        return speed_response_length_problem(msg)

    def _decode_dbc(self, msg: can.Message, data: bytes) -> DbcSignals | None:
        if self._dbc is None:
            return None
        message = self._by_id.get((bool(msg.is_extended_id), msg.arbitration_id))
        if message is None and msg.is_extended_id:
            message = self._by_pgn.get(parse_id(msg.arbitration_id).pgn)
        if message is None:
            return None
        try:
            values = message.decode(data, decode_choices=True, scaling=True)
        except (DecodeError, ValueError, KeyError, IndexError):
            # A frame shorter than the DBC says or an unknown multiplexer value: the raw
            # frame is still recorded, so a wrong frame is skipped rather than fatal.
            return None
        speeds = []
        for signal, factor in self._speeds.get(message.name, ()):
            if signal.name not in values:
                continue
            value = values[signal.name]
            lo, hi = signal.minimum, signal.maximum
            ok = (
                isinstance(value, int | float)
                and math.isfinite(value)
                and (lo is None or value >= lo)
                and (hi is None or value <= hi)
            )
            # Beyond the signal's range is J1939's "not available" or "error" (0xFExx,
            # 0xFFxx of a 16-bit speed), and a choice's name is no number: not known.
            speeds.append((signal.name, float(value) * factor if ok else None))
        return DbcSignals(
            message_name=message.name,
            signals=tuple((name, _signal_value(value)) for name, value in values.items()),
            speeds=tuple(speeds),
        )

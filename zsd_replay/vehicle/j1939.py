"""SAE J1939 on CAN: 29-bit identifiers and the CCVS1, AEBS1 and XBR parameter groups.

Byte and bit numbers in the comments are J1939's: bytes 1-8, bits 1-8 (bit 1 the least
significant), so "byte 2-3" is ``data[1:3]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

__all__ = [
    "AEBS1_PGN",
    "CCVS1_PGN",
    "GLOBAL_ADDRESS",
    "PGN_LENGTHS",
    "SPEED_MAX_KMH",
    "SPEED_SCALE",
    "XBR_ACCEL_MAX_MPS2",
    "XBR_ACCEL_MIN_MPS2",
    "XBR_OFFSET",
    "XBR_PGN",
    "XBR_SCALE",
    "AebsState",
    "AebsSystemState",
    "J1939Id",
    "WheelSpeed",
    "XbrRequest",
    "build_id",
    "decode_aebs1",
    "decode_ccvs1",
    "decode_xbr",
    "encode_aebs1",
    "encode_ccvs1",
    "encode_ccvs1_raw",
    "encode_xbr",
    "parse_id",
    "xbr_checksum",
]

CCVS1_PGN = 0xFEF1  # 65265, Cruise Control/Vehicle Speed 1
AEBS1_PGN = 0xF02F  # 61487, Advanced Emergency Braking System 1
XBR_PGN = 0x0400  # 1024, External Brake Request (PDU1: addressed to the brake controller)

GLOBAL_ADDRESS = 0xFF

PGN_LENGTHS: dict[int, tuple[str, int]] = {
    CCVS1_PGN: ("CCVS1", 8),
    AEBS1_PGN: ("AEBS1", 8),
    XBR_PGN: ("XBR", 8),
}
"""Name and data length (J1939-71) of each parameter group decoded here.

A frame of another length is no such message (a torn log line, another network's use of
the identifier): it is not decoded, whatever its first bytes say.
"""

_PDU2_MIN_PF = 240
# J1939-71 ranges of a 2-byte parameter: 0x0000-0xFAFF data, 0xFB00-0xFDFF reserved,
# 0xFE00-0xFEFF error indicator, 0xFF00-0xFFFF not available. Only the first is a value.
_U16_MAX_VALID = 0xFAFF
_U16_NOT_AVAILABLE = 0xFFFF

SPEED_SCALE = 256.0  # SPN 84: 1/256 km/h per bit
XBR_SCALE = 2048.0  # SPN 2920: 1/2048 m/s^2 per bit
XBR_OFFSET = -15.687  # SPN 2920 offset, m/s^2
XBR_ACCEL_MIN_MPS2 = XBR_OFFSET
XBR_ACCEL_MAX_MPS2 = _U16_MAX_VALID / XBR_SCALE + XBR_OFFSET
SPEED_MAX_KMH = _U16_MAX_VALID / SPEED_SCALE
"""The highest wheel-based speed CCVS1 can carry (250.996 km/h): above it no speed is real."""
_URGENCY_SCALE = 0.4  # SPN 4099: 0.4 % per bit, 0..100 %
_URGENCY_MAX_RAW = 250


@dataclass(frozen=True, slots=True)
class J1939Id:
    """The fields of a 29-bit J1939 identifier."""

    priority: int
    pgn: int
    source_address: int
    destination_address: int  # PDU1: the PS field; PDU2 (broadcast): GLOBAL_ADDRESS

    @property
    def is_pdu1(self) -> bool:
        """Whether the PGN is destination-specific (PDU format below 240)."""
        return ((self.pgn >> 8) & 0xFF) < _PDU2_MIN_PF


def parse_id(can_id: int) -> J1939Id:
    """Split a 29-bit identifier into priority, PGN, source and destination address."""
    if not 0 <= can_id < 1 << 29:
        raise ValueError(f"J1939 identifier must be 29 bits, got {can_id:#x}")
    priority = (can_id >> 26) & 0x7
    edp_dp = (can_id >> 24) & 0x3
    pdu_format = (can_id >> 16) & 0xFF
    pdu_specific = (can_id >> 8) & 0xFF
    source = can_id & 0xFF
    if pdu_format < _PDU2_MIN_PF:
        pgn = (edp_dp << 16) | (pdu_format << 8)
        destination = pdu_specific
    else:
        pgn = (edp_dp << 16) | (pdu_format << 8) | pdu_specific
        destination = GLOBAL_ADDRESS
    return J1939Id(priority, pgn, source, destination)


def build_id(
    pgn: int,
    source_address: int,
    *,
    priority: int = 6,
    destination_address: int = GLOBAL_ADDRESS,
) -> int:
    """Build a 29-bit identifier; the destination goes into PS only for a PDU1 PGN."""
    if not 0 <= pgn < 1 << 18:
        raise ValueError(f"PGN must be 18 bits, got {pgn:#x}")
    if not 0 <= priority <= 7:
        raise ValueError(f"priority must be 0..7, got {priority!r}")
    for name, value in (("source_address", source_address), ("destination", destination_address)):
        if not 0 <= value <= 0xFF:
            raise ValueError(f"{name} must be 0..255, got {value!r}")
    pdu_format = (pgn >> 8) & 0xFF
    if pdu_format < _PDU2_MIN_PF:
        if pgn & 0xFF:
            raise ValueError(f"PDU1 PGN {pgn:#x} must have a zero low byte")
        pgn |= destination_address
    return (priority << 26) | (pgn << 8) | source_address


# --- CCVS1: SPN 84 wheel-based vehicle speed ------------------------------------------------


@dataclass(frozen=True, slots=True)
class WheelSpeed:
    """CCVS1 wheel-based vehicle speed (SPN 84); ``speed_kmh`` is None when not valid."""

    speed_kmh: float | None
    raw: int
    valid: bool
    source_address: int


def decode_ccvs1(data: bytes | bytearray, source_address: int) -> WheelSpeed:
    """Decode SPN 84 from a CCVS1 payload; "not available" unless it is CCVS1's 8 bytes.

    A frame of another length (a torn line of a log) carries no speed to trust, but it is
    the speed's sender speaking: a fresh "not available", which the gate takes for doubt and
    passes at, where no sample at all let another source's low reading decide alone (a 7-byte
    CCVS1 at 50 km/h beside an OBD-II 0 km/h lost the veto; review).
    """
    if len(data) != PGN_LENGTHS[CCVS1_PGN][1]:
        return WheelSpeed(None, _U16_NOT_AVAILABLE, False, source_address)
    raw = int.from_bytes(data[1:3], "little")
    if raw > _U16_MAX_VALID:
        return WheelSpeed(None, raw, False, source_address)
    return WheelSpeed(raw / SPEED_SCALE, raw, True, source_address)


def encode_ccvs1_raw(raw: int) -> bytes:
    """Build a CCVS1 payload carrying ``raw`` in SPN 84 and "not available" elsewhere."""
    if not 0 <= raw <= 0xFFFF:
        raise ValueError(f"SPN 84 raw value must be 0..0xFFFF, got {raw!r}")
    return b"\xff" + raw.to_bytes(2, "little") + b"\xff" * 5


def encode_ccvs1(speed_kmh: float | None) -> bytes:
    """Build a CCVS1 payload for a speed in km/h (None sends "not available")."""
    if speed_kmh is None:
        return encode_ccvs1_raw(_U16_NOT_AVAILABLE)
    raw = round(speed_kmh * SPEED_SCALE)
    if not 0 <= raw <= _U16_MAX_VALID:
        raise ValueError(f"speed_kmh must be 0..{_U16_MAX_VALID / SPEED_SCALE}, got {speed_kmh!r}")
    return encode_ccvs1_raw(raw)


# --- AEBS1: SPN 5671 system state, SPN 5672 collision warning level ---------------------------


class AebsSystemState(IntEnum):
    """SPN 5671 "Advanced Emergency Braking System State" values (8-13 are reserved)."""

    NOT_READY = 0
    TEMPORARILY_NOT_AVAILABLE = 1
    DEACTIVATED_BY_DRIVER = 2
    READY = 3
    DRIVER_OVERRIDES = 4
    COLLISION_WARNING_ACTIVE = 5
    COLLISION_WARNING_WITH_BRAKING = 6
    EMERGENCY_BRAKING_ACTIVE = 7
    ERROR = 14
    NOT_AVAILABLE = 15


_BRAKING_STATES = frozenset(
    {AebsSystemState.COLLISION_WARNING_WITH_BRAKING, AebsSystemState.EMERGENCY_BRAKING_ACTIVE}
)


@dataclass(frozen=True, slots=True)
class AebsState:
    """AEBS1 system state (SPN 5671, 0..15) and collision warning level (SPN 5672, 0..15)."""

    system_state: int
    warning_level: int

    @property
    def brake_demand(self) -> bool:
        """Whether the AEB system says it is braking (states 6 and 7)."""
        return self.system_state in _BRAKING_STATES

    @property
    def state(self) -> AebsSystemState | None:
        """The system state as an enum member, None for a reserved value."""
        try:
            return AebsSystemState(self.system_state)
        except ValueError:
            return None


def decode_aebs1(data: bytes | bytearray) -> AebsState | None:
    """Decode byte 1 of an AEBS1 payload; None unless it is AEBS1's 8 bytes."""
    if len(data) != PGN_LENGTHS[AEBS1_PGN][1]:
        return None
    return AebsState(system_state=data[0] & 0x0F, warning_level=data[0] >> 4)


def encode_aebs1(state: AebsState) -> bytes:
    """Build an AEBS1 payload: byte 1 from ``state``, the other bytes "not available"."""
    for name, value in (
        ("system_state", state.system_state),
        ("warning_level", state.warning_level),
    ):
        if not 0 <= value <= 0xF:
            raise ValueError(f"AEBS1 {name} must be 0..15, got {value!r}")
    return bytes([(state.warning_level << 4) | state.system_state]) + b"\xff" * 7


# --- XBR: external brake request --------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class XbrRequest:
    """An XBR brake request; ``accel_mps2`` is None when SPN 2920 holds no value."""

    accel_mps2: float | None  # SPN 2920, negative is braking
    ebi_mode: int  # SPN 2914, 0..3
    priority: int  # SPN 2915, 0 (highest) .. 3
    control_mode: int  # SPN 2916: 0 override disabled, 1 add, 2 maximum, 3 n/a
    urgency: float | None  # SPN 4099, percent; None when not available
    counter: int  # SPN 3189, 0..15
    checksum_ok: bool  # SPN 3188 matches the J1939-71 checksum


def xbr_checksum(data: bytes | bytearray, counter: int, can_id: int) -> int:
    """J1939-71 XBR checksum (SPN 3188) over bytes 1-7, the counter and the identifier.

    As J1939-71 defines it: cs = sum(bytes 1-7) + counter + the four bytes of the 29-bit
    identifier; checksum = ((cs >> 4) + cs) & 0x0F.
    """
    if len(data) < 7:
        raise ValueError(f"XBR checksum needs bytes 1-7, got {len(data)} bytes")
    total = sum(data[:7]) + (counter & 0x0F) + sum(can_id.to_bytes(4, "little"))
    return ((total >> 4) + total) & 0x0F


def decode_xbr(data: bytes | bytearray, can_id: int) -> XbrRequest | None:
    """Decode an XBR payload sent with identifier ``can_id``; None unless it is XBR's 8 bytes."""
    if len(data) != PGN_LENGTHS[XBR_PGN][1]:
        return None
    raw_accel = int.from_bytes(data[0:2], "little")
    accel = raw_accel / XBR_SCALE + XBR_OFFSET if raw_accel <= _U16_MAX_VALID else None
    modes = data[2]
    raw_urgency = data[3]
    urgency = raw_urgency * _URGENCY_SCALE if raw_urgency <= _URGENCY_MAX_RAW else None
    counter = data[7] & 0x0F
    checksum = data[7] >> 4
    return XbrRequest(
        accel_mps2=accel,
        ebi_mode=modes & 0x3,
        priority=(modes >> 2) & 0x3,
        control_mode=(modes >> 4) & 0x3,
        urgency=urgency,
        counter=counter,
        checksum_ok=checksum == xbr_checksum(data, counter, can_id),
    )


def encode_xbr(
    accel_mps2: float,
    *,
    can_id: int,
    ebi_mode: int = 0,
    priority: int = 0,
    control_mode: int = 2,
    urgency: float = 100.0,
    counter: int = 0,
) -> bytes:
    """Build an XBR payload with its counter and the checksum for identifier ``can_id``."""
    raw_accel = round((accel_mps2 - XBR_OFFSET) * XBR_SCALE)
    if not 0 <= raw_accel <= _U16_MAX_VALID:
        raise ValueError(
            f"XBR accel_mps2 must be {XBR_ACCEL_MIN_MPS2}..{XBR_ACCEL_MAX_MPS2}, got {accel_mps2!r}"
        )
    for name, value, top in (
        ("ebi_mode", ebi_mode, 3),
        ("priority", priority, 3),
        ("control_mode", control_mode, 3),
        ("counter", counter, 15),
    ):
        if not 0 <= value <= top:
            raise ValueError(f"XBR {name} must be 0..{top}, got {value!r}")
    raw_urgency = round(urgency / _URGENCY_SCALE)
    if not 0 <= raw_urgency <= _URGENCY_MAX_RAW:
        raise ValueError(f"XBR urgency must be 0..100 %, got {urgency!r}")
    # Bits 7-8 of byte 3 and bytes 5-7 are reserved: J1939 sends reserved bits as 1.
    modes = 0xC0 | (control_mode << 4) | (priority << 2) | ebi_mode
    body = raw_accel.to_bytes(2, "little") + bytes([modes, raw_urgency]) + b"\xff" * 3
    checksum = xbr_checksum(body, counter, can_id)
    return body + bytes([(checksum << 4) | counter])
